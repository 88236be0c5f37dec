// The CPU reference path: double-precision arithmetic, independent of the shaders, with the same
// batched span signatures as the GPU operations in ops.hpp (minus the Context). Each function is
// instantiated for float and double element types; the arithmetic is double in both.
//
// Shared conventions:
//  - Span sizes must match (an InvalidArgument names the argument otherwise). Where documented, an
//    input of size 1 is broadcast to all outputs.
//  - Quaternion -> X conversions use the rotation of q/|q| (non-unit input is accepted).
//  - X -> quaternion conversions return the canonical sign: w >= 0 (see canonical()).
//  - Which calls normalise: normalize; every X -> quaternion conversion returns a unit quaternion;
//    rotate and the quaternion -> X conversions use q/|q|. multiply, conjugate and inverse do not
//    normalise their results: a product of float32 unit quaternions is off the unit sphere by a few
//    ulp and chains of products compound it, so normalize the product where it is kept (Python's
//    Rotation.__mul__ calls multiply, then normalize, as scipy's normalises).
//  - Non-finite input (GPU and CPU alike): an input element with a NaN or an infinity in any
//    component gives an output element of all NaN (toEuler: gimbal flag 0); conjugate, a sign
//    flip, passes values through. A zero quaternion gives NaN. Every finite float32 input gives a
//    finite result that is the rotation of that input: components from 1e-38 to FLT_MAX (the GPU
//    scales by a power of two before squaring; subnormal components may be flushed to zero by a
//    device), angles of any size (the GPU path reduces angles above 16 rad on the host in double;
//    measured GPU-vs-CPU error 1.7e-7 per component up to 3e38 rad). Only a result that float32
//    cannot hold (a rotated point beyond FLT_MAX, the inverse of a quaternion below 1e-38) is inf.
//    Matrices are not checked: fromMatrix of a non-orthogonal, scaled or reflection matrix is
//    Shepperd's formula on the given entries, normalised (the same on both paths).
#pragma once

#include <cstdint>
#include <span>

#include "quatvk/types.hpp"

namespace quatvk::cpu {

/// q/|q|. A zero quaternion gives NaNs.
template <class T> void normalize(std::span<const QuatT<T>> q, std::span<QuatT<T>> out);
/// (-x, -y, -z, w).
template <class T> void conjugate(std::span<const QuatT<T>> q, std::span<QuatT<T>> out);
/// q* / |q|^2 (equals the conjugate for unit q). A zero quaternion gives NaNs.
template <class T> void inverse(std::span<const QuatT<T>> q, std::span<QuatT<T>> out);
/// Hamilton product a*b (applies b first, then a). a or b may have size 1 (broadcast).
template <class T> void multiply(std::span<const QuatT<T>> a, std::span<const QuatT<T>> b, std::span<QuatT<T>> out);
/// p' = q p q* for unit q (q is normalised first). q may have size 1 (broadcast to all points).
template <class T> void rotate(std::span<const QuatT<T>> q, std::span<const Vec3T<T>> p, std::span<Vec3T<T>> out);

template <class T> void toMatrix(std::span<const QuatT<T>> q, std::span<Mat3T<T>> out);
/// Shepperd's method: branch on the largest of trace and the diagonal. A matrix that is not
/// exactly orthogonal gives the normalised quaternion of that branch (not the nearest rotation).
template <class T> void fromMatrix(std::span<const Mat3T<T>> m, std::span<QuatT<T>> out);

/// Rotation vector axis * angle, angle in [0, pi] (the w >= 0 representative).
template <class T> void toRotvec(std::span<const QuatT<T>> q, std::span<Vec3T<T>> out);
template <class T> void fromRotvec(std::span<const Vec3T<T>> v, std::span<QuatT<T>> out);

/// Axis (unit) and angle in [0, pi]; the identity gives axis (1, 0, 0), angle 0.
template <class T> void toAxisAngle(std::span<const QuatT<T>> q, std::span<AxisAngleT<T>> out);
/// The axis is normalised; a zero axis gives the identity.
template <class T> void fromAxisAngle(std::span<const AxisAngleT<T>> a, std::span<QuatT<T>> out);

/// Euler angles of q in `seq` (scipy's ranges: first and third angle in [-pi, pi], second in
/// [-pi/2, pi/2] for Tait-Bryan or [0, pi] for proper Euler sequences). At gimbal lock the third
/// angle is set to 0 (scipy's rule) and gimbal[i] = 1, else 0. `gimbal` may be empty.
template <class T>
void toEuler(std::span<const QuatT<T>> q, EulerSeq seq, std::span<Vec3T<T>> angles,
             std::span<std::uint8_t> gimbal = {});
template <class T> void fromEuler(std::span<const Vec3T<T>> angles, EulerSeq seq, std::span<QuatT<T>> out);

/// Modified Rodrigues parameters p = axis * tan(angle / 4) of q/|q| (scipy's as_mrp): the
/// rotation's parameters with |p| <= 1, those of the canonical sign (w >= 0): xyz / (1 + w) of the
/// unit quaternion. At 180 degrees |p| = 1 (w = 0: the canonical rule picks between p and -p).
template <class T> void toMrp(std::span<const QuatT<T>> q, std::span<Vec3T<T>> out);
/// The unit quaternion (w >= 0) of the modified Rodrigues parameters p (scipy's from_mrp, then
/// the canonical sign): (2p, 1 - |p|^2) / (1 + |p|^2). Any finite p: |p| > 1 is a rotation beyond
/// 180 degrees (p and its shadow -p / |p|^2 give the same rotation).
template <class T> void fromMrp(std::span<const Vec3T<T>> p, std::span<QuatT<T>> out);
/// Canonical sign: w > 0, or for w == 0 the first non-zero of x, y, z positive.
template <class T> QuatT<T> canonical(QuatT<T> q);

}  // namespace quatvk::cpu
