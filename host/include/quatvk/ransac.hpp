// RANSAC rigid alignment: rotation and translation from point correspondences with gross outliers,
// batched over independent problems (quatvk/align.hpp has the plain least-squares fit).
//
// Per problem of N points (a_i -> b_i), with threshold T, H = RansacOptions::hypotheses, seed S:
//  1. Hypotheses: hypothesis h (0 <= h < H) draws 3 distinct point indices with a counter-based
//     integer hash of (S, problem, h, draw) (ransacSample below: the same indices on the GPU and the
//     CPU, run to run), and fits them exactly by the triad method: the frame of (a1 - a0,
//     (a1 - a0) x (a2 - a0)) onto the same frame of the b's, centred on the sample's centroids.
//     Samples whose source or target triangle is degenerate (coincident or collinear points:
//     |u x v| <= kRansacCollinear |u| |v|) score nothing.
//  2. Score: the number of points with |b - (R a + t)| <= T; ties go to the lower MSAC cost
//     sum min(|r|^2, T^2), then to the lower hypothesis index. GPU: one invocation per (problem,
//     hypothesis) in one dispatch for all problems (float32); CPU: the same in double.
//  3. Refinement: the inliers of the best hypothesis are fitted by Horn's method (alignGroups on
//     the inlier points alone, i.e. weights 1 for the inliers and 0 for the rest, with N = the
//     inlier count in the covariance), the inliers selected again under the refined fit, and so on
//     until the set stops changing (at most RansacOptions::refineIterations fits). A re-selection
//     that leaves fewer than 3 points keeps the previous fit. The result is the Horn fit of the
//     final inlier set: rotation, translation, rmsd over the inliers, covariance (align.hpp) and
//     flags of that fit, weight = the inlier count; scale is 1 (rigid).
// No consensus (fewer than 3 points, no non-degenerate sample, or no hypothesis with at least 3
// inliers): flags = kAlignNoConsensus, identity, zero translation, rmsd 0, weight 0, eigenvalues 0,
// covariance NaN, no inliers. Points with NaN or infinity are never inliers (a sample holding one
// scores nothing).
// Deterministic: the same inputs, options and Context give the same bits. The GPU (float32 scores)
// and the CPU reference (double) may choose different hypotheses where scores tie closely, and
// then may end at different inlier sets; for the same inlier set both fits agree within
// kAlignRotationTol (align.hpp).
#pragma once

#include <cstdint>
#include <span>

#include "quatvk/align.hpp"

namespace quatvk {

/// AlignResult::flags bit: no consensus (see the header comment). Joins the AlignFlags bits.
inline constexpr std::uint32_t kAlignNoConsensus = 1u << 6;

/// |u x v| <= kRansacCollinear |u| |v| for the sample's edge vectors: the sample is degenerate.
inline constexpr double kRansacCollinear = 1e-4;

/// The most hypotheses per problem.
inline constexpr std::uint32_t kRansacMaxHypotheses = 1u << 20;

struct RansacOptions {
    /// Inlier threshold on the residual norm |b - (R a + t)|, in data units; required > 0, finite.
    double threshold = 0;
    std::uint32_t hypotheses = 256;      ///< per problem, 1 .. kRansacMaxHypotheses
    std::uint64_t seed = 0;              ///< of the sample hash
    std::uint32_t refineIterations = 8;  ///< the most Horn fits of the refinement, 1 .. 100
};

/// The 32-bit hash of (seed, problem, hypothesis, draw) that draws the samples (also in
/// shaders/align_ransac.comp, bit for bit): murmur3's finaliser chained over the words.
constexpr std::uint32_t ransacMix(std::uint32_t x) {
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return x;
}
constexpr std::uint32_t ransacHash(std::uint64_t seed, std::uint32_t problem, std::uint32_t hypothesis,
                                   std::uint32_t draw) {
    std::uint32_t h = ransacMix(std::uint32_t(seed) ^ 0x9e3779b9u);
    h = ransacMix(h ^ std::uint32_t(seed >> 32));
    h = ransacMix(h ^ problem);
    h = ransacMix(h ^ hypothesis);
    return ransacMix(h ^ draw);
}
/// The 3 distinct indices (0 .. n - 1, n >= 3) of hypothesis h of a problem.
constexpr void ransacSample(std::uint64_t seed, std::uint32_t problem, std::uint32_t h, std::uint32_t n,
                            std::uint32_t idx[3]) {
    std::uint32_t i0 = ransacHash(seed, problem, h, 0) % n;
    std::uint32_t i1 = ransacHash(seed, problem, h, 1) % (n - 1);
    std::uint32_t i2 = ransacHash(seed, problem, h, 2) % (n - 2);
    if (i1 >= i0) ++i1;
    const std::uint32_t lo = i0 < i1 ? i0 : i1, hi = i0 < i1 ? i1 : i0;
    if (i2 >= lo) ++i2;
    if (i2 >= hi) ++i2;
    idx[0] = i0, idx[1] = i1, idx[2] = i2;
}

namespace cpu {

/// Problems in ragged groups (CSR offsets as alignGroups; one problem: offsets {0, N}); out has one
/// entry per group; inliers: empty (not wanted) or one flag per point (1 = inlier of its problem's
/// result). The double-precision reference. Throws quatvk::InvalidArgument naming the option or
/// argument that is wrong (RansacOptions::threshold, ::hypotheses, ::refineIterations; dst, inliers, offsets).
template <class T>
void alignRansac(std::span<const Vec3T<T>> src, std::span<const Vec3T<T>> dst, std::span<const std::uint32_t> offsets,
                 std::span<AlignResult> out, std::span<std::uint8_t> inliers, const RansacOptions& options);

}  // namespace cpu

namespace gpu {

/// As cpu::alignRansac, float32 data, the hypotheses scored on the device (one dispatch for all
/// problems and hypotheses where the device's limits hold them: a binding holds the points of
/// the problems, maxComputeWorkGroupCount the hypotheses; else several, cut between problems).
/// A problem whose points exceed one storage binding is refused (InvalidArgument).
void alignRansac(Context& ctx, std::span<const Vec3> src, std::span<const Vec3> dst,
                 std::span<const std::uint32_t> offsets, std::span<AlignResult> out, std::span<std::uint8_t> inliers,
                 const RansacOptions& options);

}  // namespace gpu

}  // namespace quatvk
