// CPU reference of the robust alignment (quatvk/align_robust.hpp): IRLS in double, each refit a
// weighted Horn problem of exactly centred data (as cpu/align.cpp), the shared host finish.
#include <cmath>
#include <string>
#include <vector>
#include "quatvk/errors.hpp"

#include "cpu/align_robust.hpp"
#include "cpu/detail.hpp"
#include "solve/finish.hpp"
#include "solve/robust.hpp"

namespace quatvk {

double robustTuning(RobustLoss loss) {
    switch (loss) {
        case RobustLoss::huber: return 1.345;
        case RobustLoss::cauchy: return 2.385;
        case RobustLoss::gemanMcClure: return 2.0;
        case RobustLoss::tls: return 2.0;
        default: return 0.0;
    }
}

RobustLoss robustLossFromName(const char* name) {
    const std::string s = name ? name : "";
    if (s == "none") return RobustLoss::none;
    if (s == "huber") return RobustLoss::huber;
    if (s == "cauchy") return RobustLoss::cauchy;
    if (s == "geman_mcclure") return RobustLoss::gemanMcClure;
    if (s == "tls") return RobustLoss::tls;
    throw InvalidArgument("unknown robust loss '" + s + "' (expected none, huber, cauchy, geman_mcclure or tls)");
}

namespace solve {

void checkRobust(const char* op, const RobustOptions& o, std::size_t groups) {
    const auto l = std::uint32_t(o.loss);
    if (l > std::uint32_t(RobustLoss::tls))
        throw InvalidArgument(std::string(op) + ": unknown robust loss " + std::to_string(l));
    if (o.threshold && !(std::isfinite(*o.threshold) && *o.threshold > 0))
        throw InvalidArgument(std::string(op) + ": the robust threshold must be finite and > 0, got " +
                              std::to_string(*o.threshold));
    if (!o.start.empty() && o.start.size() != groups)
        throw InvalidArgument(std::string(op) + ": start has " + std::to_string(o.start.size()) + " fits for " +
                              std::to_string(groups) + " problems (one per problem, or none)");
    if (o.maxIterations < 1)
        throw InvalidArgument(std::string(op) + ": maxIterations must be >= 1, got " + std::to_string(o.maxIterations));
}

}  // namespace solve

namespace cpu {
namespace detail {
namespace {

/// The weighted Horn fit of one problem in double (w: one weight per point), covariance pending.
template <class T>
AlignResult fitWeighted(const Vec3T<T>* src, const Vec3T<T>* dst, const double* w, std::size_t n, bool scale) {
    solve::HornSums s;
    double W = 0, ca[3] = {0, 0, 0}, cb[3] = {0, 0, 0};
    for (std::size_t i = 0; i < n; ++i) {
        const double wi = w[i];
        W += wi;
        ca[0] += wi * double(src[i].x), ca[1] += wi * double(src[i].y), ca[2] += wi * double(src[i].z);
        cb[0] += wi * double(dst[i].x), cb[1] += wi * double(dst[i].y), cb[2] += wi * double(dst[i].z);
    }
    if (W != 0) {
        s.shiftA = {ca[0] / W, ca[1] / W, ca[2] / W};
        s.shiftB = {cb[0] / W, cb[1] / W, cb[2] / W};
    }
    bool three = false;
    {
        const Vec3T<T>* d0 = nullptr;
        const Vec3T<T>* d1 = nullptr;
        auto same = [](const Vec3T<T>* a, const Vec3T<T>* b) { return a->x == b->x && a->y == b->y && a->z == b->z; };
        for (std::size_t i = 0; i < n && !three; ++i) {
            if (!(w[i] > 0)) continue;
            const Vec3T<T>* c = src + i;
            if (!d0) d0 = c;
            else if (same(c, d0)) continue;
            else if (!d1) d1 = c;
            else if (!same(c, d1)) three = true;
        }
    }
    for (std::size_t i = 0; i < n; ++i) {
        const double wi = w[i];
        const double a[3] = {double(src[i].x) - s.shiftA.x, double(src[i].y) - s.shiftA.y,
                             double(src[i].z) - s.shiftA.z};
        const double b[3] = {double(dst[i].x) - s.shiftB.x, double(dst[i].y) - s.shiftB.y,
                             double(dst[i].z) - s.shiftB.z};
        s.w += wi;
        for (int k = 0; k < 3; ++k) {
            s.sa[k] += wi * a[k];
            s.sb[k] += wi * b[k];
            for (int l = 0; l < 3; ++l) s.sab[3 * k + l] += wi * a[k] * b[l];
        }
        s.saa += wi * (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        s.sbb += wi * (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
    }
    AlignResult r = solve::finishAlign(s, scale, !three);
    r.flags |= solve::kAlignCovariancePending;
    return r;
}

}  // namespace

template <class T>
void robustRange(const Vec3T<T>* a, const Vec3T<T>* b, const T* w0, std::size_t n, const AlignOptions& options,
                 const RobustOptions& robust, const AlignResult& plain, const AlignResult& start, bool warm,
                 AlignResult& out, double* wOut, std::uint8_t* inOut) {
    if (n < 3 || (plain.flags & (kAlignNonFinite | kAlignBadWeight)))
        return solve::robustFail(out, plain, wOut, inOut, n);
    std::vector<double> scratch;
    double c = solve::robustThreshold(robust, start, a, b, n, scratch);
    std::vector<double> w(n), f(n), fPrev(n);
    AlignResult fit = start;
    auto phase = [&](RobustLoss loss) {
        bool havePrev = false;
        for (int it = 0; it < robust.maxIterations; ++it) {
            double delta = 0;
            if (!robust.threshold) c = solve::robustThreshold(robust, fit, a, b, n, scratch);  // re-estimated
            for (std::size_t i = 0; i < n; ++i) {
                f[i] = solve::robustFactor(loss, solve::residualNorm(fit, a[i], b[i]), c);
                w[i] = (w0 ? double(w0[i]) : 1.0) * f[i];
                if (havePrev) delta = std::max(delta, std::fabs(f[i] - fPrev[i]));
            }
            AlignResult next = fitWeighted(a, b, w.data(), n, options.scale);
            if (next.flags & (kAlignBadWeight | kAlignNonFinite)) return false;
            const double angle = solve::quatAngle(next.q, fit.q);
            fit = next;
            if (havePrev && delta <= solve::kRobustWeightTolCpu && angle <= solve::kRobustRotationTolCpu) break;
            havePrev = true;
            std::swap(f, fPrev);
        }
        return true;
    };
    bool ok = robust.loss == RobustLoss::tls && warm ? phase(RobustLoss::huber) && phase(RobustLoss::tls)
                                                     : phase(robust.loss);
    if (ok && !robust.threshold) c = solve::robustThreshold(robust, fit, a, b, n, scratch);
    if (!ok || !solve::robustFinish(fit, a, b, w0, n, robust.loss, c, wOut, inOut))
        return solve::robustFail(out, plain, wOut, inOut, n);
    out = fit;
}

template void robustRange<float>(const Vec3*, const Vec3*, const float*, std::size_t, const AlignOptions&,
                                 const RobustOptions&, const AlignResult&, const AlignResult&, bool, AlignResult&,
                                 double*, std::uint8_t*);
template void robustRange<double>(const Vec3d*, const Vec3d*, const double*, std::size_t, const AlignOptions&,
                                  const RobustOptions&, const AlignResult&, const AlignResult&, bool, AlignResult&,
                                  double*, std::uint8_t*);

}  // namespace detail

namespace {

template <class T> void noneOutputs(const T* w, std::size_t n, double* wOut, std::uint8_t* inOut) {
    for (std::size_t i = 0; i < n; ++i) {
        if (wOut) wOut[i] = w ? double(w[i]) : 1.0;
        if (inOut) inOut[i] = 1;
    }
}

void checkOut(const char* op, std::size_t wOut, std::size_t inOut, std::size_t n) {
    if (wOut) quatvk::detail::checkSize(op, "weightsOut", wOut, n, "one per point, or none");
    if (inOut) quatvk::detail::checkSize(op, "inliersOut", inOut, n, "one per point, or none");
}

}  // namespace

template <class T>
AlignResult alignRobust(std::span<const Vec3T<T>> src, std::span<const Vec3T<T>> dst, std::span<const T> weights,
                        AlignOptions options, RobustOptions robust, std::span<double> weightsOut,
                        std::span<std::uint8_t> inliersOut) {
    const std::uint32_t offsets[2] = {0, std::uint32_t(src.size())};
    AlignResult r;
    alignGroupsRobust<T>(src, dst, offsets, {&r, 1}, weights, options, robust, weightsOut, inliersOut);
    return r;
}

template <class T>
void alignGroupsRobust(std::span<const Vec3T<T>> src, std::span<const Vec3T<T>> dst,
                       std::span<const std::uint32_t> offsets, std::span<AlignResult> out, std::span<const T> weights,
                       AlignOptions options, RobustOptions robust, std::span<double> weightsOut,
                       std::span<std::uint8_t> inliersOut) {
    const char* op = "cpu::alignGroupsRobust";
    solve::checkRobust(op, robust, out.size());
    checkOut(op, weightsOut.size(), inliersOut.size(), src.size());
    alignGroups<T>(src, dst, offsets, out, weights, options);  // the plain fits (checks the input)
    const T* w = weights.empty() ? nullptr : weights.data();
    double* wo = weightsOut.empty() ? nullptr : weightsOut.data();
    std::uint8_t* io = inliersOut.empty() ? nullptr : inliersOut.data();
    for (std::size_t g = 0; g < out.size(); ++g) {
        const std::size_t b = offsets[g], n = offsets[g + 1] - offsets[g];
        if (robust.loss == RobustLoss::none) {
            noneOutputs(w ? w + b : nullptr, n, wo ? wo + b : nullptr, io ? io + b : nullptr);
            continue;
        }
        const AlignResult plain = out[g];
        detail::robustRange(src.data() + b, dst.data() + b, w ? w + b : nullptr, n, options, robust, plain,
                            solve::robustStart(robust, g, plain), robust.start.empty(), out[g], wo ? wo + b : nullptr,
                            io ? io + b : nullptr);
    }
}

template AlignResult alignRobust<float>(std::span<const Vec3>, std::span<const Vec3>, std::span<const float>,
                                        AlignOptions, RobustOptions, std::span<double>, std::span<std::uint8_t>);
template AlignResult alignRobust<double>(std::span<const Vec3d>, std::span<const Vec3d>, std::span<const double>,
                                         AlignOptions, RobustOptions, std::span<double>, std::span<std::uint8_t>);
template void alignGroupsRobust<float>(std::span<const Vec3>, std::span<const Vec3>, std::span<const std::uint32_t>,
                                       std::span<AlignResult>, std::span<const float>, AlignOptions, RobustOptions,
                                       std::span<double>, std::span<std::uint8_t>);
template void alignGroupsRobust<double>(std::span<const Vec3d>, std::span<const Vec3d>, std::span<const std::uint32_t>,
                                        std::span<AlignResult>, std::span<const double>, AlignOptions, RobustOptions,
                                        std::span<double>, std::span<std::uint8_t>);

}  // namespace cpu
}  // namespace quatvk
