// GPU conversions (shaders/convert.comp; op ids: shaders/ops.h): the forms of their own (large angles
// reduced on the host, Euler sequences); the unary rows of the catalog are ops/elementwise.cpp's.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <memory>
#include <vector>

#include "common/checks.hpp"
#include "hostpath/hostpath.hpp"
#include "hostpath/policy.hpp"
#include "ops/elementwise.hpp"
#include "ops/gpu_wrappers.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/tolerances.hpp"
#include "shaders/ops.h"

namespace quatvk::gpu {
namespace {

// ---- range reduction of large angles on the host ---------------------------------------------------
// The device reduces angles in float32 (Cody-Waite, pi/2 in three parts) and forms |v| of a
// rotation vector in float32: both lose about 1e-7 of the angle, fine for angles of a few radians
// but 0.01-1.5 rad off at 1e5..1e10 rad. Angles above kHostReduceAbove are therefore reduced on the
// host in double, into a copy of the input; the kernel itself tells whether a call has any
// (convertReducing: no pass of the host over inputs without them): r = atan2(sin x, cos x) in [-pi, pi] (glibc reduces
// every double exactly; error ~1e-16 rad for any finite float32 x up to FLT_MAX), |v| of a rotation vector from exact
// double squares. The device then converts the reduced value (|r| <= pi). Non-finite angles are left alone (the result
// is NaN, as on the CPU). 16 rad: below it the device's own float32 |v| (relative error ~1e-7) keeps the quaternion
// within 8e-7 of the reference, and its three-part reduction is exact.
constexpr double kHostReduceAbove = 16.0;

double reduce2Pi(double x) {
    // glibc's sin and cos reduce any double exactly (Payne-Hanek); atan2 brings the angle back.
    return std::atan2(std::sin(x), std::cos(x));
}

bool bigAngle(float a) { return std::fabs(a) > float(kHostReduceAbove) && std::isfinite(a); }

/// in, or a copy with the large rotation vectors replaced by v * (r / |v|) (same rotation).
std::span<const Vec3> reducedRotvecs(std::span<const Vec3> in, std::vector<Vec3>& copy) {
    auto big = [](const Vec3& v) {  // |v| > kHostReduceAbove, in double (no overflow), finite
        const double x = v.x, y = v.y, z = v.z, t2 = x * x + y * y + z * z;
        return t2 > kHostReduceAbove * kHostReduceAbove && std::isfinite(t2);
    };
    auto it = std::find_if(in.begin(), in.end(), big);
    if (it == in.end()) return in;
    copy.assign(in.begin(), in.end());
    for (std::size_t i = std::size_t(it - in.begin()); i < copy.size(); ++i) {
        if (!big(copy[i])) continue;
        const double x = copy[i].x, y = copy[i].y, z = copy[i].z;
        const double th = std::sqrt(x * x + y * y + z * z);  // as the CPU reference
        const double f = reduce2Pi(th) / th;
        copy[i] = {float(x * f), float(y * f), float(z * f)};
    }
    return copy;
}

std::span<const AxisAngle> reducedAxisAngles(std::span<const AxisAngle> in, std::vector<AxisAngle>& copy) {
    auto big = [](const AxisAngle& a) { return bigAngle(a.angle); };
    auto it = std::find_if(in.begin(), in.end(), big);
    if (it == in.end()) return in;
    copy.assign(in.begin(), in.end());
    for (std::size_t i = std::size_t(it - in.begin()); i < copy.size(); ++i)
        if (big(copy[i])) copy[i].angle = float(reduce2Pi(copy[i].angle));
    return copy;
}

std::span<const Vec3> reducedEuler(std::span<const Vec3> in, std::vector<Vec3>& copy) {
    auto big = [](const Vec3& v) { return bigAngle(v.x) || bigAngle(v.y) || bigAngle(v.z); };
    auto it = std::find_if(in.begin(), in.end(), big);
    if (it == in.end()) return in;
    copy.assign(in.begin(), in.end());
    for (std::size_t i = std::size_t(it - in.begin()); i < copy.size(); ++i)
        for (float* a : {&copy[i].x, &copy[i].y, &copy[i].z})
            if (bigAngle(*a)) *a = float(reduce2Pi(*a));
    return copy;
}

/// Whether any of the bytes b[0 .. n) is non-zero.
bool anyMarked(const std::uint8_t* b, std::size_t n) {
    std::uint64_t acc = 0;
    std::size_t i = 0;
    for (; i + 8 <= n; i += 8) {
        std::uint64_t w;
        std::memcpy(&w, b + i, 8);
        acc |= w;
    }
    for (; i < n; ++i) acc |= b[i];
    return acc != 0;
}

/// The conversion of `in` with the host's range reduction only where it is needed: the kernel runs
/// on the input as it is and marks (one byte per item, convert.comp's bigAngle) every item whose
/// angle the host would reduce (a superset of `reduce`'s test). Where none is marked, that is the
/// result: the reduction would have returned the input itself. Where one is, `reduce` makes the
/// reduced copy and the call runs again on it: the results of the reducing path, bit for bit.
template <class In, class Reduce>
void convertReducing(Context& ctx, std::int32_t op, std::span<const In> in, std::span<Quat> out,
                     std::vector<std::int32_t> spec, Reduce reduce) {
    const std::size_t n = in.size();
    std::unique_ptr<std::uint8_t[]> marks(new std::uint8_t[n]);  // every byte written by the kernel
    ops::ConvertCall call{
        op, n, {}, {ops::input(in), {}}, {ops::output(out), ops::ElementStream{nullptr, marks.get(), n, 1}}, spec};
    ops::runConvert(detail::implOf(ctx), call);
    if (!anyMarked(marks.get(), n)) return;
    std::vector<In> copy;
    const std::span<const In> reduced = reduce(in, copy);
    if (reduced.data() == in.data()) return;  // marked by the margin or an infinity only: nothing reduced
    ops::ConvertCall again{op, n, {}, {ops::input(reduced), {}}, {ops::output(out), {}}, std::move(spec)};
    ops::runConvert(detail::implOf(ctx), again);
}

std::uint32_t packAxes(const EulerSeq& s) {
    return std::uint32_t(s.axis[0]) | std::uint32_t(s.axis[1]) << 2 | std::uint32_t(s.axis[2]) << 4;
}
/// The specialization constants SEQ_AXES, SEQ_INTRINSIC of convert.comp.
std::vector<std::int32_t> seqSpec(const EulerSeq& s) { return {std::int32_t(packAxes(s)), s.intrinsic ? 1 : 0}; }

}  // namespace

using ops::input;
using ops::output;
using ops::unary;

void fromRotvec(Context& ctx, std::span<const Vec3> v, std::span<Quat> out) {
    detail::checkSize("fromRotvec", "out", out.size(), v.size());
    QVK_HOST_PATH(fromRotvec, v.size(), v, out)  // (the host reduces large angles exactly itself)
    convertReducing<Vec3>(ctx, QVK_OP_FROM_ROTVEC, v, out, {}, reducedRotvecs);
}
void fromAxisAngle(Context& ctx, std::span<const AxisAngle> a, std::span<Quat> out) {
    detail::checkSize("fromAxisAngle", "out", out.size(), a.size());
    QVK_HOST_PATH(fromAxisAngle, a.size(), a, out)
    convertReducing<AxisAngle>(ctx, QVK_OP_FROM_AXIS_ANGLE, a, out, {}, reducedAxisAngles);
}

void toEuler(Context& ctx, std::span<const Quat> q, EulerSeq seq, std::span<Vec3> angles,
             std::span<std::uint8_t> gimbal) {
    std::size_t n = q.size();
    detail::checkSize("toEuler", "angles", angles.size(), n);
    if (!gimbal.empty()) detail::checkSize("toEuler", "gimbal", gimbal.size(), n);
    QVK_HOST_PATH(toEuler, n, q, seq, angles, gimbal)
    // The gimbal flags, one byte per item, written by the kernel (into the caller's array where
    // it can be imported); computed and dropped where the caller wants none.
    ops::ConvertCall call{QVK_OP_TO_EULER,
                          n,
                          {0, 0, std::bit_cast<std::uint32_t>(float(kGimbalEps)), 0},
                          {input(q), {}},
                          {output(angles), ops::ElementStream{nullptr, gimbal.empty() ? nullptr : gimbal.data(), n, 1}},
                          seqSpec(seq)};
    ops::runConvert(detail::implOf(ctx), call);
}

void fromEuler(Context& ctx, std::span<const Vec3> angles, EulerSeq seq, std::span<Quat> out) {
    detail::checkSize("fromEuler", "out", out.size(), angles.size());
    QVK_HOST_PATH(fromEuler, angles.size(), angles, seq, out)
    convertReducing<Vec3>(ctx, QVK_OP_FROM_EULER, angles, out, seqSpec(seq), reducedEuler);
}

#undef QVK_HOST_PATH

}  // namespace quatvk::gpu
