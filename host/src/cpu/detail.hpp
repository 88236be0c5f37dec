// Small double-precision helpers shared by the CPU reference (host/src/cpu/*.cpp). Internal: not
// installed, not part of the public API. Everything here computes in double whatever the element
// type of the caller's spans.
#pragma once

#include <cmath>
#include <cstddef>
#include <numbers>
#include <string>

#include "common/checks.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/tolerances.hpp"
#include "quatvk/types.hpp"

namespace quatvk::cpu::detail {

// ---- loads and stores (float <-> double) ----------------------------------------------------------

template <class T> inline Quatd load(const QuatT<T>& q) { return {double(q.x), double(q.y), double(q.z), double(q.w)}; }
template <class T> inline Vec3d load(const Vec3T<T>& v) { return {double(v.x), double(v.y), double(v.z)}; }
template <class T> inline Mat3d load(const Mat3T<T>& m) {
    Mat3d r{};
    for (int i = 0; i < 9; ++i) r.m[i] = double(m.m[i]);
    return r;
}
template <class T> inline AxisAngled load(const AxisAngleT<T>& a) {
    return {double(a.x), double(a.y), double(a.z), double(a.angle)};
}

template <class T> inline QuatT<T> store(const Quatd& q) {
    return {static_cast<T>(q.x), static_cast<T>(q.y), static_cast<T>(q.z), static_cast<T>(q.w)};
}
template <class T> inline Vec3T<T> storeVec(const Vec3d& v) {
    return {static_cast<T>(v.x), static_cast<T>(v.y), static_cast<T>(v.z)};
}
template <class T> inline Mat3T<T> storeMat(const Mat3d& m) {
    Mat3T<T> r{};
    for (int i = 0; i < 9; ++i) r.m[i] = static_cast<T>(m.m[i]);
    return r;
}
template <class T> inline AxisAngleT<T> storeAxisAngle(const AxisAngled& a) {
    return {static_cast<T>(a.x), static_cast<T>(a.y), static_cast<T>(a.z), static_cast<T>(a.angle)};
}

// ---- quaternion arithmetic -------------------------------------------------------------------------

inline double dot(const Quatd& a, const Quatd& b) { return a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w; }
inline double norm2(const Quatd& q) { return dot(q, q); }
inline double norm(const Quatd& q) { return std::sqrt(norm2(q)); }

inline Quatd scale(const Quatd& q, double s) { return {q.x * s, q.y * s, q.z * s, q.w * s}; }
/// q/|q|; a zero quaternion gives NaNs.
inline Quatd normalized(const Quatd& q) { return scale(q, 1.0 / norm(q)); }
inline Quatd conj(const Quatd& q) { return {-q.x, -q.y, -q.z, q.w}; }

/// Hamilton product a*b: the rotation b followed by the rotation a.
inline Quatd mul(const Quatd& a, const Quatd& b) {
    return {a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y, a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
            a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w, a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z};
}

/// Canonical sign: w > 0, or for w == 0 the first non-zero of x, y, z positive. The flip is
/// computed as 0 - c so that it never produces a negative zero.
template <class T> inline QuatT<T> canonicalT(const QuatT<T>& q) {
    bool flip =
        q.w < T(0) || (q.w == T(0) && (q.x < T(0) || (q.x == T(0) && (q.y < T(0) || (q.y == T(0) && q.z < T(0))))));
    if (!flip) return q;
    return {T(0) - q.x, T(0) - q.y, T(0) - q.z, T(0) - q.w};
}
inline Quatd canonical(const Quatd& q) { return canonicalT(q); }

/// The rotation matrix of q (any non-zero norm: scaled by 2 / |q|^2).
inline Mat3d quatToMatrix(const Quatd& q) {
    const double s = 2.0 / norm2(q);
    const double xx = q.x * q.x, yy = q.y * q.y, zz = q.z * q.z;
    const double xy = q.x * q.y, xz = q.x * q.z, yz = q.y * q.z;
    const double xw = q.x * q.w, yw = q.y * q.w, zw = q.z * q.w;
    Mat3d m{};
    m(0, 0) = 1.0 - s * (yy + zz);
    m(0, 1) = s * (xy - zw);
    m(0, 2) = s * (xz + yw);
    m(1, 0) = s * (xy + zw);
    m(1, 1) = 1.0 - s * (xx + zz);
    m(1, 2) = s * (yz - xw);
    m(2, 0) = s * (xz - yw);
    m(2, 1) = s * (yz + xw);
    m(2, 2) = 1.0 - s * (xx + yy);
    return m;
}

/// Rotation of p by the unit quaternion q (v + 2w(u x v) + 2u x (u x v)).
inline Vec3d rotateUnit(const Quatd& q, const Vec3d& p) {
    // t = 2 (u x p)
    double tx = 2.0 * (q.y * p.z - q.z * p.y);
    double ty = 2.0 * (q.z * p.x - q.x * p.z);
    double tz = 2.0 * (q.x * p.y - q.y * p.x);
    // p' = p + w t + u x t
    return {p.x + q.w * tx + (q.y * tz - q.z * ty), p.y + q.w * ty + (q.z * tx - q.x * tz),
            p.z + q.w * tz + (q.x * ty - q.y * tx)};
}

/// The rotation by `angle` radians about the coordinate axis `axis` (0 = x, 1 = y, 2 = z).
inline Quatd elementary(int axis, double angle) {
    double s = std::sin(0.5 * angle), c = std::cos(0.5 * angle);
    Quatd q{0.0, 0.0, 0.0, c};
    if (axis == 0) q.x = s;
    else if (axis == 1) q.y = s;
    else q.z = s;
    return q;
}

inline double component(const Quatd& q, int i) { return i == 0 ? q.x : i == 1 ? q.y : i == 2 ? q.z : q.w; }
inline double& component(Quatd& q, int i) { return i == 0 ? q.x : i == 1 ? q.y : i == 2 ? q.z : q.w; }

// ---- non-finite inputs -------------------------------------------------------------------------------
// Element-wise operations (not conjugate, a pure sign flip): an input element with a NaN or an
// infinity gives an output element of all NaN (and no gimbal flag), as the shaders do.

inline bool finite(double a) { return std::isfinite(a); }
inline bool finite(const Quatd& q) { return finite(q.x) && finite(q.y) && finite(q.z) && finite(q.w); }
inline bool finite(const Vec3d& v) { return finite(v.x) && finite(v.y) && finite(v.z); }
inline bool finite(const AxisAngled& a) { return finite(a.x) && finite(a.y) && finite(a.z) && finite(a.angle); }
inline bool finite(const Mat3d& m) {
    for (double x : m.m)
        if (!finite(x)) return false;
    return true;
}
inline constexpr double kNan = __builtin_nan("");
inline Quatd nanQuat() { return {kNan, kNan, kNan, kNan}; }
inline Vec3d nanVec() { return {kNan, kNan, kNan}; }
inline AxisAngled nanAxisAngle() { return {kNan, kNan, kNan, kNan}; }
inline Mat3d nanMat() {
    Mat3d m{};
    for (double& x : m.m) x = kNan;
    return m;
}

// ---- error measures --------------------------------------------------------------------------------

/// max(a, b) that keeps a NaN (std::max(e, NaN) returns e, which hid NaN results from --check).
inline double maxNan(double a, double b) { return (a != a || b != b) ? a + b : (a < b ? b : a); }
/// min(a, b) that keeps a NaN: an alternative answer never hides a NaN.
inline double minNan(double a, double b) { return (a != a || b != b) ? a + b : (b < a ? b : a); }

// ---- angles from the half-angle form (toEuler, toDavenport) ------------------------------------------

/// a in [-pi, pi] for a in [-3 pi, 3 pi].
inline double wrapPi(double a) {
    constexpr double pi = std::numbers::pi;
    if (a < -pi) return a + 2.0 * pi;
    if (a > pi) return a - 2.0 * pi;
    return a;
}

/// The three angles of a rotation written as (a, b, c, d) = the quaternion in the frame of the
/// sequence's axes (Bernardes & Viollet; Shuster & Markley for Davenport axes; signed zeros made
/// +0 by the caller): the middle angle in [0, pi] and the outer ones from the half sum atan2(b, a)
/// and half difference atan2(d, c), ang[first] being the first rotation applied (0 extrinsic, 2
/// intrinsic). At gimbal lock (middle angle within kGimbalEps of 0 or pi) only their sum or
/// difference is defined: the third output angle is 0 and the first takes the whole rotation.
/// Returns whether the rotation is at gimbal lock. Not wrapped: the caller offsets and wraps.
inline bool halfAngleAngles(double a, double b, double c, double d, bool extrinsic, double ang[3]) {
    constexpr double pi = std::numbers::pi;
    ang[1] = 2.0 * std::atan2(std::hypot(c, d), std::hypot(a, b));  // in [0, pi]
    int lockCase = 0;
    if (std::fabs(ang[1]) <= kGimbalEps) lockCase = 1;
    else if (std::fabs(ang[1] - pi) <= kGimbalEps) lockCase = 2;
    const double halfSum = std::atan2(b, a), halfDiff = std::atan2(d, c);
    const int first = extrinsic ? 0 : 2, third = extrinsic ? 2 : 0;
    if (lockCase == 0) {
        ang[first] = halfSum - halfDiff;
        ang[third] = halfSum + halfDiff;
    } else {
        ang[2] = 0.0;
        ang[0] = lockCase == 1 ? 2.0 * halfSum : 2.0 * halfDiff * (extrinsic ? -1.0 : 1.0);
    }
    return lockCase != 0;
}

// ---- argument checks: common/checks.hpp, one helper for the GPU and the CPU entry points ----------

using quatvk::detail::checkBroadcast;
using quatvk::detail::checkOffsets;
using quatvk::detail::checkSize;

}  // namespace quatvk::cpu::detail
