// CPU reference of keyframe tracks (quatvk/tracks.hpp): every mode and extrapolation in double, and
// the names of the modes. (The structural checks and range errors: common/checks.cpp.)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "common/checks.hpp"
#include "cpu/detail.hpp"
#include "quatvk/slerp.hpp"
#include "quatvk/tracks.hpp"

namespace quatvk {

const char* name(Interp i) {
    switch (i) {
        case Interp::slerp: return "slerp";
        case Interp::nlerp: return "nlerp";
        case Interp::step: return "step";
        case Interp::cubicspline: return "cubicspline";
    }
    return "?";
}

const char* name(Extrapolate e) {
    switch (e) {
        case Extrapolate::error: return "error";
        case Extrapolate::clamp: return "clamp";
        case Extrapolate::extend: return "extend";
    }
    return "?";
}

}  // namespace quatvk

namespace quatvk::cpu {

using namespace detail;

namespace {

/// glTF's cubic Hermite on the components (not normalised): v0, b0 (out-tangent of key k), v1, a1
/// (in-tangent of key k + 1), interval length d, fraction u; times inv (1: the sum as glTF writes it).
Quatd hermite(const Quatd& v0, const Quatd& b0, const Quatd& v1, const Quatd& a1, double d, double u,
              double inv = 1.0) {
    const double u2 = u * u, u3 = u2 * u, di = d * inv;
    const double h00 = (2 * u3 - 3 * u2 + 1) * inv, h10 = di * (u3 - 2 * u2 + u), h01 = (-2 * u3 + 3 * u2) * inv,
                 h11 = di * (u3 - u2);
    auto c = [&](double a, double b, double e, double f) { return h00 * a + h10 * b + h01 * e + h11 * f; };
    return {c(v0.x, b0.x, v1.x, a1.x), c(v0.y, b0.y, v1.y, a1.y), c(v0.z, b0.z, v1.z, a1.z), c(v0.w, b0.w, v1.w, a1.w)};
}

}  // namespace

template <class T>
void sampleTracks(const KeyframeTracksT<T>& tracks, std::span<const std::uint32_t> queryOffsets,
                  std::span<const double> queryTimes, std::span<QuatT<T>> out, TrackOptions opt) {
    quatvk::detail::checkTracks("sampleTracks", tracks, queryOffsets, queryTimes.size(), out.size(), opt.interp);
    const std::size_t nt = tracks.tracks();
    const auto key = [&](std::size_t k) { return normalized(load(tracks.keys[k])); };
    for (std::size_t j = 0; j < nt; ++j) {
        const std::size_t k0 = tracks.keyOffsets[j], k1 = tracks.keyOffsets[j + 1];
        const double ta = tracks.times[k0], tb = tracks.times[k1 - 1];
        for (std::size_t g = queryOffsets[j]; g < queryOffsets[j + 1]; ++g) {
            double t = queryTimes[g];
            if (std::isnan(t)) throw quatvk::detail::trackRangeError("sampleTracks", tracks, j, g, t);
            if (k1 - k0 == 1) {
                out[g] = store<T>(key(k0));
                continue;
            }
            const bool outside = !(t >= ta && t <= tb);
            if (outside && opt.extrapolate == Extrapolate::error)
                throw quatvk::detail::trackRangeError("sampleTracks", tracks, j, g, t);
            if (outside && opt.extrapolate == Extrapolate::extend && opt.interp != Interp::step) {
                const double u = quatvk::detail::extendFraction(tracks.times, k0, k1, t);
                if (quatvk::detail::beyondExtend(u))
                    throw quatvk::detail::trackRangeError("sampleTracks", tracks, j, g, t, u);
            }
            if (opt.extrapolate == Extrapolate::clamp || (outside && opt.interp == Interp::step))
                t = std::clamp(t, ta, tb);
            // The last key time <= t, but at most the second to last key (the first key before the range).
            auto first = tracks.times.begin() + std::ptrdiff_t(k0),
                 last = tracks.times.begin() + std::ptrdiff_t(k1 - 1);
            std::size_t i = std::size_t(std::upper_bound(first, last, t) - tracks.times.begin());
            i = i > k0 ? i - 1 : k0;
            const double t0 = tracks.times[i], t1 = tracks.times[i + 1];
            const double u = (t - t0) / (t1 - t0);
            Quatd q;
            if (u < 0 || u > 1) q = slerpOne(key(i), key(i + 1), u, true);  // extend
            else switch (opt.interp) {
                    case Interp::slerp: q = slerpOne(key(i), key(i + 1), u, true); break;
                    case Interp::nlerp: q = nlerpOne(key(i), key(i + 1), u, true); break;
                    case Interp::step: q = key(u >= 1 ? i + 1 : i); break;
                    case Interp::cubicspline: {
                        const Quatd v0 = load(tracks.keys[i]), b0 = load(tracks.outTangents[i]),
                                    v1 = load(tracks.keys[i + 1]), a1 = load(tracks.inTangents[i + 1]);
                        Quatd p = hermite(v0, b0, v1, a1, t1 - t0, u);
                        auto size = [](const Quatd& x) {
                            return std::max(std::max(std::fabs(x.x), std::fabs(x.y)),
                                            std::max(std::fabs(x.z), std::fabs(x.w)));
                        };
                        // A sum beyond 1e150 (long intervals times tangents; its square, the norm, overflows
                        // double): the sum over the interval length, which normalising does not see; then
                        // scaled by a power of two into a range where the norm is exact to rounding.
                        if (!(size(p) <= 1e150)) p = hermite(v0, b0, v1, a1, t1 - t0, u, 1 / (t1 - t0));
                        const double m = size(p);
                        if (m > 0 && std::isfinite(m) && (m > 1e150 || m < 1e-150)) {
                            int e = 0;
                            std::frexp(m, &e);
                            p = scale(p, std::ldexp(1.0, -e));
                        }
                        q = normalized(p);
                        break;
                    }
                }
            out[g] = store<T>(q);
        }
    }
}

template <class T>
void sampleTracks(const KeyframeTracksT<T>& tracks, std::span<const std::uint32_t> queryOffsets,
                  std::span<const double> queryTimes, std::span<QuatT<T>> out, bool clamp) {
    sampleTracks<T>(tracks, queryOffsets, queryTimes, out,
                    TrackOptions{Interp::slerp, clamp ? Extrapolate::clamp : Extrapolate::error});
}

#define QUATVK_INSTANTIATE(T)                                                                                         \
    template void sampleTracks<T>(const KeyframeTracksT<T>&, std::span<const std::uint32_t>, std::span<const double>, \
                                  std::span<QuatT<T>>, TrackOptions);                                                 \
    template void sampleTracks<T>(const KeyframeTracksT<T>&, std::span<const std::uint32_t>, std::span<const double>, \
                                  std::span<QuatT<T>>, bool);

QUATVK_INSTANTIATE(float)
QUATVK_INSTANTIATE(double)

#undef QUATVK_INSTANTIATE

}  // namespace quatvk::cpu
