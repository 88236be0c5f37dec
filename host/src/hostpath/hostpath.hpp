// The host path of the `auto` device policy (ContextOptions::policy): the element-wise operations
// on the CPU cores, for calls too small to pay for a dispatch. Each is the CPU reference
// (quatvk/cpu.hpp: float32 data, double arithmetic, the same conventions and tolerances as the
// GPU path) run on contiguous slices of the items by up to hardware_concurrency() threads, so the
// results are bitwise those of one cpu:: call whatever the thread count. Internal.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "quatvk/pose.hpp"
#include "quatvk/types.hpp"

namespace quatvk::hostpath {

/// Items below which a call stays on the calling thread (a thread start costs more).
constexpr std::size_t kParallelFrom = std::size_t(1) << 15;

// One function per catalog row (catalog/elementwise.def), with the arguments of its form.
#define QVK_HOST_DECL_unary(api, In, In2, Out) void api(std::span<const In> in, std::span<Out> out);
#define QVK_HOST_DECL_unary_angles QVK_HOST_DECL_unary
#define QVK_HOST_DECL_multiply(api, In, In2, Out) \
    void api(std::span<const In> a, std::span<const In2> b, std::span<Out> out);
#define QVK_HOST_DECL_rotate(api, In, In2, Out) \
    void api(std::span<const In> q, std::span<const In2> p, std::span<Out> out);
#define QVK_HOST_DECL_to_euler(api, In, In2, Out) \
    void api(std::span<const In> q, EulerSeq seq, std::span<Out> angles, std::span<std::uint8_t> gimbal);
#define QVK_HOST_DECL_from_euler(api, In, In2, Out) \
    void api(std::span<const In> angles, EulerSeq seq, std::span<Out> out);
#define QVK_ELEMENTWISE(ID, api, snake, form, In, In2, Out, ...) QVK_HOST_DECL_##form(api, In, In2, Out)
#include "catalog/elementwise.def"
#undef QVK_HOST_DECL_unary
#undef QVK_HOST_DECL_unary_angles
#undef QVK_HOST_DECL_multiply
#undef QVK_HOST_DECL_rotate
#undef QVK_HOST_DECL_to_euler
#undef QVK_HOST_DECL_from_euler

}  // namespace quatvk::hostpath
