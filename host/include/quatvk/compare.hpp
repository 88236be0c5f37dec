// Error measures between a float32 result and the double reference, as the validation contract
// defines them (tolerances.hpp). Shared by `quatvk validate`, `--check` and the tests.
#pragma once

#include "quatvk/types.hpp"

namespace quatvk::compare {

/// Max component difference. With canonicalSign, where the reference w is within kQuatTol of 0
/// (the w >= 0 sign is then decided by rounding), -q counts as the same answer.
double quat(const Quat& got, const Quatd& ref, bool canonicalSign);
double matrix(const Mat3& got, const Mat3d& ref);
/// Rotation vectors: at angle pi, v and -v are the same rotation.
double rotvec(const Vec3& got, const Vec3d& ref);
double axisAngle(const AxisAngle& got, const AxisAngled& ref);
/// Euler angles: max angle difference (mod 2 pi); where either side reports gimbal lock, the
/// angle of the rotation between what the two angle triples describe.
double euler(const Vec3& got, bool gotGimbal, const Vec3d& ref, bool refGimbal, const EulerSeq& seq);
/// Points: max component difference relative to max(1, |ref|).
double point(const Vec3& got, const Vec3d& ref);

/// Angle in radians of the rotation a^-1 b (a, b unit quaternions), sign-insensitive (q and -q
/// are the same rotation): 4 atan2(|a - s b|, |a + s b|) with s the sign of dot(a, b) (+1 at 0).
/// Accurate near 0, where 2 acos(|dot|) is not. NaN in, NaN out.
double rotationAngle(const Quatd& a, const Quatd& b);
/// The conditioning allowance of align and mean: max(1, kAlignWellConditionedGap / relgap) with
/// relgap = (eigenvalues[0] - eigenvalues[1]) / max_i |eigenvalues[i]| (descending eigenvalues of
/// the reference; the norm is eigenvalues[0] unless a reflection fits better than any rotation, as
/// with swapped point labels); kAlignRotationTol times it bounds the rotation error. Null: 1.
double alignAllowance(const double* eigenvalues);
/// rotationAngle(got, ref) / alignAllowance(eigenvalues): an align / mean rotation error in units
/// that kAlignRotationTol bounds (eigenvalues: the reference's; null: no allowance).
double alignRotation(const Quatd& got, const Quatd& ref, const double* eigenvalues);
/// A rotation spline's angular rate (rad/s): the max component difference over kRateAbsTol +
/// kRateRelTol |ref|; the check passes at <= 1.
double splineRate(const Vec3& got, const Vec3d& ref);
/// Its angular acceleration (rad/s^2): the same with |ref| replaced by max(|ref|, |refRate|^2).
/// The acceleration has terms quadratic in the rate; where they cancel (a natural end of a spline,
/// where the acceleration is 0) float32 keeps about 1e-7 of their size, not of the result's.
double splineAcceleration(const Vec3& got, const Vec3d& ref, const Vec3d& refRate);

}  // namespace quatvk::compare
