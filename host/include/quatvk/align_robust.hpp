// Robust alignment: align / alignGroups (quatvk/align.hpp) with a robust loss, solved by
// iteratively reweighted least squares (IRLS).
//
// Each iteration takes every point's residual r_i = |b_i - (s R a_i + t)| under the current fit,
// its weight w_i = w0_i psi(r_i) / r_i (w0: the given weights, 1 without; at r = 0 the limit,
// w0_i) and refits the weighted Horn problem. With u = r / c (c: the threshold):
//   huber          w/w0 = 1 for r <= c, c / r beyond            (tuning constant k = 1.345)
//   cauchy         w/w0 = 1 / (1 + u^2)                        (k = 2.385)
//   gemanMcClure   w/w0 = 1 / (1 + u^2)^2                      (k = 2.0)
//   tls            w/w0 = 1 for r <= c, 0 beyond (truncated least squares, k = 2.0)
// Start: the plain fit (or RobustOptions::start). tls is started from the Huber fit with the same c
// (a warm start: from the plain fit it loses groups with a quarter of outliers), then iterated
// itself; from a given start it runs directly. Stop per problem
// when the rotation changes by at most 1e-9 rad (GPU: 1e-6) and no weight factor psi(r)/r by more
// than 1e-8 (GPU: 1e-5) from one iteration to the next, or after maxIterations refits (each phase
// of tls counts its own).
// Threshold c: RobustOptions::threshold in the data's units, or (none given) k * 1.4826 * MAD,
// MAD = the median of the residual norms r_i (their deviation from zero) under the current fit,
// re-estimated before every refit (the first from the start fit) and once more from the final fit
// (the c of the outputs), per problem, at least 1e-6 of the target points' rms spread (so that an
// exact fit of most points keeps a positive c). (Estimated from the plain fit alone, c stays at the
// size of the plain fit's errors, which gross outliers make large: with 16 points and a quarter of
// outliers 5 to 10 spreads away no loss recovered the groups.) Re-estimated, Geman-McClure recovered
// every such group and Cauchy and TLS about 99 in 100, Huber (influence bounded, never zero) stays
// biased: give a threshold where the noise level is known (a few sigma of the residual norm). On
// the GPU path the estimate costs a host pass over the residuals per iteration.
// IRLS is a local method: from a plain fit far off it can settle in a wrong minimum (with a 5-sigma
// threshold 1 group in 3000 of such data did, on both paths alike); where that matters, start from
// a RANSAC fit (RobustOptions::start).
// The result (AlignResult) is the last weighted fit: q, matrix, translation, scale, eigenvalues
// as of the weighted Horn problem; the per-point outputs are taken under that fit:
//   weights[i]  w0_i psi(r_i) / r_i (the final IRLS weights), inliers[i]  r_i <= c;
// AlignResult::weight = sum of these weights, rmsd = sqrt(sum w r^2 / sum w) with them (always
// from the residuals, in double; AlignOptions::rmsdPass is not used). Covariance: as align.hpp,
// with the IRLS weights as relative inverse variances, and the noise level estimated from the
// inliers alone, sigma^2 = sum_{r_i <= c} w_i r_i^2 / (3 N_in - 6): outliers (small weights, large
// residuals) do not inflate it (a fit with outliers has about the inlier-only fit's covariance).
// No covariance (NaN, kAlignNoCovariance) with fewer than 3 inliers.
//
// kAlignRobustFailed (align.hpp): no robust fit could be made: fewer than 3 points, the plain fit
// flagged kAlignNonFinite or kAlignBadWeight, or every point rejected (all weights 0). The
// result is then the plain fit (its flags and covariance, plus kAlignRobustFailed), weights 0 and
// inliers false; never a NaN rotation.
// RobustLoss::none: the plain call (align / alignGroups), bit for bit; weights = the given
// weights (1 without), inliers all true.
// Bad options: an unknown loss, a threshold <= 0 or not finite, maxIterations < 1, a start of
// another size than the problems, weightsOut / inliersOut not one per point: quatvk::InvalidArgument.
//
// quatvk::gpu: each iteration is one dispatch over all problems (shaders/align_irls.comp: the
// residuals under the current fit, the new weights and the weighted sums in one read), the 4x4
// finish on the host in double. Problems the device's float32 sums cannot hold as the plain path
// does (above 4096 points, weights or coordinates that the plain path rescales, sums that
// cancelled) are solved by the double reference on the host, as are the per-point outputs. GPU
// and CPU rotations agree within the stopping tolerance plus kAlignRotationTol (tests: 2e-5 rad).
// quatvk::cpu: the double reference, the same rules in double.
#pragma once

#include <cstdint>
#include <optional>
#include <span>

#include "quatvk/align.hpp"

namespace quatvk {

enum class RobustLoss : std::uint32_t { none = 0, huber = 1, cauchy = 2, gemanMcClure = 3, tls = 4 };

struct RobustOptions {
    RobustLoss loss = RobustLoss::none;
    std::optional<double> threshold;  ///< c in the data's units; none: k * 1.4826 * MAD (see above)
    int maxIterations = 50;           ///< refits per phase, >= 1
    /// Empty: IRLS starts from the plain fit. Else one fit per problem (e.g. a RANSAC hypothesis'
    /// refit) to start from instead: the estimated threshold comes from its residuals and tls runs
    /// without the Huber warm start. A start that is not a usable fit (flags kAlignNonFinite or
    /// kAlignBadWeight, a non-finite rotation or translation) is replaced by the plain fit.
    std::span<const AlignResult> start;
};

/// The tuning constant k of a loss (1.345, 2.385, 2.0, 2.0; none: 0).
double robustTuning(RobustLoss loss);
/// The loss named "none", "huber", "cauchy", "geman_mcclure" or "tls"; quatvk::InvalidArgument
/// for another name.
RobustLoss robustLossFromName(const char* name);

namespace cpu {

/// As align with a robust loss; weightsOut and inliersOut: empty or one per point.
template <class T>
AlignResult alignRobust(std::span<const Vec3T<T>> src, std::span<const Vec3T<T>> dst, std::span<const T> weights,
                        AlignOptions options, RobustOptions robust, std::span<double> weightsOut = {},
                        std::span<std::uint8_t> inliersOut = {});
/// As alignGroups with a robust loss; weightsOut and inliersOut: empty or one per point.
template <class T>
void alignGroupsRobust(std::span<const Vec3T<T>> src, std::span<const Vec3T<T>> dst,
                       std::span<const std::uint32_t> offsets, std::span<AlignResult> out, std::span<const T> weights,
                       AlignOptions options, RobustOptions robust, std::span<double> weightsOut = {},
                       std::span<std::uint8_t> inliersOut = {});

}  // namespace cpu

namespace gpu {

AlignResult alignRobust(Context& ctx, std::span<const Vec3> src, std::span<const Vec3> dst,
                        std::span<const float> weights, AlignOptions options, RobustOptions robust,
                        std::span<double> weightsOut = {}, std::span<std::uint8_t> inliersOut = {});
void alignGroupsRobust(Context& ctx, std::span<const Vec3> src, std::span<const Vec3> dst,
                       std::span<const std::uint32_t> offsets, std::span<AlignResult> out,
                       std::span<const float> weights, AlignOptions options, RobustOptions robust,
                       std::span<double> weightsOut = {}, std::span<std::uint8_t> inliersOut = {});

}  // namespace gpu

}  // namespace quatvk
