// Small double 3-vector helpers of the CPU reference (the pose and screw-motion code).
#pragma once

#include "quatvk/types.hpp"

namespace quatvk::cpu::detail {

inline Vec3d add(const Vec3d& a, const Vec3d& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3d sub(const Vec3d& a, const Vec3d& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3d mulv(double s, const Vec3d& a) { return {s * a.x, s * a.y, s * a.z}; }
inline double dot3(const Vec3d& a, const Vec3d& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3d cross(const Vec3d& a, const Vec3d& b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

}  // namespace quatvk::cpu::detail
