// CPU reference of Horn's absolute orientation (align.hpp): double sums of exactly centred data
// (pass 1: weighted centroids; pass 2: centred second moments), then the shared host finish.
#include <algorithm>
#include <cmath>

#include "cpu/detail.hpp"
#include "quatvk/align.hpp"
#include "solve/covariance.hpp"
#include "solve/finish.hpp"

namespace quatvk::cpu {
namespace {

template <class T>
AlignResult alignRange(const Vec3T<T>* src, const Vec3T<T>* dst, const T* w, std::size_t n, AlignOptions options) {
    solve::HornSums s;
    double W = 0, ca[3] = {0, 0, 0}, cb[3] = {0, 0, 0};
    for (std::size_t i = 0; i < n; ++i) {
        double wi = w ? double(w[i]) : 1.0;
        W += wi;
        ca[0] += wi * double(src[i].x), ca[1] += wi * double(src[i].y), ca[2] += wi * double(src[i].z);
        cb[0] += wi * double(dst[i].x), cb[1] += wi * double(dst[i].y), cb[2] += wi * double(dst[i].z);
    }
    if (W != 0) {
        s.shiftA = {ca[0] / W, ca[1] / W, ca[2] / W};
        s.shiftB = {cb[0] / W, cb[1] / W, cb[2] / W};
    }
    for (std::size_t i = 0; i < n; ++i) {
        double wi = w ? double(w[i]) : 1.0;
        double a[3] = {double(src[i].x) - s.shiftA.x, double(src[i].y) - s.shiftA.y, double(src[i].z) - s.shiftA.z};
        double b[3] = {double(dst[i].x) - s.shiftB.x, double(dst[i].y) - s.shiftB.y, double(dst[i].z) - s.shiftB.z};
        s.w += wi;
        for (int k = 0; k < 3; ++k) {
            s.sa[k] += wi * a[k];
            s.sb[k] += wi * b[k];
            for (int l = 0; l < 3; ++l) s.sab[3 * k + l] += wi * a[k] * b[l];
        }
        s.saa += wi * (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        s.sbb += wi * (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
    }
    AlignResult r = solve::finishAlign(s, options.scale, !solve::threeDistinct(src, w, n));
    if (options.rmsdPass && !(r.flags & (kAlignNonFinite | kAlignBadWeight))) {
        // The residuals themselves: b - (s R a + t) = (b - bbar) - s R (a - abar) - (t - bbar + s R abar).
        Vec3d ra = detail::rotateUnit(r.q, s.shiftA);
        Vec3d e{r.translation.x - s.shiftB.x + r.scale * ra.x, r.translation.y - s.shiftB.y + r.scale * ra.y,
                r.translation.z - s.shiftB.z + r.scale * ra.z};
        double ss = 0;
        for (std::size_t i = 0; i < n; ++i) {
            double wi = w ? double(w[i]) : 1.0;
            Vec3d a{double(src[i].x) - s.shiftA.x, double(src[i].y) - s.shiftA.y, double(src[i].z) - s.shiftA.z};
            Vec3d ma = detail::rotateUnit(r.q, a);
            double d[3] = {double(dst[i].x) - s.shiftB.x - r.scale * ma.x - e.x,
                           double(dst[i].y) - s.shiftB.y - r.scale * ma.y - e.y,
                           double(dst[i].z) - s.shiftB.z - r.scale * ma.z - e.z};
            ss += wi * (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        }
        r.rmsd = std::sqrt(std::max(ss, 0.0) / r.weight);
    }
    r.flags |= solve::kAlignCovariancePending;
    solve::finishCovariance(r, n);
    return r;
}

}  // namespace

template <class T>
AlignResult align(std::span<const Vec3T<T>> src, std::span<const Vec3T<T>> dst, std::span<const T> weights,
                  AlignOptions options) {
    detail::checkSize("cpu::align", "dst", dst.size(), src.size(), "one per source point");
    if (!weights.empty())
        detail::checkSize("cpu::align", "weights", weights.size(), src.size(), "one per point, or none");
    return alignRange(src.data(), dst.data(), weights.empty() ? nullptr : weights.data(), src.size(), options);
}

template <class T>
void alignGroups(std::span<const Vec3T<T>> src, std::span<const Vec3T<T>> dst, std::span<const std::uint32_t> offsets,
                 std::span<AlignResult> out, std::span<const T> weights, AlignOptions options) {
    const char* op = "cpu::alignGroups";
    detail::checkSize(op, "dst", dst.size(), src.size(), "one per source point");
    if (!weights.empty()) detail::checkSize(op, "weights", weights.size(), src.size(), "one per point, or none");
    detail::checkOffsets(op, offsets, src.size(), out.size());
    for (std::size_t g = 0; g < out.size(); ++g) {
        std::size_t b = offsets[g], n = offsets[g + 1] - offsets[g];
        out[g] = alignRange(src.data() + b, dst.data() + b, weights.empty() ? nullptr : weights.data() + b, n, options);
    }
}

template AlignResult align<float>(std::span<const Vec3>, std::span<const Vec3>, std::span<const float>, AlignOptions);
template AlignResult align<double>(std::span<const Vec3d>, std::span<const Vec3d>, std::span<const double>,
                                   AlignOptions);
template void alignGroups<float>(std::span<const Vec3>, std::span<const Vec3>, std::span<const std::uint32_t>,
                                 std::span<AlignResult>, std::span<const float>, AlignOptions);
template void alignGroups<double>(std::span<const Vec3d>, std::span<const Vec3d>, std::span<const std::uint32_t>,
                                  std::span<AlignResult>, std::span<const double>, AlignOptions);

}  // namespace quatvk::cpu
