// Numeric thresholds shared by the CPU reference and the GPU shaders. Each is stated once here so
// that both paths (and the tests that compare them) use the same number.
#pragma once

namespace quatvk {

/// Gimbal-lock threshold for Euler angles, in radians: toEuler reports gimbal lock (and sets the
/// third angle to 0, scipy's rule) when the middle angle is within kGimbalEps of its lock value
/// (0 or pi for proper Euler sequences, -pi/2 or +pi/2 for Tait-Bryan sequences). The same
/// threshold is used by the CPU reference and the GPU path. It is chosen to sit above the
/// float32 rounding of the middle angle (about 1e-7 rad for unit quaternions stored as float),
/// so that a float input that is exactly at gimbal lock is still detected as such; scipy itself
/// uses 1e-7 for double input.
inline constexpr double kGimbalEps = 1e-6;

}  // namespace quatvk

namespace quatvk {

// Accuracy contract of the GPU path (float32 data) against the double CPU reference, checked by
// the tests and by `quatvk validate` on every device. Max absolute error per component.
inline constexpr double kQuatTol = 2e-6;     ///< quaternion components (unit quaternions)
inline constexpr double kMatrixTol = 2e-6;   ///< rotation-matrix entries
inline constexpr double kAngleTol = 4e-6;    ///< angles in radians (rotation vectors, axis-angle, Euler)
inline constexpr double kPointRelTol = 2e-6; ///< rotated points, relative to max(1, |p|)

}  // namespace quatvk
