// What the gpu:: functions of the element-wise kernels share (ops/elementwise.cpp: the catalog's
// unary rows; ops/algebra.cpp; ops/convert.cpp): the record sizes, the one-input call, the
// automatic policy's host path.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "common/checks.hpp"
#include "hostpath/hostpath.hpp"
#include "hostpath/policy.hpp"
#include "ops/elementwise.hpp"
#include "quatvk/ops.hpp"

namespace quatvk::ops {

/// Record sizes as the kernel sees them.
template <class T> ops::ElementStream input(std::span<const T> s) { return {s.data(), nullptr, s.size(), sizeof(T)}; }
template <class T> ops::ElementStream output(std::span<T> s) { return {nullptr, s.data(), s.size(), sizeof(T)}; }

/// One input, one output. `host`: the automatic policy's host path for this operation (nullptr:
/// the caller has taken that decision already).
template <class In, class Out>
void unary(Context& ctx, std::int32_t op, const char* name, std::span<const In> in, std::span<Out> out,
           std::array<std::uint32_t, 4> params = {}, hostpath::Op hostOp = hostpath::Op::count_,
           void (*host)(std::span<const In>, std::span<Out>) = nullptr, std::vector<std::int32_t> spec = {}) {
    detail::checkSize(name, "out", out.size(), in.size());
    if (host && hostpath::onHost(detail::implOf(ctx), hostOp, in.size())) return host(in, out);
    ops::ConvertCall call{op, in.size(), params, {input(in), {}}, {output(out), {}}, std::move(spec)};
    ops::runConvert(detail::implOf(ctx), call);
}

}  // namespace quatvk::ops

/// The automatic policy's host path for a call of n items (ContextOptions::policy): true where it ran.
#define QVK_HOST_PATH(op, n, ...)                                       \
    if (hostpath::onHost(detail::implOf(ctx), hostpath::Op::op, (n))) { \
        hostpath::op(__VA_ARGS__);                                      \
        return;                                                         \
    }
