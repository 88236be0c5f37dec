// Rigid transforms as batched element-wise operations, on the GPU (quatvk::gpu, float32 data) and
// on the CPU reference (quatvk::cpu, double arithmetic for float and double spans), with the same
// span signatures as the rotation operations (ops.hpp, cpu.hpp).
//
// A pose is 7 values x, y, z, w, tx, ty, tz: the quaternion of its rotation (scalar last) and its
// translation; it maps a point p to p' = R p + t (column vectors). Conventions and policies:
//  - The rotation of a pose is that of q/|q| (non-unit quaternions are accepted, as rotate's).
//    poseCompose multiplies the quaternions without normalising (as multiply) and poseInverse
//    conjugates (the same norm): normalise where a pose is kept through long chains. Every
//    conversion that produces a quaternion (poseFromMatrix4, poseFromExpCoords, poseFromDualQuat,
//    and the real part of poseToDualQuat) gives a unit quaternion with the canonical sign w >= 0.
//  - Non-finite input (a NaN or an infinity in any value of an element): an output element of all
//    NaN, except poseFromMatrix4, which refuses it (below). A zero quaternion gives NaN.
//  - Broadcasting as rotate / multiply: poseApply and poseApplyInverse take one pose for all
//    points or one per point; poseCompose takes one or n poses on either side.
//  - Sizes are checked (InvalidArgument naming the argument); poseFromMatrix4 and
//    poseFromDualQuat check their values too, on both paths, before any result is written
//    (InvalidArgument naming the index of the first bad element).
#pragma once

#include <cstddef>
#include <span>

#include "quatvk/context.hpp"
#include "quatvk/types.hpp"

namespace quatvk {

/// A rigid transform: unit quaternion (x, y, z, w) of the rotation, then the translation t.
template <class T> struct PoseT {
    QuatT<T> q;
    Vec3T<T> t;
    static constexpr PoseT identity() { return {QuatT<T>::identity(), {T(0), T(0), T(0)}}; }
};
/// 4x4 homogeneous matrix, row-major m[4*r + c], column vectors: [R t; 0 0 0 1].
template <class T> struct Mat4T {
    T m[16];
    constexpr T operator()(int r, int c) const { return m[4 * r + c]; }
    constexpr T& operator()(int r, int c) { return m[4 * r + c]; }
};
/// Exponential coordinates (scipy's RigidTransform.as_exp_coords): the rotation vector phi, then
/// v = J_l(phi)^-1 t, so that t = J_l(phi) v (J_l: the left Jacobian of SO(3)).
template <class T> struct ExpCoordsT {
    Vec3T<T> rotvec;
    Vec3T<T> v;
};
/// Unit dual quaternion: real part q (x, y, z, w), dual part d = 1/2 (t, 0) * q (Hamilton product,
/// x, y, z, w). (q, d) and (-q, -d) are the same transform.
template <class T> struct DualQuatT {
    QuatT<T> real;
    QuatT<T> dual;
};

using Pose = PoseT<float>;
using Posed = PoseT<double>;
using Mat4 = Mat4T<float>;
using Mat4d = Mat4T<double>;
using ExpCoords = ExpCoordsT<float>;
using ExpCoordsd = ExpCoordsT<double>;
using DualQuat = DualQuatT<float>;
using DualQuatd = DualQuatT<double>;

static_assert(sizeof(Pose) == 28 && offsetof(Pose, t) == 16);
static_assert(sizeof(Mat4) == 64);
static_assert(sizeof(ExpCoords) == 24 && offsetof(ExpCoords, v) == 12);
static_assert(sizeof(DualQuat) == 32 && offsetof(DualQuat, dual) == 16);

}  // namespace quatvk

