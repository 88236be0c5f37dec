// Small double 3-vector helpers of the CPU reference (the pose and screw-motion code).
#pragma once

#include <cmath>

#include "quatvk/types.hpp"

namespace quatvk::cpu::detail {

inline Vec3d add(const Vec3d& a, const Vec3d& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3d sub(const Vec3d& a, const Vec3d& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3d mulv(double s, const Vec3d& a) { return {s * a.x, s * a.y, s * a.z}; }
inline double dot3(const Vec3d& a, const Vec3d& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3d cross(const Vec3d& a, const Vec3d& b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

/// J_l(phi) v, the left Jacobian of SO(3) (scipy's exponential coordinates: t = J_l(phi) v); th =
/// |phi| as the caller has it. Series below 1e-2 rad (truncation < 1e-17).
inline Vec3d leftJacobianTimes(const Vec3d& phi, double th, const Vec3d& v) {
    const double t2 = th * th;
    if (th < 1e-2) {
        const double a = 0.5 - t2 * (1.0 / 24 - t2 * (1.0 / 720 - t2 / 40320));
        const double b = 1.0 / 6 - t2 * (1.0 / 120 - t2 * (1.0 / 5040 - t2 / 362880));
        return add(add(v, mulv(a, cross(phi, v))), mulv(b, sub(mulv(dot3(phi, v), phi), mulv(t2, v))));
    }
    const Vec3d u = mulv(1 / th, phi);
    const double a = (1 - std::cos(th)) / th, b = 1 - std::sin(th) / th;
    return add(add(v, mulv(a, cross(u, v))), mulv(b, sub(mulv(dot3(u, v), u), v)));
}

/// J_l(phi)^-1 t for the rotation of a unit quaternion (x, y, z, w) with s = |(x, y, z)|, h =
/// atan2(s, w) = theta / 2 and phi = 2 h (x, y, z) / s: c2 = (1 - (theta/2) cot(theta/2)) / theta^2,
/// the series below 1e-2 rad.
inline Vec3d leftJacobianInverseTimes(const Vec3d& phi, double h, double w, double s, const Vec3d& t) {
    const double th = 2 * h, t2 = th * th;
    const double c2 =
        th < 1e-2 ? 1.0 / 12 + t2 * (1.0 / 720 + t2 * (1.0 / 30240 + t2 / 1209600)) : (1 - h * w / s) / t2;
    return add(sub(t, mulv(0.5, cross(phi, t))), mulv(c2, sub(mulv(dot3(phi, t), phi), mulv(t2, t))));
}

}  // namespace quatvk::cpu::detail
