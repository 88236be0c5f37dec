// SPIR-V of every shader, embedded at build time (see cmake/Shaders.cmake).
#include <cstdint>
#include <span>

#include "vk/vk.hpp"

// glslang writes `const uint32_t quatvk_spv_<name>[] = {...};` headers, listed in spv_includes.inc.
namespace quatvk::vk::spv {
#include "shaders/spv_includes.inc"
}

namespace quatvk::vk {

static std::span<const std::uint32_t> testSpirv;
void setTestSpirv(std::span<const std::uint32_t> code) { testSpirv = code; }

std::span<const std::uint32_t> spirv(ShaderId id) {
    switch (id) {
        case ShaderId::test: return testSpirv;
#define QUATVK_SHADER(name) \
    case ShaderId::name:    \
        return {spv::quatvk_spv_##name, sizeof(spv::quatvk_spv_##name) / sizeof(std::uint32_t)};
#include "shaders/all.inc"
#undef QUATVK_SHADER
        default: return {};
    }
}

}  // namespace quatvk::vk
