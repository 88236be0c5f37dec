// Rotation from point motion and the mean of rotations.
//
//  - align: Horn's absolute orientation (closed form with unit quaternions, 1987). Given source
//    points a_i, target points b_i and optional weights w_i >= 0, finds the rotation R (a unit
//    quaternion, w >= 0), the translation t and, if asked, the scale s minimising
//        sum_i w_i |b_i - (s R a_i + t)|^2 .
//    R is always a proper rotation (det R = +1): reflections are never returned, also where the
//    data are a mirror image (the best rotation is returned instead, as Umeyama's corrected SVD
//    solution and Eigen::umeyama do). The scale is the least-squares scale of Umeyama (1991),
//    Eigen::umeyama(src, dst, true) and scipy: s = lambda_max / sum w |a - abar|^2.
//  - mean: the quaternion mean of Markley et al. (2007): the principal eigenvector of
//    M = sum_i w_i q_i q_i^T (q_i normalised first). Sign-invariant (q and -q count the same),
//    and correct where averaging rotation matrices is not (the mean of +90 and -90 degrees about
//    y is the identity).
//
// Input ranges (GPU and CPU alike): any finite float32 points, quaternions and weights. The GPU
// path scales on the host where the device's float32 sums would overflow or underflow: each
// problem's weights by a power of two where they are subnormal, tiny or huge (1e-45 .. 3e38
// work), and the points of a problem whose sums overflowed (coordinates up to FLT_MAX) in a
// second pass from scaled copies; results mean the same (weight, eigenvalues, translation and
// rmsd are scaled back). NaN or infinity in points, quaternions or weights: flagged
// kAlignNonFinite (or kAlignBadWeight where the total weight is not finite), the same flags on
// both paths. Negative weights are used as given (the sums are linear): a total <= 0 is flagged
// kAlignBadWeight; a positive total with some negative weights is computed (not a least-squares
// fit any more) identically on both paths. A zero quaternion in a mean: kAlignNonFinite.
// Groups above 4096 items are reduced as single problems (many partials in double), so one
// large group is as accurate as the one-problem call (a single float32 accumulation was not).
//
// Both come as one problem of any size and as batches of independent problems in ragged groups:
// `offsets` (CSR) holds groups + 1 non-decreasing indices with offsets[0] = 0 and
// offsets[groups] = the number of points; group g is [offsets[g], offsets[g + 1]). Empty groups
// are allowed (they come back flagged).
//
// quatvk::gpu reduces the per-point sums on the device in float32, in many partial sums per
// problem without float atomics (results are bitwise identical run to run), and finishes each
// problem on the host in double. One problem: the sums are centred by a shift point (the rounded
// mean of a sample). Groups: one read of each group, its sums taken about running means that are
// merged block by block (Chan et al.), so they come centred and the means become the shifts; the
// distinct-point count for kAlignFewPoints is taken in the same read. The optional rmsd pass
// reads the data once more with the fit known. quatvk::cpu is the double-precision reference
// with the same signatures (centred exactly, two passes). Both share the host finish: Horn's 4x4
// symmetric eigenproblem, by cyclic Jacobi in double; the GPU path first tries a closed-form
// solve of the largest eigenpair (for groups four at a time in vector lanes), falling back to
// Jacobi wherever that one is not clearly sound. Measured speed: docs/performance.md.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>

#include "quatvk/context.hpp"
#include "quatvk/tolerances.hpp"
#include "quatvk/types.hpp"

