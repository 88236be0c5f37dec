// The host side of the robust (IRLS) alignment shared by the GPU path and the CPU reference
// (quatvk/align_robust.hpp): option checks, the weight factors, the threshold estimate and the
// final per-point outputs. Internal: not installed.
#pragma once

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "quatvk/align_robust.hpp"
#include "solve/covariance.hpp"

namespace quatvk::solve {

/// Stopping rule (align_robust.hpp): rotation change (rad) and weight-factor change.
inline constexpr double kRobustRotationTolCpu = 1e-9, kRobustWeightTolCpu = 1e-8;
inline constexpr double kRobustRotationTolGpu = 1e-6, kRobustWeightTolGpu = 1e-5;

/// quatvk::InvalidArgument for an unknown loss, a threshold <= 0 or not finite, maxIterations < 1,
/// a start of another size than `groups`.
void checkRobust(const char* op, const RobustOptions& o, std::size_t groups);

/// psi(r) / r of the loss at threshold c (1 at r = 0).
inline double robustFactor(RobustLoss loss, double r, double c) {
    const double u = r / c;
    switch (loss) {
        case RobustLoss::huber: return r <= c ? 1.0 : c / r;
        case RobustLoss::cauchy: return 1.0 / (1.0 + u * u);
        case RobustLoss::gemanMcClure: {
            const double d = 1.0 + u * u;
            return 1.0 / (d * d);
        }
        case RobustLoss::tls: return r <= c ? 1.0 : 0.0;
        default: return 1.0;
    }
}

/// |b - (s R a + t)| under the fit (an AlignResult, or any type with its matrix, translation, scale), in double.
template <class T, class Fit> double residualNorm(const Fit& f, const Vec3T<T>& a, const Vec3T<T>& b) {
    const double p[3] = {double(a.x), double(a.y), double(a.z)};
    const double q[3] = {double(b.x), double(b.y), double(b.z)};
    const double t[3] = {f.translation.x, f.translation.y, f.translation.z};
    double ss = 0;
    for (int i = 0; i < 3; ++i) {
        double m = 0;
        for (int j = 0; j < 3; ++j) m += f.matrix(i, j) * p[j];
        const double d = q[i] - (f.scale * m + t[i]);
        ss += d * d;
    }
    return std::sqrt(ss);
}

/// The threshold of one problem: given, or k * 1.4826 * median r_i under the plain fit, at least
/// 1e-6 of the target points' rms spread (and positive).
template <class T, class Fit>
double robustThreshold(const RobustOptions& o, const Fit& plain, const Vec3T<T>* a, const Vec3T<T>* b, std::size_t n,
                       std::vector<double>& scratch) {
    if (o.threshold) return *o.threshold;
    scratch.resize(n);
    double m[3] = {0, 0, 0};
    for (std::size_t i = 0; i < n; ++i) {
        scratch[i] = residualNorm(plain, a[i], b[i]);
        m[0] += double(b[i].x), m[1] += double(b[i].y), m[2] += double(b[i].z);
    }
    double spread = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const double d[3] = {double(b[i].x) - m[0] / double(n), double(b[i].y) - m[1] / double(n),
                             double(b[i].z) - m[2] / double(n)};
        spread += d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    }
    spread = std::sqrt(spread / double(n));
    auto mid = scratch.begin() + std::ptrdiff_t(n / 2);
    std::nth_element(scratch.begin(), mid, scratch.end());
    double med = *mid;
    if (n % 2 == 0) med = 0.5 * (med + *std::max_element(scratch.begin(), mid));
    const double c = robustTuning(o.loss) * 1.4826 * med;
    return std::max({c, 1e-6 * spread, DBL_MIN});
}

/// The angle between two unit quaternions (sign-invariant).
inline double quatAngle(const Quatd& p, const Quatd& q) {
    const double e = std::sqrt((p.x - q.x) * (p.x - q.x) + (p.y - q.y) * (p.y - q.y) + (p.z - q.z) * (p.z - q.z) +
                               (p.w - q.w) * (p.w - q.w));
    const double f = std::sqrt((p.x + q.x) * (p.x + q.x) + (p.y + q.y) * (p.y + q.y) + (p.z + q.z) * (p.z + q.z) +
                               (p.w + q.w) * (p.w + q.w));
    return 4.0 * std::atan2(std::min(e, f), std::max(e, f));
}

/// The fit IRLS starts problem g from: RobustOptions::start[g] where given and usable, else the plain fit.
inline const AlignResult& robustStart(const RobustOptions& o, std::size_t g, const AlignResult& plain) {
    if (o.start.empty()) return plain;
    const AlignResult& s = o.start[g];
    const bool usable =
        !(s.flags & (kAlignNonFinite | kAlignBadWeight)) &&
        std::isfinite(s.q.x + s.q.y + s.q.z + s.q.w + s.scale + s.translation.x + s.translation.y + s.translation.z);
    return usable ? s : plain;
}

/// A problem without a robust fit: the plain fit, kAlignRobustFailed, weights 0, inliers false.
inline void robustFail(AlignResult& r, const AlignResult& plain, double* wOut, std::uint8_t* inOut, std::size_t n) {
    r = plain;
    r.flags |= kAlignRobustFailed;
    if (wOut) std::fill(wOut, wOut + n, 0.0);
    if (inOut) std::fill(inOut, inOut + n, std::uint8_t(0));
}

/// The outputs of a final weighted fit `fit` (covariance pending, weight = the sum of the weights it
/// was made with): per-point weights and inliers, weight, rmsd, covariance (align_robust.hpp).
/// false where every weight is 0 (the caller fails the problem).
template <class T>
bool robustFinish(AlignResult& fit, const Vec3T<T>* a, const Vec3T<T>* b, const T* w0, std::size_t n, RobustLoss loss,
                  double c, double* wOut, std::uint8_t* inOut) {
    const double wFit = fit.weight;
    double sw = 0, swr = 0, swrIn = 0;
    std::size_t nIn = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const double r = residualNorm(fit, a[i], b[i]);
        const double w = (w0 ? double(w0[i]) : 1.0) * robustFactor(loss, r, c);
        const bool in = r <= c;
        if (wOut) wOut[i] = w;
        if (inOut) inOut[i] = in ? 1 : 0;
        sw += w;
        swr += w * r * r;
        if (in) swrIn += w * r * r, ++nIn;
    }
    if (!(sw > 0) || !(wFit > 0)) return false;
    fit.weight = sw;
    fit.rmsd = std::sqrt(std::max(swr, 0.0) / sw);
    const double keep = fit.rmsd;
    fit.rmsd = std::sqrt(std::max(swrIn, 0.0) / wFit);  // sigma^2 of the inliers (see finishCovariance)
    finishCovariance(fit, nIn);
    fit.rmsd = keep;
    return true;
}

}  // namespace quatvk::solve
