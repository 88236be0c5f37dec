// Small double-precision quaternion helpers for the demo's generator, truth and error measures
// (the batched work goes through quatvk::gpu / quatvk::cpu; these are for single values).
#pragma once

#include <algorithm>
#include <cmath>

#include "quatvk/types.hpp"

namespace quatvk::demo {

inline Quatd qmul(const Quatd& a, const Quatd& b) {
    return {a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y, a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
            a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w, a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z};
}
inline Quatd qconj(const Quatd& q) { return {-q.x, -q.y, -q.z, q.w}; }
inline Quatd qnormalized(const Quatd& q) {
    double n = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
    return {q.x / n, q.y / n, q.z / n, q.w / n};
}
inline Quatd qaxis(double x, double y, double z, double angle) {
    double n = std::sqrt(x * x + y * y + z * z), s = std::sin(angle / 2) / n;
    return {x * s, y * s, z * s, std::cos(angle / 2)};
}
inline Vec3d vadd(const Vec3d& a, const Vec3d& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3d vsub(const Vec3d& a, const Vec3d& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3d vscale(const Vec3d& a, double s) { return {a.x * s, a.y * s, a.z * s}; }
inline double vdot(const Vec3d& a, const Vec3d& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3d vcross(const Vec3d& a, const Vec3d& b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double vnorm(const Vec3d& a) { return std::sqrt(vdot(a, a)); }
/// q p q* (q unit).
inline Vec3d qrot(const Quatd& q, const Vec3d& p) {
    Vec3d u{q.x, q.y, q.z};
    Vec3d t = vscale(vcross(u, p), 2.0);
    return vadd(vadd(p, vscale(t, q.w)), vcross(u, t));
}
template <class A, class B> double qdot(const A& a, const B& b) {
    return double(a.x) * b.x + double(a.y) * b.y + double(a.z) * b.z + double(a.w) * b.w;
}
/// Angle in radians of the rotation between a and b (sign-invariant; inputs normalised here).
template <class A, class B> double qangle(const A& a, const B& b) {
    double na = std::sqrt(qdot(a, a)), nb = std::sqrt(qdot(b, b));
    // 2 acos |d| loses accuracy near 0: use the difference form 4 asin(|a - b| / 2) on the near sign.
    double s = qdot(a, b) < 0 ? -1.0 : 1.0;
    double dx = double(a.x) / na - s * b.x / nb, dy = double(a.y) / na - s * b.y / nb,
           dz = double(a.z) / na - s * b.z / nb, dw = double(a.w) / na - s * b.w / nb;
    double c = std::sqrt(dx * dx + dy * dy + dz * dz + dw * dw);
    return 4.0 * std::asin(std::min(1.0, c / 2));
}
template <class T> Quatd toQd(const QuatT<T>& q) { return {double(q.x), double(q.y), double(q.z), double(q.w)}; }
inline Quat toQf(const Quatd& q) { return {float(q.x), float(q.y), float(q.z), float(q.w)}; }
template <class T> Vec3d toVd(const Vec3T<T>& v) { return {double(v.x), double(v.y), double(v.z)}; }
inline Vec3 toVf(const Vec3d& v) { return {float(v.x), float(v.y), float(v.z)}; }

}  // namespace quatvk::demo
