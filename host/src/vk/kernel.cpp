// Kernels (see kernel.hpp): pipelines cached per shader and specialization, descriptor layouts.
#include "vk/kernel.hpp"

#include <string>

#include "vk/context.hpp"

namespace quatvk::vk {
namespace {

constexpr VkDescriptorType TX = VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, SB = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;

// SLERP pairs: q0, q1, t (texel views in the fast kernel), out, input flag.
constexpr VkDescriptorType kSlerp[] = {TX, TX, TX, SB, SB};
constexpr VkDescriptorType kSlerpPlain[] = {SB, SB, SB, SB, SB};
// Tracks: keys, key times, query times, track info, query offsets, group tracks, out, flags,
// in-tangents (or spline cubics), out-tangents, rates, accelerations.
constexpr VkDescriptorType kTracks[] = {TX, TX, TX, SB, SB, SB, SB, SB, TX, TX, SB, SB};
constexpr VkDescriptorType kTracksPlain[] = {SB, SB, SB, SB, SB, SB, SB, SB, SB, SB, SB, SB};
// Reductions (ops/reduce.hpp): texel views of the S streams, the same streams as storage
// buffers, group offsets, per-group parameters, partials. align: S = 3 (src, dst, weights);
// mean: S = 2 (rotations, weights).
constexpr VkDescriptorType kAlign[] = {TX, TX, TX, SB, SB, SB, SB, SB, SB};
constexpr VkDescriptorType kMean[] = {TX, TX, SB, SB, SB, SB, SB};
// convert.comp: inputs a and b (texel views in the fast variant), output, gimbal flags.
constexpr VkDescriptorType kConvert[] = {TX, TX, SB, SB};
constexpr VkDescriptorType kConvertPlain[] = {SB, SB, SB, SB};
// reduce_rotations.comp: p, left, right, out, left indices, right indices.
constexpr VkDescriptorType kReduceRotations[] = {SB, SB, SB, SB, SB, SB};
// align_ransac.comp: src, dst (texel views), problems, best hypotheses.
constexpr VkDescriptorType kAlignRansac[] = {TX, TX, SB, SB};

}  // namespace

std::span<const VkDescriptorType> layoutOf(ShaderId id) {
    switch (id) {
        case ShaderId::slerp: return kSlerp;
        case ShaderId::slerp_plain: return kSlerpPlain;
        case ShaderId::slerp_tracks: return kTracks;
        case ShaderId::slerp_tracks_plain: return kTracksPlain;
        case ShaderId::align: return kAlign;
        case ShaderId::align_irls: return kAlign;
        case ShaderId::mean: return kMean;
        case ShaderId::reduce_rotations: return kReduceRotations;
        case ShaderId::align_ransac: return kAlignRansac;
#define QUATVK_CONVERT_OP(op)                     \
    case ShaderId::convert_##op: return kConvert; \
    case ShaderId::convert_##op##_plain:          \
        return kConvertPlain;
#include "shaders/convert_ops.inc"
#undef QUATVK_CONVERT_OP
        default: return {};
    }
}

}  // namespace quatvk::vk

namespace quatvk {

vk::Kernel& Context::Impl::kernel(vk::ShaderId id, std::uint32_t workgroupSize, const std::vector<std::int32_t>& spec) {
    const auto layout = vk::layoutOf(id);
    if (layout.empty())
        throw Error("quatvk internal: no descriptor layout declared for shader " + std::to_string(std::uint32_t(id)));
    return kernel(id, std::vector<VkDescriptorType>(layout.begin(), layout.end()), workgroupSize, spec);
}

vk::Kernel& Context::Impl::kernel(vk::ShaderId id, const std::vector<VkDescriptorType>& bindings,
                                  std::uint32_t workgroupSize, const std::vector<std::int32_t>& spec) {
    std::vector<std::int32_t> key = spec;
    key.push_back(std::int32_t(workgroupSize));
    std::lock_guard lock(pools.kernelMutex);
    auto it = pools.kernels.find({id, key});
    if (it != pools.kernels.end()) return *it->second;

    auto k = std::make_unique<vk::Kernel>();
    k->bindings = bindings;
    k->workgroupSize = workgroupSize;
    std::vector<VkDescriptorSetLayoutBinding> lb(bindings.size());
    for (std::size_t i = 0; i < bindings.size(); ++i)
        lb[i] = {std::uint32_t(i), bindings[i], 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
    VkDescriptorSetLayoutCreateInfo li{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
    li.bindingCount = std::uint32_t(lb.size());
    li.pBindings = lb.data();
    QVK_CHECK_ON(*this, dev.vkd.vkCreateDescriptorSetLayout(dev.device, &li, nullptr, &k->setLayout));
    VkPushConstantRange pcr{VK_SHADER_STAGE_COMPUTE_BIT, 0, 64};
    VkPipelineLayoutCreateInfo pli{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
    pli.setLayoutCount = 1;
    pli.pSetLayouts = &k->setLayout;
    pli.pushConstantRangeCount = 1;
    pli.pPushConstantRanges = &pcr;
    QVK_CHECK_ON(*this, dev.vkd.vkCreatePipelineLayout(dev.device, &pli, nullptr, &k->layout));

    auto code = vk::spirv(id);
    VkShaderModuleCreateInfo mi{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
    mi.codeSize = code.size_bytes();
    mi.pCode = code.data();
    VkShaderModule module = VK_NULL_HANDLE;
    QVK_CHECK_ON(*this, dev.vkd.vkCreateShaderModule(dev.device, &mi, nullptr, &module));

    std::vector<std::int32_t> values;
    values.push_back(std::int32_t(workgroupSize));
    values.insert(values.end(), spec.begin(), spec.end());
    std::vector<VkSpecializationMapEntry> entries(values.size());
    for (std::size_t i = 0; i < values.size(); ++i)
        entries[i] = {std::uint32_t(i), std::uint32_t(i * sizeof(std::int32_t)), sizeof(std::int32_t)};
    VkSpecializationInfo si{std::uint32_t(entries.size()), entries.data(), values.size() * sizeof(std::int32_t),
                            values.data()};
    VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
    ci.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO,
                nullptr,
                0,
                VK_SHADER_STAGE_COMPUTE_BIT,
                module,
                "main",
                &si};
    ci.layout = k->layout;
    VkResult r = dev.vkd.vkCreateComputePipelines(dev.device, dev.pipelineCache, 1, &ci, nullptr, &k->pipeline);
    dev.vkd.vkDestroyShaderModule(dev.device, module, nullptr);
    QVK_CHECK_ON(*this, r);
    return *pools.kernels.emplace(std::make_pair(id, key), std::move(k)).first->second;
}

}  // namespace quatvk
