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
    std::uint32_t n;      ///< items in this chunk
    std::uint32_t bcast;  ///< bit b set: binding b holds one element for all items
    std::uint32_t p[4];   ///< kernel-specific parameters
};

/// One data stream of an element-wise call: an input (in != nullptr) or an output.
struct ElementStream {
    const void* in = nullptr;
    void* out = nullptr;
    std::size_t count = 0;  ///< n, or 1 for a broadcast input
    std::uint32_t elemBytes = 0;
};

struct ElementwiseCall {
    vk::ShaderId shader;
    std::vector<std::int32_t> spec;      ///< specialization constants 1.. (0 is the workgroup size)
    std::vector<ElementStream> streams;  ///< bound at bindings 0, 1, ... in order
    std::size_t n = 0;
    std::array<std::uint32_t, 4> params{};
    std::uint32_t itemsPerInvocation = 1;
    std::uint32_t workgroupSize = 64;
    std::uint32_t bindingCount = 0;  ///< bindings the shader declares (>= streams; extra get a dummy)
};

/// Runs an element-wise kernel over n items: plans chunks within the binding and group-count
/// limits and batches within the memory budget, one submit per batch. The generic loop (storage
/// buffers, any record size; test kernels such as mathprobe).
void runElementwise(Context::Impl& ctx, const ElementwiseCall& call);

/// One call of the conversion and algebra kernels (shaders/convert.comp): 4 items per invocation,
/// bindings 0, 1 inputs and 2, 3 outputs (see the shader's header).
struct ConvertCall {
    std::int32_t op = 0;  ///< QVK_OP_* (shaders/ops.h)
    std::size_t n = 0;
    std::array<std::uint32_t, 4> params{};  ///< push constants p0..p3
    /// Inputs at bindings 0, 1: count n, or 1 for a broadcast input (Quat only); elemBytes 0 = unused.
    std::array<ElementStream, 2> inputs{};
    /// Outputs at bindings 2, 3: count n; out == nullptr with elemBytes != 0: computed and discarded.
    std::array<ElementStream, 2> outputs{};
    /// Specialization constants 1.. (toEuler / fromEuler: the sequence; one pipeline per value).
    std::vector<std::int32_t> spec{};
};

/// The kernel of operation op (QVK_OP_*): its fast variant (ShaderId::convert_<op>) or its plain one.
vk::ShaderId convertShader(std::int32_t op, bool fast);

/// Whether element-wise calls on ctx take the fast kernel variant (ShaderId::convert_<op>:
/// texel-buffer loads, 64-bit stores) or the plain one (convert_<op>_plain: storage buffers, vec4
/// loads and stores); both give the same results bit for bit. Fast where the device has shaderInt64
/// and scalar block layout (the results of 4 items go out as u64vec4 at 16-byte offsets; the
/// RGBA32F storage texel buffers of the loads every Vulkan device has). Tests force the plain
/// variant by clearing Context::Impl::shaderInt64 (which sends SLERP's automatic path to plain as
/// well) or Context::Impl::scalarBlockLayout (element-wise only).
inline bool elementwiseFast(const Context::Impl& ctx) { return ctx.dev.shaderInt64 && ctx.dev.scalarBlockLayout; }

/// Runs a ConvertCall: chunks on whole 4-item groups (whole texels for every record size) within
/// the binding, texel and group-count limits, batches within the memory budget, one submit per
/// batch. Inputs are read in place where the device can import them, else copied; outputs are
/// written in place into the caller's memory where it can be imported, else read back. The last
/// n % 4 items of a chunk run as one padded group of their own (copied in, read back).
void runConvert(Context::Impl& ctx, const ConvertCall& call);

}  // namespace quatvk::ops
