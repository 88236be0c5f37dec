// Buffers, kernels, the batch recorder and the element-wise runner.
#include <algorithm>
#include <cstdint>
#ifdef __linux__
#include <sys/mman.h>
#endif
#include <cstring>
#include <string>
#include <utility>

#include "vk/vk.hpp"

namespace quatvk::vk {

std::span<const std::uint32_t> spirv(ShaderId id);

Buffer& Buffer::operator=(Buffer&& o) noexcept {
    if (this != &o) {
        this->~Buffer();
        buffer = std::exchange(o.buffer, VkBuffer(VK_NULL_HANDLE));
        memory = std::exchange(o.memory, VkDeviceMemory(VK_NULL_HANDLE));
        view = std::exchange(o.view, VkBufferView(VK_NULL_HANDLE));
        mapped = std::exchange(o.mapped, nullptr);
        size = o.size;
        coherent = o.coherent;
        imported = o.imported;
        memClass = o.memClass;
        owner = std::exchange(o.owner, nullptr);
    }
    return *this;
}

Buffer::~Buffer() {
    if (!owner) return;
    auto& d = owner->vkd;
    if (view) d.vkDestroyBufferView(owner->device, view, nullptr);
    if (buffer) d.vkDestroyBuffer(owner->device, buffer, nullptr);
    if (memory) d.vkFreeMemory(owner->device, memory, nullptr);  // unmaps implicitly; an import leaves the host memory alone
    owner = nullptr;
    buffer = VK_NULL_HANDLE;
    memory = VK_NULL_HANDLE;
    view = VK_NULL_HANDLE;
    mapped = nullptr;
}

}  // namespace quatvk::vk