namespace quatvk::cpu {

/// p' = R p + t. pose may have size 1 (one pose for every point).
template <class T> void poseApply(std::span<const PoseT<T>> pose, std::span<const Vec3T<T>> p, std::span<Vec3T<T>> out);
/// p' = R^T (p - t), the inverse transform. pose may have size 1.
template <class T>
void poseApplyInverse(std::span<const PoseT<T>> pose, std::span<const Vec3T<T>> p, std::span<Vec3T<T>> out);
/// a o b (b first, then a): q = qa qb, t = ta + Ra tb. a or b may have size 1 (broadcast).
template <class T> void poseCompose(std::span<const PoseT<T>> a, std::span<const PoseT<T>> b, std::span<PoseT<T>> out);
/// The inverse transform: q' = conj(q), t' = -R^T t.
template <class T> void poseInverse(std::span<const PoseT<T>> pose, std::span<PoseT<T>> out);
/// [R t; 0 0 0 1], row-major.
template <class T> void poseToMatrix4(std::span<const PoseT<T>> pose, std::span<Mat4T<T>> out);
/// The pose of a homogeneous matrix: the translation column, and the rotation of the 3x3 part as
/// fromAnyMatrix gives it (scipy's from_matrix: the quaternion formula, normalised; w >= 0).
/// Refuses (InvalidArgument naming the index, nothing written) a matrix with a non-finite entry,
/// a last row other than exactly 0 0 0 1, or a 3x3 part with determinant <= 0.
template <class T> void poseFromMatrix4(std::span<const Mat4T<T>> m, std::span<PoseT<T>> out);
/// Exponential coordinates: rotation vector (angle in [0, pi], the canonical sign's) and
/// v = J_l^-1 t. Stable at every angle (a series near 0; exact at pi).
template <class T> void poseToExpCoords(std::span<const PoseT<T>> pose, std::span<ExpCoordsT<T>> out);
/// The pose of exponential coordinates: q = fromRotvec(phi) (any angle: the GPU reduces angles
/// above 16 rad on the host in double, as fromRotvec), t = J_l(phi) v with the unreduced phi.
template <class T> void poseFromExpCoords(std::span<const ExpCoordsT<T>> e, std::span<PoseT<T>> out);
/// Unit dual quaternion: real part q/|q| with w >= 0, dual part 1/2 (t, 0) * real.
template <class T> void poseToDualQuat(std::span<const PoseT<T>> pose, std::span<DualQuatT<T>> out);
/// The pose of a dual quaternion (r, d), any scale: q = r/|r| with w >= 0, t = 2 vec(d * conj(r)) /
/// |r|^2. Refuses (InvalidArgument naming the index, nothing written) a zero real part.
template <class T> void poseFromDualQuat(std::span<const DualQuatT<T>> d, std::span<PoseT<T>> out);

}  // namespace quatvk::cpu

namespace quatvk::gpu {

void poseApply(Context& ctx, std::span<const Pose> pose, std::span<const Vec3> p, std::span<Vec3> out);
void poseApplyInverse(Context& ctx, std::span<const Pose> pose, std::span<const Vec3> p, std::span<Vec3> out);
void poseCompose(Context& ctx, std::span<const Pose> a, std::span<const Pose> b, std::span<Pose> out);
void poseInverse(Context& ctx, std::span<const Pose> pose, std::span<Pose> out);
void poseToMatrix4(Context& ctx, std::span<const Pose> pose, std::span<Mat4> out);
void poseFromMatrix4(Context& ctx, std::span<const Mat4> m, std::span<Pose> out);
void poseToExpCoords(Context& ctx, std::span<const Pose> pose, std::span<ExpCoords> out);
void poseFromExpCoords(Context& ctx, std::span<const ExpCoords> e, std::span<Pose> out);
void poseToDualQuat(Context& ctx, std::span<const Pose> pose, std::span<DualQuat> out);
void poseFromDualQuat(Context& ctx, std::span<const DualQuat> d, std::span<Pose> out);

}  // namespace quatvk::gpu

namespace quatvk::compare {

/// Poses: the quaternion error (compare::quat with canonicalSign: the sign of the reference, or
/// either where its w is within kQuatTol of 0) and the translation error relative to
/// max(1, |t_ref|), the larger. NaN anywhere gives NaN.
double pose(const Pose& got, const Posed& ref);
/// Homogeneous matrices: rotation entries absolute, the translation column relative to max(1, |t_ref|).
double matrix4(const Mat4& got, const Mat4d& ref);
/// Exponential coordinates: the rotation vector as compare::rotvec; v relative to max(1, |v_ref|),
/// against the reference of the rotation vector the result took (near pi: phi or -phi).
double expCoords(const ExpCoords& got, const ExpCoordsd& ref);
/// Dual quaternions, the sign of either pair: real part absolute, dual part relative to max(1, 2|d_ref|).
double dualQuat(const DualQuat& got, const DualQuatd& ref);

}  // namespace quatvk::compare
