// GPU conversions and algebra: thin wrappers over shaders/convert.comp.
#include <algorithm>
#include <bit>
#include <vector>

#include "ops/check.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/tolerances.hpp"
#include "vk/vk.hpp"

namespace quatvk::gpu {
namespace {

enum Op : std::int32_t {
    kNormalize = 0, kConjugate, kInverse, kMultiply, kRotate, kToMatrix, kFromMatrix, kToRotvec,
    kFromRotvec, kToAxisAngle, kFromAxisAngle, kToEuler, kFromEuler
};

template <class In, class Out>
void unary(Context& ctx, Op op, const char* name, std::span<const In> in, std::span<Out> out,
           std::array<std::uint32_t, 4> params = {}) {
    detail::checkSize(name, "out", out.size(), in.size());
    vk::ElementwiseCall call{vk::ShaderId::convert, {op}, {}, in.size(), params};
    call.streams = {{in.data(), nullptr, in.size(), sizeof(In)}, {nullptr, out.data(), out.size(), sizeof(Out)}};
    call.bindingCount = 3;
    vk::runElementwise(ctx.impl(), call);
}

std::uint32_t packAxes(const EulerSeq& s) {
    return std::uint32_t(s.axis[0]) | std::uint32_t(s.axis[1]) << 2 | std::uint32_t(s.axis[2]) << 4;
}

}  // namespace

void normalize(Context& ctx, std::span<const Quat> q, std::span<Quat> out) { unary(ctx, kNormalize, "normalize", q, out); }
void conjugate(Context& ctx, std::span<const Quat> q, std::span<Quat> out) { unary(ctx, kConjugate, "conjugate", q, out); }
void inverse(Context& ctx, std::span<const Quat> q, std::span<Quat> out) { unary(ctx, kInverse, "inverse", q, out); }

void multiply(Context& ctx, std::span<const Quat> a, std::span<const Quat> b, std::span<Quat> out) {
    std::size_t n = out.size();
    detail::checkBroadcast("multiply", "a", a.size(), n);
    detail::checkBroadcast("multiply", "b", b.size(), n);
    vk::ElementwiseCall call{vk::ShaderId::convert, {kMultiply}, {}, n, {}};
    call.streams = {{a.data(), nullptr, a.size(), sizeof(Quat)},
                    {b.data(), nullptr, b.size(), sizeof(Quat)},
                    {nullptr, out.data(), n, sizeof(Quat)}};
    call.bindingCount = 3;
    vk::runElementwise(ctx.impl(), call);
}

void rotate(Context& ctx, std::span<const Quat> q, std::span<const Vec3> p, std::span<Vec3> out) {
    std::size_t n = p.size();
    detail::checkSize("rotate", "out", out.size(), n);
    detail::checkBroadcast("rotate", "q", q.size(), n);
    vk::ElementwiseCall call{vk::ShaderId::convert, {kRotate}, {}, n, {}};
    call.streams = {{q.data(), nullptr, q.size(), sizeof(Quat)},
                    {p.data(), nullptr, n, sizeof(Vec3)},
                    {nullptr, out.data(), n, sizeof(Vec3)}};
    call.bindingCount = 3;
    vk::runElementwise(ctx.impl(), call);
}

void toMatrix(Context& ctx, std::span<const Quat> q, std::span<Mat3> out) { unary(ctx, kToMatrix, "toMatrix", q, out); }
void fromMatrix(Context& ctx, std::span<const Mat3> m, std::span<Quat> out) { unary(ctx, kFromMatrix, "fromMatrix", m, out); }
void toRotvec(Context& ctx, std::span<const Quat> q, std::span<Vec3> out) { unary(ctx, kToRotvec, "toRotvec", q, out); }
void fromRotvec(Context& ctx, std::span<const Vec3> v, std::span<Quat> out) { unary(ctx, kFromRotvec, "fromRotvec", v, out); }
void toAxisAngle(Context& ctx, std::span<const Quat> q, std::span<AxisAngle> out) {
    unary(ctx, kToAxisAngle, "toAxisAngle", q, out);
}
void fromAxisAngle(Context& ctx, std::span<const AxisAngle> a, std::span<Quat> out) {
    unary(ctx, kFromAxisAngle, "fromAxisAngle", a, out);
}

void toEuler(Context& ctx, std::span<const Quat> q, EulerSeq seq, std::span<Vec3> angles, std::span<std::uint8_t> gimbal) {
    std::size_t n = q.size();
    detail::checkSize("toEuler", "angles", angles.size(), n);
    if (!gimbal.empty()) detail::checkSize("toEuler", "gimbal", gimbal.size(), n);
    std::vector<std::uint32_t> flags(n);
    vk::ElementwiseCall call{vk::ShaderId::convert, {kToEuler}, {}, n,
                             {packAxes(seq), seq.intrinsic ? 1u : 0u, std::bit_cast<std::uint32_t>(float(kGimbalEps)), 0}};
    call.streams = {{q.data(), nullptr, n, sizeof(Quat)},
                    {nullptr, angles.data(), n, sizeof(Vec3)},
                    {nullptr, flags.data(), n, sizeof(std::uint32_t)}};
    call.bindingCount = 3;
    vk::runElementwise(ctx.impl(), call);
    for (std::size_t i = 0; i < gimbal.size(); ++i) gimbal[i] = std::uint8_t(flags[i]);
}

void fromEuler(Context& ctx, std::span<const Vec3> angles, EulerSeq seq, std::span<Quat> out) {
    unary(ctx, kFromEuler, "fromEuler", angles, out, {packAxes(seq), seq.intrinsic ? 1u : 0u, 0, 0});
}

}  // namespace quatvk::gpu
