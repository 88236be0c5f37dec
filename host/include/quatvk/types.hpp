// Plain wire types shared by the GPU path and the CPU reference.
// Quaternion layout is x, y, z, w (scalar last); matrices are row-major, column-vector convention
// (p' = R p). The float instantiations are the exact memory layout the shaders read and write.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace quatvk {

template <class T> struct QuatT {
    T x, y, z, w;
    static constexpr QuatT identity() { return {T(0), T(0), T(0), T(1)}; }
};

template <class T> struct Vec3T {
    T x, y, z;
};

/// 3x3 rotation matrix, row-major: m[3*r + c]. Column vectors: p' = R p.
template <class T> struct Mat3T {
    T m[9];
    constexpr T operator()(int r, int c) const { return m[3 * r + c]; }
    constexpr T& operator()(int r, int c) { return m[3 * r + c]; }
};

/// Unit axis and angle in radians.
template <class T> struct AxisAngleT {
    T x, y, z, angle;
};

using Quat = QuatT<float>;
using Quatd = QuatT<double>;
using Vec3 = Vec3T<float>;
using Vec3d = Vec3T<double>;
using Mat3 = Mat3T<float>;
using Mat3d = Mat3T<double>;
using AxisAngle = AxisAngleT<float>;
using AxisAngled = AxisAngleT<double>;

static_assert(sizeof(Quat) == 16 && offsetof(Quat, x) == 0 && offsetof(Quat, w) == 12);
static_assert(sizeof(Vec3) == 12 && offsetof(Vec3, z) == 8);
static_assert(sizeof(Mat3) == 36);
static_assert(sizeof(AxisAngle) == 16 && offsetof(AxisAngle, angle) == 12);

/// An Euler angle sequence as scipy names it: lower case "xyz" = extrinsic (fixed axes, the first
/// axis is applied first), upper case "XYZ" = intrinsic (moving axes). Angles in radians.
/// Extrinsic "xyz" (a, b, c): R = Rz(c) Ry(b) Rx(a). Intrinsic "XYZ" (a, b, c): R = Rx(a) Ry(b) Rz(c).
struct EulerSeq {
    std::uint8_t axis[3] = {0, 1, 2};  ///< 0 = x, 1 = y, 2 = z, in the order the name spells them
    bool intrinsic = false;

    /// Parses "xyz", "ZXZ", ...; throws InvalidArgument naming the problem.
    static EulerSeq parse(std::string_view name);
    std::string name() const;
    bool proper() const { return axis[0] == axis[2]; }  ///< symmetric (e.g. zxz) vs Tait-Bryan
    /// All 24 sequences (12 axis orders, extrinsic and intrinsic).
    static const EulerSeq* all(std::size_t* count);
};

}  // namespace quatvk
