// GPU quaternion algebra (shaders/convert.comp; op ids: shaders/ops.h): multiply and rotate, with
// their broadcast inputs; normalize, conjugate and inverse are the catalog's unary rows
// (ops/elementwise.cpp).
#include "common/checks.hpp"
#include "hostpath/hostpath.hpp"
#include "hostpath/policy.hpp"
#include "ops/elementwise.hpp"
#include "ops/gpu_wrappers.hpp"
#include "quatvk/ops.hpp"
#include "shaders/ops.h"

namespace quatvk::gpu {

using ops::input;
using ops::output;

void multiply(Context& ctx, std::span<const Quat> a, std::span<const Quat> b, std::span<Quat> out) {
    std::size_t n = out.size();
    detail::checkBroadcast("multiply", "a", a.size(), n);
    detail::checkBroadcast("multiply", "b", b.size(), n);
    QVK_HOST_PATH(multiply, n, a, b, out)
    ops::ConvertCall call{QVK_OP_MULTIPLY, n, {}, {input(a), input(b)}, {output(out), {}}};
    ops::runConvert(detail::implOf(ctx), call);
}

void rotate(Context& ctx, std::span<const Quat> q, std::span<const Vec3> p, std::span<Vec3> out) {
    std::size_t n = p.size();
    detail::checkSize("rotate", "out", out.size(), n);
    detail::checkBroadcast("rotate", "q", q.size(), n);
    QVK_HOST_PATH(rotate, n, q, p, out)
    ops::ConvertCall call{QVK_OP_ROTATE, n, {}, {input(q), input(p)}, {output(out), {}}};
    ops::runConvert(detail::implOf(ctx), call);
}

#undef QVK_HOST_PATH

}  // namespace quatvk::gpu
