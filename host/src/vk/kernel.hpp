// Kernels: a compute pipeline per (shader, specialization constants, workgroup size), cached
// on the Context (Context::Impl::kernel, which locks the cache itself), and the descriptor
// layout of each shader declared once (layoutOf). Internal.
#pragma once

#include <volk.h>

#include <cstdint>
#include <span>
#include <vector>

namespace quatvk::vk {

enum class ShaderId : std::uint32_t {
#define QUATVK_SHADER(name) name,
#include "shaders/all.inc"
#undef QUATVK_SHADER
    test,  ///< SPIR-V supplied by the tests (tests/shaders/) through setTestSpirv
    count_
};
/// Tests only: the SPIR-V that ShaderId::test runs; set once, before the first kernel of it.
void setTestSpirv(std::span<const std::uint32_t> code);

struct Kernel {
    VkDescriptorSetLayout setLayout = VK_NULL_HANDLE;
    VkPipelineLayout layout = VK_NULL_HANDLE;
    VkPipeline pipeline = VK_NULL_HANDLE;
    std::vector<VkDescriptorType> bindings;
    std::uint32_t workgroupSize = 64;
};

/// The descriptor layout of a shader, binding 0, 1, ... in order, declared once (kernel.cpp) for
/// the shaders whose operations use Context::Impl::kernel(id, workgroupSize, spec); empty for the
/// others (whose callers pass their bindings).
std::span<const VkDescriptorType> layoutOf(ShaderId id);

/// The SPIR-V of a shader (embedded at build time).
std::span<const std::uint32_t> spirv(ShaderId id);

}  // namespace quatvk::vk
