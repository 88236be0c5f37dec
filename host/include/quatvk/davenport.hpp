// Davenport angles: the angles of three rotations about three given axes, the second axis
// orthogonal to the first and to the third (Shuster & Markley's generalisation of Euler angles,
// scipy 1.16's Rotation.as_davenport). For the basis axes of an Euler sequence they are that
// sequence's Euler angles (toEuler).
//
// Extrinsic (axes fixed) a, b, c about n1, n2, n3: R = R_n3(c) R_n2(b) R_n1(a); intrinsic (axes
// moving with the body): R = R_n1(a) R_n2(b) R_n3(c). Ranges (scipy's): first and third angle in
// [-pi, pi], the second in [-lambda, pi - lambda] where lambda in [0, pi] is the angle between n1
// and n3 (seen about n2); for an odd arrangement of the axes the second angle is negated, as in
// toEuler. At gimbal lock (the second angle within kGimbalEps of its lock values -lambda or
// pi - lambda) the third angle is 0 and the first one takes the whole rotation, gimbal[i] = 1.
#pragma once

#include <cstdint>
#include <span>

#include "quatvk/context.hpp"
#include "quatvk/types.hpp"

namespace quatvk {

/// The axes of a Davenport sequence: any length but 0, finite; |n1 . n2| and |n2 . n3| of the
/// normalised axes below 1e-7 (scipy's test). n1 and n3 may be equal, orthogonal or anything else.
struct DavenportAxes {
    Vec3d axis[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    bool intrinsic = false;
};

/// Throws InvalidArgument naming `op` and what is wrong (a zero or non-finite axis, consecutive
/// axes not orthogonal).
void checkDavenportAxes(const char* op, const DavenportAxes& axes);

namespace cpu {

/// Davenport angles of q (any non-zero scale; q and -q give the same angles) about `axes`, in
/// double. A non-finite q gives all-NaN angles (gimbal 0). `gimbal` may be empty.
template <class T>
void toDavenport(std::span<const QuatT<T>> q, const DavenportAxes& axes, std::span<Vec3T<T>> angles,
                 std::span<std::uint8_t> gimbal = {});

}  // namespace cpu

namespace gpu {

/// The same on the device (shaders/davenport.comp), float32, within kAngleTol of the CPU reference.
void toDavenport(Context& ctx, std::span<const Quat> q, const DavenportAxes& axes, std::span<Vec3> angles,
                 std::span<std::uint8_t> gimbal = {});

}  // namespace gpu

}  // namespace quatvk