namespace quatvk {
namespace {

/// Large mapped buffers: ask for transparent huge pages, which makes their first touch (a page
/// fault per 4 KiB otherwise, very slow in virtual machines) much cheaper.
void adviseHugePages(const vk::Buffer& b) {
#ifdef __linux__
    constexpr std::uintptr_t kHuge = std::uintptr_t(2) << 20;
    if (!b.mapped || b.size < 2 * kHuge) return;
    std::uintptr_t p = reinterpret_cast<std::uintptr_t>(b.mapped);
    std::uintptr_t first = (p + kHuge - 1) & ~(kHuge - 1), last = (p + b.size) & ~(kHuge - 1);
    if (last > first) (void)madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
#else
    (void)b;
#endif
}

}  // namespace

vk::Buffer Context::Impl::createBuffer(VkDeviceSize bytes, Mem mem, bool texelView) {
    vk::Buffer b;
    b.owner = this;
    b.memClass = std::uint8_t(mem);
    b.size = std::max<VkDeviceSize>(bytes, 16);
    VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    bi.size = b.size;
    bi.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
    // Device buffers can always get texel views: a recycled buffer may serve either use.
    if (texelView || mem == Mem::device) bi.usage |= VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT;
    bi.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    QVK_CHECK_ON(*this, vkd.vkCreateBuffer(device, &bi, nullptr, &b.buffer));
    VkMemoryRequirements req;
    vkd.vkGetBufferMemoryRequirements(device, b.buffer, &req);

    const auto DL = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, HV = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT,
               HC = VK_MEMORY_PROPERTY_HOST_COHERENT_BIT, CA = VK_MEMORY_PROPERTY_HOST_CACHED_BIT;
    int type = -1;
    bool map = true;
    switch (mem) {
        case Mem::device:
            if (direct) type = vk::pickMemoryType(memProps, req.memoryTypeBits, DL | HV, HC | CA, 0);
            else {
                type = vk::pickMemoryType(memProps, req.memoryTypeBits, 0, DL, HV);
                map = false;
            }
            break;
        case Mem::upload: type = vk::pickMemoryType(memProps, req.memoryTypeBits, HV, HC, DL | CA); break;
        case Mem::readback: type = vk::pickMemoryType(memProps, req.memoryTypeBits, HV, CA | HC, DL); break;
    }
    if (type < 0) throw VulkanError("quatvk: no suitable memory type for a buffer of " + std::to_string(bytes) + " bytes", 0);
    VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    ai.allocationSize = req.size;
    ai.memoryTypeIndex = std::uint32_t(type);
    QVK_CHECK_ON(*this, vkd.vkAllocateMemory(device, &ai, nullptr, &b.memory));
    QVK_CHECK_ON(*this, vkd.vkBindBufferMemory(device, b.buffer, b.memory, 0));
    b.coherent = memProps.memoryTypes[type].propertyFlags & HC;
    if (map) {
        QVK_CHECK_ON(*this, vkd.vkMapMemory(device, b.memory, 0, VK_WHOLE_SIZE, 0, &b.mapped));
        adviseHugePages(b);
    }
    if (texelView) {
        VkBufferViewCreateInfo vi{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
        vi.buffer = b.buffer;
        vi.format = VK_FORMAT_R32G32B32A32_SFLOAT;
        vi.range = VK_WHOLE_SIZE;
        QVK_CHECK_ON(*this, vkd.vkCreateBufferView(device, &vi, nullptr, &b.view));
    }
    return b;
}

std::unique_ptr<vk::Buffer> Context::Impl::acquireBuffer(VkDeviceSize bytes, Mem mem, bool texelView) {
    {
        std::lock_guard lock(mutex);
        auto& pool = freeBuffers[int(mem)];
        // The smallest free buffer that fits and wastes at most half of itself.
        std::size_t best = pool.size();
        for (std::size_t i = 0; i < pool.size(); ++i) {
            VkDeviceSize sz = pool[i]->size;
            // A whole-buffer texel view must stay within maxTexelBufferElements.
            bool viewOk = !texelView || pool[i]->view || sz <= VkDeviceSize(props.limits.maxTexelBufferElements) * 16;
            if (sz >= bytes && viewOk && sz / 2 <= std::max<VkDeviceSize>(bytes, 4096) &&
                (best == pool.size() || sz < pool[best]->size))
                best = i;
        }
        if (best < pool.size()) {
            auto b = std::move(pool[best]);
            pool.erase(pool.begin() + std::ptrdiff_t(best));
            freeBytes -= b->size;
            if (texelView && !b->view) {
                VkBufferViewCreateInfo vi{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
                vi.buffer = b->buffer;
                vi.format = VK_FORMAT_R32G32B32A32_SFLOAT;
                vi.range = VK_WHOLE_SIZE;
                QVK_CHECK_ON(*this, vkd.vkCreateBufferView(device, &vi, nullptr, &b->view));
            }
            return b;
        }
    }
    return std::make_unique<vk::Buffer>(createBuffer(bytes, mem, texelView));
}

void Context::Impl::recycleBuffer(std::unique_ptr<vk::Buffer> b) {
    if (!b || !b->buffer || b->imported) return;  // an import ends with the call that lent the memory
    std::lock_guard lock(mutex);
    // Keep at most kMaxFreeBytes: the most recently used buffers stay, older ones are freed.
    const VkDeviceSize kMaxFreeBytes = std::min<VkDeviceSize>(limits.maxBatchBytes * 2, VkDeviceSize(1) << 30);
    if (b->size > kMaxFreeBytes) return;
    std::size_t mem = b->memClass;
    freeBytes += b->size;
    freeBuffers[mem].push_back(std::move(b));
    for (auto& pool : freeBuffers)
        while (freeBytes > kMaxFreeBytes && !pool.empty()) {
            freeBytes -= pool.front()->size;
            pool.erase(pool.begin());
        }
}

std::unique_ptr<vk::Buffer> Context::Impl::importHost(const void* p, VkDeviceSize bytes, VkDeviceSize offsetAlignment,
                                                      VkDeviceSize& offset, bool output) {
    offset = 0;
    if (!importable(p, 1) || bytes == 0 || bytes < importMinBytes) return nullptr;
    const auto handle = VK_EXTERNAL_MEMORY_HANDLE_TYPE_HOST_ALLOCATION_BIT_EXT;
    const std::uintptr_t a = std::uintptr_t(importAlignment), at = reinterpret_cast<std::uintptr_t>(p);
    const std::uintptr_t base = at & ~(a - 1), end = (at + std::uintptr_t(bytes) + a - 1) & ~(a - 1);
    const VkDeviceSize off = at - base, size = end - base;
    auto fallback = [&]() -> std::unique_ptr<vk::Buffer> {
        (output ? outputImportFallbacks : hostImportFallbacks)++;
        return nullptr;
    };
    // The callers bind at `off` plus aligned offsets: `off` itself must be aligned for them.
    if (!importable(p, offsetAlignment)) return fallback();
    if (maxAllocationBytes && size > maxAllocationBytes) return fallback();
    void* host = reinterpret_cast<void*>(base);
    VkMemoryHostPointerPropertiesEXT hp{VK_STRUCTURE_TYPE_MEMORY_HOST_POINTER_PROPERTIES_EXT};
    if (vkd.vkGetMemoryHostPointerPropertiesEXT(device, handle, host, &hp) != VK_SUCCESS || hp.memoryTypeBits == 0)
        return fallback();

    auto b = std::make_unique<vk::Buffer>();
    b->owner = this;
    b->imported = true;
    b->size = size;
    VkExternalMemoryBufferCreateInfo ext{VK_STRUCTURE_TYPE_EXTERNAL_MEMORY_BUFFER_CREATE_INFO};
    ext.handleTypes = handle;
    VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO, &ext};
    bi.size = size;
    bi.usage = vk::kImportUsage;
    bi.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    if (vkd.vkCreateBuffer(device, &bi, nullptr, &b->buffer) != VK_SUCCESS) {
        b->buffer = VK_NULL_HANDLE;
        return fallback();
    }
    VkMemoryRequirements req;
    vkd.vkGetBufferMemoryRequirements(device, b->buffer, &req);
    // A host-coherent type the pointer allows (lavapipe has one): the device then sees what the
    // host wrote before the submit with no flush (an imported allocation is never mapped).
    int type = vk::pickMemoryType(memProps, req.memoryTypeBits & hp.memoryTypeBits, VK_MEMORY_PROPERTY_HOST_COHERENT_BIT,
                                  VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, 0);
    if (type < 0 || req.size > size) return fallback();  // ~Buffer destroys the buffer
    VkImportMemoryHostPointerInfoEXT imp{VK_STRUCTURE_TYPE_IMPORT_MEMORY_HOST_POINTER_INFO_EXT};
    imp.handleType = handle;
    imp.pHostPointer = host;
    VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO, &imp};
    ai.allocationSize = size;
    ai.memoryTypeIndex = std::uint32_t(type);
    if (vkd.vkAllocateMemory(device, &ai, nullptr, &b->memory) != VK_SUCCESS) {
        b->memory = VK_NULL_HANDLE;
        return fallback();
    }
    if (vkd.vkBindBufferMemory(device, b->buffer, b->memory, 0) != VK_SUCCESS) return fallback();
    offset = off;
    (output ? outputImports : hostImports)++;
    return b;
}

vk::Kernel& Context::Impl::kernel(vk::ShaderId id, const std::vector<VkDescriptorType>& bindings,
                                  std::uint32_t workgroupSize, const std::vector<std::int32_t>& spec) {
    std::vector<std::int32_t> key = spec;
    key.push_back(std::int32_t(workgroupSize));
    auto it = kernels.find({id, key});
    if (it != kernels.end()) return *it->second;

    auto k = std::make_unique<vk::Kernel>();
    k->bindings = bindings;
    k->workgroupSize = workgroupSize;
    std::vector<VkDescriptorSetLayoutBinding> lb(bindings.size());
    for (std::size_t i = 0; i < bindings.size(); ++i)
        lb[i] = {std::uint32_t(i), bindings[i], 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
    VkDescriptorSetLayoutCreateInfo li{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
    li.bindingCount = std::uint32_t(lb.size());
    li.pBindings = lb.data();
    QVK_CHECK_ON(*this, vkd.vkCreateDescriptorSetLayout(device, &li, nullptr, &k->setLayout));
    VkPushConstantRange pcr{VK_SHADER_STAGE_COMPUTE_BIT, 0, 64};
    VkPipelineLayoutCreateInfo pli{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
    pli.setLayoutCount = 1;
    pli.pSetLayouts = &k->setLayout;
    pli.pushConstantRangeCount = 1;
    pli.pPushConstantRanges = &pcr;
    QVK_CHECK_ON(*this, vkd.vkCreatePipelineLayout(device, &pli, nullptr, &k->layout));

    auto code = vk::spirv(id);
    VkShaderModuleCreateInfo mi{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
    mi.codeSize = code.size_bytes();
    mi.pCode = code.data();
    VkShaderModule module = VK_NULL_HANDLE;
    QVK_CHECK_ON(*this, vkd.vkCreateShaderModule(device, &mi, nullptr, &module));

    std::vector<std::int32_t> values;
    values.push_back(std::int32_t(workgroupSize));
    values.insert(values.end(), spec.begin(), spec.end());
    std::vector<VkSpecializationMapEntry> entries(values.size());
    for (std::size_t i = 0; i < values.size(); ++i)
        entries[i] = {std::uint32_t(i), std::uint32_t(i * sizeof(std::int32_t)), sizeof(std::int32_t)};
    VkSpecializationInfo si{std::uint32_t(entries.size()), entries.data(), values.size() * sizeof(std::int32_t), values.data()};
    VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
    ci.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, nullptr, 0, VK_SHADER_STAGE_COMPUTE_BIT, module, "main", &si};
    ci.layout = k->layout;
    VkResult r = vkd.vkCreateComputePipelines(device, pipelineCache, 1, &ci, nullptr, &k->pipeline);
    vkd.vkDestroyShaderModule(device, module, nullptr);
    QVK_CHECK_ON(*this, r);
    return *kernels.emplace(std::make_pair(id, key), std::move(k)).first->second;
}

}  // namespace quatvk

namespace quatvk::vk {

Batch::Batch(Context::Impl& ctx) : ctx_(ctx) {
    if (ctx_.lost)
        throw DeviceLostError("quatvk: the Vulkan device of this Context was lost earlier (Context::usable() is false); "
                              "create a new Context", VK_ERROR_DEVICE_LOST);
    auto& d = ctx_.vkd;
    // A command pool of its own: recording from several threads at once needs no lock.
    VkCommandPoolCreateInfo pi{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    pi.flags = VK_COMMAND_POOL_CREATE_TRANSIENT_BIT;
    pi.queueFamilyIndex = ctx_.queueFamily;
    QVK_CHECK_ON(ctx_, d.vkCreateCommandPool(ctx_.device, &pi, nullptr, &pool_));
    VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    ai.commandPool = pool_;
    ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    ai.commandBufferCount = 1;
    QVK_CHECK_ON(ctx_, d.vkAllocateCommandBuffers(ctx_.device, &ai, &cmd_));
    VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    QVK_CHECK_ON(ctx_, d.vkCreateFence(ctx_.device, &fi, nullptr, &fence_));
    if (ctx_.timestampValidBits) {
        VkQueryPoolCreateInfo qi{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
        qi.queryType = VK_QUERY_TYPE_TIMESTAMP;
        qi.queryCount = 2;
        QVK_CHECK_ON(ctx_, d.vkCreateQueryPool(ctx_.device, &qi, nullptr, &queries_));
    }
    VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    QVK_CHECK_ON(ctx_, d.vkBeginCommandBuffer(cmd_, &bi));
    if (queries_) d.vkCmdResetQueryPool(cmd_, queries_, 0, 2);
}

Batch::~Batch() {
    auto& d = ctx_.vkd;
    if (!finished_) d.vkDeviceWaitIdle(ctx_.device);  // an exception left work in flight
    // Views and descriptor sets before the buffers they refer to (imported ones are destroyed).
    for (auto p : pools_) d.vkDestroyDescriptorPool(ctx_.device, p, nullptr);
    for (auto v : views_) d.vkDestroyBufferView(ctx_.device, v, nullptr);
    for (auto& b : buffers_) ctx_.recycleBuffer(std::move(b));
    if (queries_) d.vkDestroyQueryPool(ctx_.device, queries_, nullptr);
    if (fence_) d.vkDestroyFence(ctx_.device, fence_, nullptr);
    if (pool_) d.vkDestroyCommandPool(ctx_.device, pool_, nullptr);  // frees cmd_
}

Buffer& Batch::upload(const void* data, VkDeviceSize bytes, bool texelView) {
    if (recordingDispatches_) throw Error("quatvk internal: upload after the first dispatch of a batch");
    // Texel data: room for a view over the last, partial texel as well.
    auto dev = ctx_.acquireBuffer(texelView ? (bytes + 15) / 16 * 16 : bytes, Context::Impl::Mem::device, texelView);
    Buffer* target = dev.get();
    if (!ctx_.direct) {
        auto st = ctx_.acquireBuffer(bytes, Context::Impl::Mem::upload, false);
        copies_.push_back({st.get(), dev.get(), bytes});
        target = st.get();
        buffers_.push_back(std::move(st));
    }
    if (bytes) std::memcpy(target->mapped, data, bytes);
    if (!target->coherent) {
        VkMappedMemoryRange r{VK_STRUCTURE_TYPE_MAPPED_MEMORY_RANGE, nullptr, target->memory, 0, VK_WHOLE_SIZE};
        QVK_CHECK_ON(ctx_, ctx_.vkd.vkFlushMappedMemoryRanges(ctx_.device, 1, &r));
    }
    buffers_.push_back(std::move(dev));
    return *buffers_.back();
}

const Buffer* Batch::import(const void* data, VkDeviceSize bytes, VkDeviceSize offsetAlignment, VkDeviceSize& offset) {
    if (recordingDispatches_) throw Error("quatvk internal: import after the first dispatch of a batch");
    auto b = ctx_.importHost(data, bytes, offsetAlignment, offset);
    if (!b) return nullptr;
    buffers_.push_back(std::move(b));
    return buffers_.back().get();
}

const Buffer* Batch::importOutput(void* data, VkDeviceSize bytes, VkDeviceSize offsetAlignment, VkDeviceSize& offset) {
    if (recordingDispatches_) throw Error("quatvk internal: import after the first dispatch of a batch");
    auto b = ctx_.importHost(data, bytes, offsetAlignment, offset, true);
    if (!b) return nullptr;
    buffers_.push_back(std::move(b));
    return buffers_.back().get();
}

Buffer& Batch::output(VkDeviceSize bytes, void* dst) {
    auto dev = ctx_.acquireBuffer(bytes, Context::Impl::Mem::device, false);
    Buffer* staging = nullptr;
    if (!ctx_.direct) {
        buffers_.push_back(ctx_.acquireBuffer(bytes, Context::Impl::Mem::readback, false));
        staging = buffers_.back().get();
    }
    buffers_.push_back(std::move(dev));
    readbacks_.push_back({buffers_.back().get(), staging, dst, bytes});
    return *buffers_.back();
}

Buffer& Batch::scratch(VkDeviceSize bytes) {
    buffers_.push_back(ctx_.acquireBuffer(bytes, Context::Impl::Mem::device, false));
    return *buffers_.back();
}

void Batch::beginDispatches() {
    if (recordingDispatches_) return;
    recordingDispatches_ = true;
    auto& d = ctx_.vkd;
    for (auto& c : copies_) {
        VkBufferCopy region{0, 0, c.bytes ? c.bytes : 16};
        d.vkCmdCopyBuffer(cmd_, c.staging->buffer, c.device->buffer, 1, &region);
    }
    VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    mb.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT | VK_ACCESS_HOST_WRITE_BIT;
    mb.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
    d.vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_HOST_BIT,
                           VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1, &mb, 0, nullptr, 0, nullptr);
    if (queries_) d.vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, queries_, 0);
}

VkDescriptorSet Batch::allocateSet(Kernel& k) {
    auto& d = ctx_.vkd;
    if (setsLeft_ == 0) {
        constexpr std::uint32_t kSets = 64;
        VkDescriptorPoolSize sizes[] = {{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, kSets * 8},
                                        {VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, kSets * 4}};
        VkDescriptorPoolCreateInfo pi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
        pi.maxSets = kSets;
        pi.poolSizeCount = 2;
        pi.pPoolSizes = sizes;
        VkDescriptorPool pool;
        QVK_CHECK_ON(ctx_, d.vkCreateDescriptorPool(ctx_.device, &pi, nullptr, &pool));
        pools_.push_back(pool);
        setsLeft_ = kSets;
    }
    --setsLeft_;
    VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    ai.descriptorPool = pools_.back();
    ai.descriptorSetCount = 1;
    ai.pSetLayouts = &k.setLayout;
    VkDescriptorSet set;
    QVK_CHECK_ON(ctx_, d.vkAllocateDescriptorSets(ctx_.device, &ai, &set));
    return set;
}

VkBufferView Batch::texelView(const Buffer& b, VkDeviceSize offset, VkDeviceSize bytes) {
    VkBufferViewCreateInfo vi{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
    vi.buffer = b.buffer;
    vi.format = VK_FORMAT_R32G32B32A32_SFLOAT;
    vi.offset = offset;
    vi.range = bytes;
    VkBufferView view;
    QVK_CHECK_ON(ctx_, ctx_.vkd.vkCreateBufferView(ctx_.device, &vi, nullptr, &view));
    views_.push_back(view);
    return view;
}

void Batch::dispatch(Kernel& k, std::span<const Range> ranges, const void* push, std::uint32_t pushBytes,
                     std::uint32_t groupsX, std::span<const VkBufferView> texels) {
    beginDispatches();
    ++ctx_.lastDispatches;
    auto& d = ctx_.vkd;
    VkDescriptorSet set = allocateSet(k);
    std::vector<VkDescriptorBufferInfo> infos(ranges.size());
    std::vector<VkWriteDescriptorSet> writes;
    std::size_t ri = 0, ti = 0;
    for (std::size_t b = 0; b < k.bindings.size(); ++b) {
        VkWriteDescriptorSet w{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
        w.dstSet = set;
        w.dstBinding = std::uint32_t(b);
        w.descriptorCount = 1;
        w.descriptorType = k.bindings[b];
        if (k.bindings[b] == VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER) {
            w.pTexelBufferView = &texels[ti++];
        } else {
            const Range& r = ranges[ri];
            infos[ri] = {r.buffer->buffer, r.offset, std::max<VkDeviceSize>(r.bytes, 4)};
            w.pBufferInfo = &infos[ri++];
        }
        writes.push_back(w);
    }
    d.vkUpdateDescriptorSets(ctx_.device, std::uint32_t(writes.size()), writes.data(), 0, nullptr);
    d.vkCmdBindPipeline(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, k.pipeline);
    d.vkCmdBindDescriptorSets(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, k.layout, 0, 1, &set, 0, nullptr);
    if (pushBytes) d.vkCmdPushConstants(cmd_, k.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, pushBytes, push);
    if (groupsX) d.vkCmdDispatch(cmd_, groupsX, 1, 1);
}

void Batch::barrier() {
    VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
    mb.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
    ctx_.vkd.vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1,
                                  &mb, 0, nullptr, 0, nullptr);
}

void Batch::finish() {
    auto& d = ctx_.vkd;
    beginDispatches();
    if (queries_) d.vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, queries_, 1);
    VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
    mb.dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_HOST_READ_BIT;
    d.vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                           VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &mb, 0, nullptr, 0, nullptr);
    bool anyCopy = false;
    for (auto& r : readbacks_)
        if (r.staging) {
            VkBufferCopy region{0, 0, r.bytes ? r.bytes : 16};
            d.vkCmdCopyBuffer(cmd_, r.device->buffer, r.staging->buffer, 1, &region);
            anyCopy = true;
        }
    if (anyCopy) {
        VkMemoryBarrier hb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        hb.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
        hb.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
        d.vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &hb, 0, nullptr, 0,
                               nullptr);
    }
    QVK_CHECK_ON(ctx_, d.vkEndCommandBuffer(cmd_));
    VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    si.commandBufferCount = 1;
    si.pCommandBuffers = &cmd_;
    {
        std::lock_guard lock(ctx_.mutex);
        QVK_CHECK_ON(ctx_, d.vkQueueSubmit(ctx_.queue, 1, &si, fence_));
        ++ctx_.lastSubmits;
    }
    QVK_CHECK_ON(ctx_, d.vkWaitForFences(ctx_.device, 1, &fence_, VK_TRUE, UINT64_MAX));
    finished_ = true;
    if (queries_) {
        std::uint64_t ts[2] = {0, 0};
        QVK_CHECK_ON(ctx_, d.vkGetQueryPoolResults(ctx_.device, queries_, 0, 2, sizeof(ts), ts, sizeof(std::uint64_t),
                                          VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
        std::uint64_t mask = ctx_.timestampValidBits >= 64 ? ~0ull : ((1ull << ctx_.timestampValidBits) - 1);
        std::uint64_t dt = ((ts[1] & mask) - (ts[0] & mask)) & mask;
        ctx_.lastDeviceTimeNs += double(dt) * ctx_.props.limits.timestampPeriod;
    }
    for (auto& r : readbacks_) {
        Buffer* src = r.staging ? r.staging : r.device;
        if (!src->coherent) {
            VkMappedMemoryRange mr{VK_STRUCTURE_TYPE_MAPPED_MEMORY_RANGE, nullptr, src->memory, 0, VK_WHOLE_SIZE};
            QVK_CHECK_ON(ctx_, d.vkInvalidateMappedMemoryRanges(ctx_.device, 1, &mr));
        }
        if (r.bytes) std::memcpy(r.dst, src->mapped, r.bytes);
    }
}

}  // namespace quatvk::vk
