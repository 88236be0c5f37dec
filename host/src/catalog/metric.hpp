// A catalog row's error metric applied to one result against its double reference (the measures
// of quatvk/compare.hpp), for the generic validation rows and the bench's result checks.
#pragma once

#include "catalog/catalog.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/pose.hpp"
#include "quatvk/types.hpp"

namespace quatvk::catalog {

inline double errorOf(Metric m, const Quat& g, const Quatd& r) { return compare::quat(g, r, m == Metric::quat_w); }
inline double errorOf(Metric, const Mat3& g, const Mat3d& r) { return compare::matrix(g, r); }
inline double errorOf(Metric m, const Vec3& g, const Vec3d& r) {
    // mrp: compare::point, absolute for toMrp's |p| <= 1
    return m == Metric::rotvec ? compare::rotvec(g, r) : compare::point(g, r);
}
inline double errorOf(Metric, const AxisAngle& g, const AxisAngled& r) { return compare::axisAngle(g, r); }
inline double errorOf(Metric, const Pose& g, const Posed& r) { return compare::pose(g, r); }
inline double errorOf(Metric, const Mat4& g, const Mat4d& r) { return compare::matrix4(g, r); }
inline double errorOf(Metric, const ExpCoords& g, const ExpCoordsd& r) { return compare::expCoords(g, r); }
inline double errorOf(Metric, const DualQuat& g, const DualQuatd& r) { return compare::dualQuat(g, r); }

}  // namespace quatvk::catalog
