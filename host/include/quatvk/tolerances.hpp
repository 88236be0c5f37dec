// Every numeric bound of the library in one place: the thresholds shared by the CPU reference and
// the GPU shaders, and the accuracy contract of the GPU path (float32 data) against the double CPU
// reference that the tests, `quatvk validate`, the CLI's --check and the benches use. Each is
// stated once here so that every path (and every test that compares them) uses the same number.
// slerp.hpp and align.hpp include this header, so the names are visible wherever the operations
// are.
#pragma once

namespace quatvk {

// ---- thresholds that change results (the CPU reference and the GPU path use the same) ----------

/// Gimbal-lock threshold for Euler angles, in radians: toEuler reports gimbal lock (and sets the
/// third angle to 0, scipy's rule) when the middle angle is within kGimbalEps of its lock value
/// (0 or pi for proper Euler sequences, -pi/2 or +pi/2 for Tait-Bryan sequences). The same
/// threshold is used by the CPU reference and the GPU path. It is chosen to sit above the
/// float32 rounding of the middle angle (about 1e-7 rad for unit quaternions stored as float),
/// so that a float input that is exactly at gimbal lock is still detected as such; scipy itself
/// uses 1e-7 for double input.
inline constexpr double kGimbalEps = 1e-6;

/// Relative eigenvalue gap below which an align / mean problem is flagged kAlignDegenerate (see
/// AlignFlags in align.hpp). The float32 sums of the GPU path carry relative errors near 1e-7, so
/// this sits 100x above them; it flags points within about 0.2 % of their spread from a line.
inline constexpr double kAlignDegenerateGap = 1e-5;

/// poseSclerp / posePow (quatvk/pose_motion.hpp) on the GPU: items with |t| above this are computed
/// on the host in double (the float32 rounding of the interpolated angle grows with |t|), so the
/// GPU's bound kPoseTol * max(1, |t|, |1 - t|) never exceeds 5 kPoseTol.
inline constexpr double kSclerpDeviceMaxT = 4.0;

// ---- accuracy contract: max absolute error per component unless stated -------------------------

inline constexpr double kQuatTol = 2e-6;      ///< quaternion components (unit quaternions)
inline constexpr double kMatrixTol = 2e-6;    ///< rotation-matrix entries
inline constexpr double kAngleTol = 4e-6;     ///< angles in radians (rotation vectors, axis-angle, Euler)
inline constexpr double kPointRelTol = 2e-6;  ///< rotated points, relative to max(1, |p|)
inline constexpr double kMrpTol = 2e-6;       ///< modified Rodrigues parameters (|p| <= 1) of toMrp
inline constexpr double kSkinRelTol = 2e-6;   ///< skinned points (skin.hpp), relative to max(1, |p|)
/// Rigid transforms (quatvk/pose.hpp): quaternion components and rotation entries absolute,
/// translations relative to max(1, |t|) (compare::pose, matrix4, dualQuat). poseApply and
/// poseApplyInverse are held to kPointRelTol: relative to max(1, |p'|).
inline constexpr double kPoseTol = 2e-6;
/// Exponential coordinates of poseToExpCoords: the rotation vector in radians (as kAngleTol), the
/// translation part relative to max(1, |v|) (compare::expCoords).
inline constexpr double kExpCoordsTol = 4e-6;

/// Within this many radians of pi a rotation vector v and -v (an axis-angle axis and its
/// negation) describe the same rotation up to rounding; compare::rotvec / axisAngle accept either.
inline constexpr double kAntipodalEps = 1e-5;

/// Accuracy bound of SLERP/NLERP on the GPU, per quaternion component, unit inputs, t in [0, 1]
/// (outside: kSlerpTol * max(1, |t|, |1 - t|)). Keyframe tracks: the same inside the range.
inline constexpr double kSlerpTol = 1e-6;
/// Below this |dot| of the normalised inputs the shortest arc is decided by rounding; comparisons
/// (compare::slerp) accept either arc there.
inline constexpr double kSlerpArcEps = 1e-6;
/// Cubic-spline tracks and rotation splines: quaternion components (sign-consistent keys,
/// moderate tangents).
inline constexpr double kSplineTol = 2 * kSlerpTol;
/// Rotation-spline rates and accelerations: the error of each component counts against
/// kRateAbsTol + kRateRelTol * |reference vector| (accelerations: max(|reference|,
/// |reference rate|^2)); the check passes at ratio <= 1 (compare::splineRate, splineAcceleration).
inline constexpr double kRateAbsTol = 1e-6;
inline constexpr double kRateRelTol = 1e-5;

/// align / mean rotations, in radians, where the problem is well conditioned: a relative
/// eigenvalue gap (lambda0 - lambda1) / max |lambda_i| (the norm of Horn's 4x4 matrix: lambda0
/// unless a reflection fits better than any rotation) of at least kAlignWellConditionedGap. Below it
/// the float32 sums move the answer by about 5e-7 rad / (relative gap): the bound is multiplied by
/// the conditioning allowance max(1, kAlignWellConditionedGap / relative gap)
/// (compare::alignAllowance, compare::alignRotation). Means of rotations: the same.
inline constexpr double kAlignRotationTol = 2e-6;
inline constexpr double kAlignWellConditionedGap = 0.25;
/// align rmsd from the residual pass (AlignOptions::rmsdPass), relative to the reference rmsd.
inline constexpr double kAlignRmsdRelTol = 1e-4;

}  // namespace quatvk
