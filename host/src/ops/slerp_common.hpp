// What the SLERP kernels' host sides share (ops/slerp_pairs.cpp, ops/tracks.cpp, ops/splines.cpp):
// the workspace's buffers, the kernels' workgroup geometry, the call's limits and the alias check.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>

#include "common/checks.hpp"
#include "ops/slerp_internal.hpp"
#include "quatvk/slerp.hpp"
#include "vk/vk.hpp"

namespace quatvk::gpu {

/// The buffers kept between calls; holds the Context::Impl (unchanged when the Context moves).
struct SlerpWorkspace::Impl {
    explicit Impl(Context::Impl& c) : slots(c) {}
    vk::Slots slots;
};

}  // namespace quatvk::gpu

namespace quatvk::ops {

constexpr std::uint32_t kWorkgroup = 64;
constexpr std::uint32_t kPerInvocation = 4;
constexpr std::uint32_t kPerGroup = kWorkgroup * kPerInvocation;

/// Limits for one call: texel views count against maxTexelBufferElements, and every binding offset
/// is 16-byte aligned at least (chunks of t then start on a texel boundary).
inline vk::PlanLimits limitsFor(const Context::Impl& m, bool fast) {
    vk::PlanLimits L = vk::limits(m, fast ? vk::Binding::texel : vk::Binding::storage);
    L.offsetAlignment = std::max<std::uint64_t>(L.offsetAlignment, 16);
    return L;
}

/// The buffers of the caller's workspace, or `own` (buffers for this call only) if there is none.
inline vk::Slots& slotsFor(Context::Impl& ctx, gpu::SlerpWorkspace* ws, std::unique_ptr<vk::Slots>& own) {
    if (ws && &detail::implOf(*ws).slots.owner() != &ctx)
        throw InvalidArgument("quatvk: SlerpWorkspace used with another Context");
    vk::Slots& s = ws ? detail::implOf(*ws).slots : *(own = std::make_unique<vk::Slots>(ctx));
    s.beginCall();  // the caller's memory may have changed since the last call
    return s;
}

/// Whether [a, a + na) and [b, b + nb) (bytes) overlap: a result that aliases an input is read
/// back rather than written in place (another invocation may still read what it overwrites).
inline bool overlaps(const void* a, std::size_t na, const void* b, std::size_t nb) {
    const auto x = reinterpret_cast<std::uintptr_t>(a), y = reinterpret_cast<std::uintptr_t>(b);
    return na && nb && x < y + nb && y < x + na;
}

}  // namespace quatvk::ops