namespace quatvk {

namespace detail {
struct ImplAccess;  // reaches Impl for the library's own code (internal)
}  // namespace detail

/// Bits of AlignResult::flags and MeanResult::flags (`quatvk align` prints them as an integer).
/// 0 = a sound, unique answer. A flagged problem still returns the best answer it has.
enum AlignFlags : std::uint32_t {
    /// Fewer than 3 distinct source points with positive weight (align), no quaternion at all
    /// (mean). Such an alignment is also flagged kAlignDegenerate.
    kAlignFewPoints = 1u << 0,
    /// The answer is not unique: coincident or collinear points (rotation about the line free),
    /// zero spread of the source or target, or an eigenvalue gap lambda0 - lambda1 at most
    /// kAlignDegenerateGap times the scale (align: sqrt(Saa Sbb), the bound of every eigenvalue of
    /// Horn's matrix; mean: the total weight). The rotation returned is the optimal one closest
    /// to the identity: the identity projected onto the eigenvectors whose eigenvalues lie within
    /// the gap of the largest (sign-invariant; the mean of +90 and -90 degrees about y is the
    /// identity, two points on a line give the smallest rotation that fits).
    kAlignDegenerate = 1u << 1,
    /// Total weight <= 0 or not finite; the answer is the identity with zero translation.
    kAlignBadWeight = 1u << 2,
    /// NaN or infinity in the input (the sums are not finite); the answer is the identity, zero
    /// translation, scale 1, rmsd and eigenvalues NaN.
    kAlignNonFinite = 1u << 3,
    /// The covariance could not be formed although no other flag is set: fewer than 3 points in
    /// all, a non-finite rmsd, or a singular (or nearly singular) information matrix. The
    /// covariance is all NaN here and wherever kAlignFewPoints, kAlignDegenerate, kAlignBadWeight or
    /// kAlignNonFinite is set (those flags are not joined by this one).
    kAlignNoCovariance = 1u << 4,
    /// A robust fit (quatvk/align_robust.hpp) could not be made: fewer than 3 points, a plain fit
    /// flagged kAlignNonFinite or kAlignBadWeight, or every point rejected; the result is the plain fit.
    kAlignRobustFailed = 1u << 5,
};

// kAlignDegenerateGap (the gap of kAlignDegenerate) and kAlignRotationTol (the accuracy contract
// of the GPU path: rotations within 2e-6 rad where the eigenvalue gap is at least 1/4 of the
// largest eigenvalue, elsewhere about 5e-7 rad / (relative gap); means of rotations 2e-6 rad) are
// in quatvk/tolerances.hpp, included here.

struct AlignOptions {
    bool scale = false;  ///< also fit the scale s (else s = 1)
    /// rmsd from the residuals b - (s R a + t) themselves, in a second pass over the data once
    /// the fit is known (GPU: a second submit that uploads the data again). false: rmsd from the
    /// sums of the first pass alone (see AlignResult::rmsd), faster, coarse for tight fits.
    bool rmsdPass = true;
};

struct AlignResult {
    Quatd q{0, 0, 0, 1};                        ///< the rotation, unit, canonical sign (w >= 0)
    Mat3d matrix{{1, 0, 0, 0, 1, 0, 0, 0, 1}};  ///< R(q), row-major, column vectors: b = s R a + t
    Vec3d translation{0, 0, 0};                 ///< t = bbar - s R abar
    double scale = 1;                           ///< s (1 unless AlignOptions::scale)
    double rmsd = 0;                            ///< sqrt(sum w |b - (s R a + t)|^2 / sum w) (see below)
    /// Eigenvalues of Horn's symmetric 4x4 matrix N of the centred weighted cross-covariance
    /// S = sum w (a - abar)(b - bbar)^T, descending. eigenvalues[0] = sum w (b - bbar).R(a - abar)
    /// at the optimum; eigenvalues[0] - eigenvalues[1] is the gap that decides uniqueness.
    double eigenvalues[4] = {0, 0, 0, 0};
    double weight = 0;        ///< sum w (the point count without weights)
    std::uint32_t flags = 0;  ///< AlignFlags bits
    /// First-order 6x6 covariance of (dtheta, dt), row-major, rows and columns dtheta_x, dtheta_y,
    /// dtheta_z (rad^2), dt_x, dt_y, dt_z (see below). All NaN where it cannot be formed (flags).
    double covariance[36] = {};
};
// covariance: the perturbation is b = (I + [dtheta]x) s R a + t + dt, i.e. J_i = [-[p_i - c]x, I]
// about the reference point c = t (p_i = s R a_i + t): dtheta is a small rotation vector in the
// destination frame and dt the error of the translation t exactly as returned, so
// R_fit ~ exp([dtheta]x) R_true and t_fit ~ t_true + dt (to first order).
// cov = sigma^2 H^-1, H = sum w J^T J, except that the rotation block's centred
// sum w (p - pbar)(p - pbar)^T is taken as sym(sum w (b - bbar)(p - pbar)^T) (the exact Hessian of the
// cost, the same to first order; it comes from the fit's own sums: no extra pass over the data).
// sigma^2 = sum w |b - (s R a + t)|^2 / (3N - 6) = W rmsd^2 / (3N - 6), N the number of points given
// (zero weights included), the weights taken as relative inverse variances (the covariance does not
// change when all weights are multiplied by one number; with unit weights sigma^2 =
// sum |r|^2 / (3N - 6)). With AlignOptions::scale the 6x6 is conditional on the fitted s: the
// scale's own uncertainty is not included. Same formula on both paths (double, on the host); GPU
// and CPU agree within the float32 sums' effects. Without AlignOptions::rmsdPass the rmsd of the
// sums is used (coarse for tight fits, see rmsd).
// rmsd: with AlignOptions::rmsdPass (the default) it is summed from the residuals in a second
// pass (GPU: float32 residuals of centred data, relative error ~1e-6 down to rmsd ~1e-7 times the
// spread). Without it, rmsd = sqrt((Sbb - 2 s lambda0 + s^2 Saa) / W) from the first pass's sums
// (Saa, Sbb: centred weighted sums of squares), as QCP and most Horn implementations do; the
// cancellation leaves rmsd^2 an absolute error of about 1e-7 (Saa + Sbb) / W on the GPU path
// (float32 sums; 1e-16 on the CPU reference): fine for rmsd well above 1e-3 of the spread,
// coarse below.

struct MeanResult {
    Quatd q{0, 0, 0, 1};                   ///< the mean rotation, unit, canonical sign (w >= 0)
    double eigenvalues[4] = {0, 0, 0, 0};  ///< of M = sum w q q^T, descending (sum = total weight)
    double weight = 0;                     ///< sum w (the count without weights)
    std::uint32_t flags = 0;               ///< AlignFlags bits
};

namespace cpu {

/// One problem. src and dst have the same size; weights empty (all 1) or one per point.
/// T = float or double; the arithmetic is double.
template <class T>
AlignResult align(std::span<const Vec3T<T>> src, std::span<const Vec3T<T>> dst, std::span<const T> weights = {},
                  AlignOptions options = {});
/// Independent problems in ragged groups (see the header comment); out has one entry per group.
template <class T>
void alignGroups(std::span<const Vec3T<T>> src, std::span<const Vec3T<T>> dst, std::span<const std::uint32_t> offsets,
                 std::span<AlignResult> out, std::span<const T> weights = {}, AlignOptions options = {});

/// Markley's mean of q (normalised first); weights empty (all 1) or one per quaternion.
template <class T> MeanResult mean(std::span<const QuatT<T>> q, std::span<const T> weights = {});
template <class T>
void meanGroups(std::span<const QuatT<T>> q, std::span<const std::uint32_t> offsets, std::span<MeanResult> out,
                std::span<const T> weights = {});

}  // namespace cpu

namespace gpu {

/// As cpu::align, float32 data; any number of points (chunked across bindings and submits).
AlignResult align(Context& ctx, std::span<const Vec3> src, std::span<const Vec3> dst,
                  std::span<const float> weights = {}, AlignOptions options = {});
/// As cpu::alignGroups; one invocation per group, as many groups per dispatch as the limits allow.
void alignGroups(Context& ctx, std::span<const Vec3> src, std::span<const Vec3> dst,
                 std::span<const std::uint32_t> offsets, std::span<AlignResult> out,
                 std::span<const float> weights = {}, AlignOptions options = {});

MeanResult mean(Context& ctx, std::span<const Quat> q, std::span<const float> weights = {});
void meanGroups(Context& ctx, std::span<const Quat> q, std::span<const std::uint32_t> offsets,
                std::span<MeanResult> out, std::span<const float> weights = {});

/// The same operations with device buffers kept from call to call, for repeated work. The free
/// functions above get fresh device memory per call; on direct-mapped devices such as lavapipe
/// the first touch of fresh memory (page faults) can cost more than the reduction itself, and a
/// workspace pays it once. A second pass over the same data in one call (the rmsd pass) copies
/// nothing. Holds up to one submit's worth of device memory (the device's per-batch budget).
/// On devices with staging copies it behaves as the free functions. It holds the Context's
/// implementation, so moving the Context keeps it working; destroy it before the Context that
/// last holds that implementation. Not thread-safe (one workspace per thread).
class AlignWorkspace {
public:
    explicit AlignWorkspace(Context& ctx);
    ~AlignWorkspace();
    AlignWorkspace(AlignWorkspace&&) noexcept;
    AlignWorkspace& operator=(AlignWorkspace&&) noexcept;
    AlignWorkspace(const AlignWorkspace&) = delete;
    AlignWorkspace& operator=(const AlignWorkspace&) = delete;

    AlignResult align(std::span<const Vec3> src, std::span<const Vec3> dst, std::span<const float> weights = {},
                      AlignOptions options = {});
    void alignGroups(std::span<const Vec3> src, std::span<const Vec3> dst, std::span<const std::uint32_t> offsets,
                     std::span<AlignResult> out, std::span<const float> weights = {}, AlignOptions options = {});
    MeanResult mean(std::span<const Quat> q, std::span<const float> weights = {});
    void meanGroups(std::span<const Quat> q, std::span<const std::uint32_t> offsets, std::span<MeanResult> out,
                    std::span<const float> weights = {});
    /// Device memory held, in bytes.
    std::size_t bytes() const;

    struct Impl;

private:
    friend struct detail::ImplAccess;
    std::unique_ptr<Impl> impl_;
};

}  // namespace gpu

}  // namespace quatvk
