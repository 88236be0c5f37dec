// Plain wire types shared by the GPU path and the CPU reference.
// Quaternion layout is x, y, z, w (scalar last); matrices are row-major, column-vector convention
// (p' = R p). The float instantiations are the exact memory layout the shaders read and write.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <string>
#include <string_view>

namespace quatvk {

template <class T> struct QuatT {
    T x, y, z, w;
    static constexpr QuatT identity() { return {T(0), T(0), T(0), T(1)}; }
};

template <class T> struct Vec3T { T x, y, z; };

/// 3x3 rotation matrix, row-major: m[3*r + c]. Column vectors: p' = R p.
template <class T> struct Mat3T {
    T m[9];
    constexpr T operator()(int r, int c) const { return m[3 * r + c]; }
    constexpr T& operator()(int r, int c) { return m[3 * r + c]; }
};

/// Unit axis and angle in radians.
template <class T> struct AxisAngleT { T x, y, z, angle; };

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

/// Degrees to float radians for angles of any size: the angle is reduced modulo 360 in double
/// first (std::remainder is exact), then scaled and rounded once. The result gives the same
/// rotation (an Euler angle, the angle of an axis-angle pair) and stays accurate: 100000.5 deg is
/// float(-79.5 pi / 180), where float(100000.5 * pi / 180) would be 1.3e-5 rad off. NaN and
/// infinity stay what they are. (The CLI's --degrees and the Python module's degrees=True.)
inline float radiansFromDegrees(double degrees) {
    constexpr double k = std::numbers::pi / 180.0;
    return std::isfinite(degrees) ? float(std::remainder(degrees, 360.0) * k) : float(degrees * k);
}

/// A rotation vector in degrees (its length is the angle) to float radians, reduced as
/// radiansFromDegrees: the length modulo 360 in double, the direction kept (a remainder below 0
/// turns the vector around, the same rotation).
inline Vec3 rotvecRadiansFromDegrees(double x, double y, double z) {
    constexpr double k = std::numbers::pi / 180.0;
    const double n = std::sqrt(x * x + y * y + z * z);
    const double s = std::isfinite(n) && n > 0 ? std::remainder(n, 360.0) / n * k : k;
    return {float(x * s), float(y * s), float(z * s)};
}

}  // namespace quatvk
