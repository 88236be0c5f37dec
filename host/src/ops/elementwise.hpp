// The element-wise run loop: one kernel over n items in chunks (within the binding range and the
// group-count limit) and batches (within the memory budget), on the vk layer's batches. Internal.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "vk/vk.hpp"

namespace quatvk::ops {

/// Push constants shared by the element-wise kernels (see shaders/common.glsl).
struct ElementPush {
    std::uint32_t n;        ///< items in this chunk
    std::uint32_t bcast;    ///< bit b set: binding b holds one element for all items
    std::uint32_t p[4];     ///< kernel-specific parameters
};

/// One data stream of an element-wise call: an input (in != nullptr) or an output.
struct ElementStream {
    const void* in = nullptr;
    void* out = nullptr;
    std::size_t count = 0;          ///< n, or 1 for a broadcast input
    std::uint32_t elemBytes = 0;
};

struct ElementwiseCall {
    vk::ShaderId shader;
    std::vector<std::int32_t> spec;  ///< specialization constants 1.. (0 is the workgroup size)
    std::vector<ElementStream> streams;     ///< bound at bindings 0, 1, ... in order
    std::size_t n = 0;
    std::array<std::uint32_t, 4> params{};
    std::uint32_t itemsPerInvocation = 1;
    std::uint32_t workgroupSize = 64;
    std::uint32_t bindingCount = 0;  ///< bindings the shader declares (>= streams; extra get a dummy)
};

/// Runs an element-wise kernel over n items: plans chunks within the binding and group-count
/// limits and batches within the memory budget, one submit per batch.
void runElementwise(Context::Impl& ctx, const ElementwiseCall& call);

}  // namespace quatvk::ops
