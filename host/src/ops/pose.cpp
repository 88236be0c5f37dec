// GPU rigid transforms (shaders/pose.glsl in convert.comp; op ids: shaders/ops.h): the catalog rows
// of quatvk/pose.hpp that are not generated (poseApply, poseApplyInverse and poseCompose with their
// broadcast inputs; poseFromMatrix4 and poseFromDualQuat with their value checks; poseFromExpCoords
// with its large angles), and the host paths of the first three. The other rows (poseInverse,
// poseToMatrix4, poseToExpCoords, poseToDualQuat) are generated in ops/elementwise.cpp.
#include <cmath>

#include "common/parallel.hpp"
#include "cpu/pose_checks.hpp"
#include "hostpath/hostpath.hpp"
#include "ops/gpu_wrappers.hpp"
#include "quatvk/pose.hpp"
#include "shaders/ops.h"

namespace quatvk::hostpath {
namespace {
template <class T> std::span<T> part(std::span<T> s, std::size_t n, std::size_t i0, std::size_t i1) {
    return s.size() == n ? s.subspan(i0, i1 - i0) : s;
}
}  // namespace

void poseApply(std::span<const Pose> q, std::span<const Vec3> p, std::span<Vec3> out) {
    const std::size_t n = p.size();
    if (out.size() != n || !(q.size() == n || q.size() == 1) || n < kParallelFrom)
        return cpu::poseApply<float>(q, p, out);
    detail::parallelFor(n, kParallelFrom, [&](std::size_t i0, std::size_t i1) {
        cpu::poseApply<float>(part(q, n, i0, i1), p.subspan(i0, i1 - i0), out.subspan(i0, i1 - i0));
    });
}

void poseApplyInverse(std::span<const Pose> q, std::span<const Vec3> p, std::span<Vec3> out) {
    const std::size_t n = p.size();
    if (out.size() != n || !(q.size() == n || q.size() == 1) || n < kParallelFrom)
        return cpu::poseApplyInverse<float>(q, p, out);
    detail::parallelFor(n, kParallelFrom, [&](std::size_t i0, std::size_t i1) {
        cpu::poseApplyInverse<float>(part(q, n, i0, i1), p.subspan(i0, i1 - i0), out.subspan(i0, i1 - i0));
    });
}

void poseCompose(std::span<const Pose> a, std::span<const Pose> b, std::span<Pose> out) {
    const std::size_t n = out.size();
    const bool sizesOk = (a.size() == n || a.size() == 1) && (b.size() == n || b.size() == 1);
    if (!sizesOk || n < kParallelFrom) return cpu::poseCompose<float>(a, b, out);
    detail::parallelFor(n, kParallelFrom, [&](std::size_t i0, std::size_t i1) {
        cpu::poseCompose<float>(part(a, n, i0, i1), part(b, n, i0, i1), out.subspan(i0, i1 - i0));
    });
}

}  // namespace quatvk::hostpath

namespace quatvk::gpu {

using ops::input;
using ops::output;

namespace {
/// Angles above this (radians) are left to the host in double, as fromRotvec's (kHostReduceAbove).
constexpr double kHostAbove = 16.0;
}  // namespace

void poseApply(Context& ctx, std::span<const Pose> pose, std::span<const Vec3> p, std::span<Vec3> out) {
    const std::size_t n = p.size();
    detail::checkSize("poseApply", "out", out.size(), n);
    detail::checkBroadcast("poseApply", "pose", pose.size(), n);
    QVK_HOST_PATH(poseApply, n, pose, p, out)
    ops::ConvertCall call{QVK_OP_POSE_APPLY, n, {}, {input(pose), input(p)}, {output(out), {}}};
    ops::runConvert(detail::implOf(ctx), call);
}

void poseApplyInverse(Context& ctx, std::span<const Pose> pose, std::span<const Vec3> p, std::span<Vec3> out) {
    const std::size_t n = p.size();
    detail::checkSize("poseApplyInverse", "out", out.size(), n);
    detail::checkBroadcast("poseApplyInverse", "pose", pose.size(), n);
    QVK_HOST_PATH(poseApplyInverse, n, pose, p, out)
    ops::ConvertCall call{QVK_OP_POSE_APPLY_INVERSE, n, {}, {input(pose), input(p)}, {output(out), {}}};
    ops::runConvert(detail::implOf(ctx), call);
}

void poseCompose(Context& ctx, std::span<const Pose> a, std::span<const Pose> b, std::span<Pose> out) {
    const std::size_t n = out.size();
    detail::checkBroadcast("poseCompose", "a", a.size(), n);
    detail::checkBroadcast("poseCompose", "b", b.size(), n);
    QVK_HOST_PATH(poseCompose, n, a, b, out)
    ops::ConvertCall call{QVK_OP_POSE_COMPOSE, n, {}, {input(a), input(b)}, {output(out), {}}};
    ops::runConvert(detail::implOf(ctx), call);
}

void poseFromMatrix4(Context& ctx, std::span<const Mat4> m, std::span<Pose> out) {
    detail::checkSize("poseFromMatrix4", "out", out.size(), m.size());
    detail::checkPoseMatrices("poseFromMatrix4", m);
    ops::unary(ctx, QVK_OP_POSE_FROM_MATRIX4, "poseFromMatrix4", m, out, {}, hostpath::Op::poseFromMatrix4,
               hostpath::poseFromMatrix4);
}

void poseFromDualQuat(Context& ctx, std::span<const DualQuat> d, std::span<Pose> out) {
    detail::checkSize("poseFromDualQuat", "out", out.size(), d.size());
    detail::checkDualQuats("poseFromDualQuat", d);
    ops::unary(ctx, QVK_OP_POSE_FROM_DUAL_QUAT, "poseFromDualQuat", d, out, {}, hostpath::Op::poseFromDualQuat,
               hostpath::poseFromDualQuat);
}

void poseFromExpCoords(Context& ctx, std::span<const ExpCoords> e, std::span<Pose> out) {
    detail::checkSize("poseFromExpCoords", "out", out.size(), e.size());
    if (hostpath::onHost(detail::implOf(ctx), hostpath::Op::poseFromExpCoords, e.size()))
        return hostpath::poseFromExpCoords(e, out);
    ops::unary<ExpCoords, Pose>(ctx, QVK_OP_POSE_FROM_EXP_COORDS, "poseFromExpCoords", e, out);
    // Rotation vectors longer than kHostAbove (and infinite ones: NaN either way) in double on the
    // host: both the rotation and t = J_l(phi) v (its coefficients need sin and cos of the angle).
    for (std::size_t i = 0; i < e.size(); ++i) {
        const Vec3& r = e[i].rotvec;
        const double th2 = double(r.x) * r.x + double(r.y) * r.y + double(r.z) * r.z;
        if (th2 > kHostAbove * kHostAbove) cpu::poseFromExpCoords<float>(e.subspan(i, 1), out.subspan(i, 1));
    }
}

}  // namespace quatvk::gpu
