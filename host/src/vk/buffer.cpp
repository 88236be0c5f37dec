// Buffers (see buffer.hpp): RAII, memory types, the free list, host import.
#include <algorithm>
#include <cstdint>
#ifdef __linux__
#include <sys/mman.h>
#endif
#include <cstring>
#include <string>
#include <utility>

#include "vk/buffer.hpp"
#include "vk/context.hpp"
#include "vk/io.hpp"
#include "vk/memory.hpp"

namespace quatvk::vk {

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
    auto& d = owner->dev.vkd;
    if (view) d.vkDestroyBufferView(owner->dev.device, view, nullptr);
    if (buffer) d.vkDestroyBuffer(owner->dev.device, buffer, nullptr);
    if (memory)
        d.vkFreeMemory(owner->dev.device, memory,
                       nullptr);  // unmaps implicitly; an import leaves the host memory alone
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
    // A dedicated transfer family: every buffer is shared by both families (CONCURRENT), so that
    // the copies on the transfer queue and the kernels on the compute queue need no ownership
    // transfers (docs/design/architecture.md, "Data path"). Untested on lavapipe (one family).
    const std::uint32_t families[2] = {dev.queueFamily, dev.transferFamily};
    if (dev.transferFamily != dev.queueFamily) {
        bi.sharingMode = VK_SHARING_MODE_CONCURRENT;
        bi.queueFamilyIndexCount = 2;
        bi.pQueueFamilyIndices = families;
    }
    QVK_CHECK_ON(*this, dev.vkd.vkCreateBuffer(dev.device, &bi, nullptr, &b.buffer));
    VkMemoryRequirements req;
    dev.vkd.vkGetBufferMemoryRequirements(dev.device, b.buffer, &req);

    const auto DL = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, HV = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT,
               HC = VK_MEMORY_PROPERTY_HOST_COHERENT_BIT, CA = VK_MEMORY_PROPERTY_HOST_CACHED_BIT;
    int type = -1;
    bool map = true;
    switch (mem) {
        case Mem::device:
            if (dev.direct) type = vk::pickMemoryType(dev.memProps, req.memoryTypeBits, DL | HV, HC | CA, 0);
            else {
                type = vk::pickMemoryType(dev.memProps, req.memoryTypeBits, 0, DL, HV);
                map = false;
            }
            break;
        case Mem::upload: type = vk::pickMemoryType(dev.memProps, req.memoryTypeBits, HV, HC, DL | CA); break;
        case Mem::readback: type = vk::pickMemoryType(dev.memProps, req.memoryTypeBits, HV, CA | HC, DL); break;
    }
    if (type < 0)
        throw VulkanError("quatvk: no suitable memory type for a buffer of " + std::to_string(bytes) + " bytes", 0);
    VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    ai.allocationSize = req.size;
    ai.memoryTypeIndex = std::uint32_t(type);
    QVK_CHECK_ON(*this, dev.vkd.vkAllocateMemory(dev.device, &ai, nullptr, &b.memory));
    QVK_CHECK_ON(*this, dev.vkd.vkBindBufferMemory(dev.device, b.buffer, b.memory, 0));
    b.coherent = dev.memProps.memoryTypes[type].propertyFlags & HC;
    if (map) {
        QVK_CHECK_ON(*this, dev.vkd.vkMapMemory(dev.device, b.memory, 0, VK_WHOLE_SIZE, 0, &b.mapped));
        adviseHugePages(b);
    }
    if (texelView) {
        VkBufferViewCreateInfo vi{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
        vi.buffer = b.buffer;
        vi.format = VK_FORMAT_R32G32B32A32_SFLOAT;
        vi.range = VK_WHOLE_SIZE;
        QVK_CHECK_ON(*this, dev.vkd.vkCreateBufferView(dev.device, &vi, nullptr, &b.view));
    }
    return b;
}

std::unique_ptr<vk::Buffer> Context::Impl::acquireBuffer(VkDeviceSize bytes, Mem mem, bool texelView) {
    {
        std::lock_guard lock(mutex);
        auto& pool = pools.freeBuffers[int(mem)];
        // The smallest free buffer that fits and wastes at most half of itself.
        std::size_t best = pool.size();
        for (std::size_t i = 0; i < pool.size(); ++i) {
            VkDeviceSize sz = pool[i]->size;
            // A whole-buffer texel view must stay within maxTexelBufferElements.
            bool viewOk = !texelView || pool[i]->view || sz <= vk::texelViewBytes(*this);
            if (sz >= bytes && viewOk && sz / 2 <= std::max<VkDeviceSize>(bytes, 4096) &&
                (best == pool.size() || sz < pool[best]->size))
                best = i;
        }
        if (best < pool.size()) {
            auto b = std::move(pool[best]);
            pool.erase(pool.begin() + std::ptrdiff_t(best));
            pools.freeBytes -= b->size;
            if (texelView && !b->view) {
                VkBufferViewCreateInfo vi{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
                vi.buffer = b->buffer;
                vi.format = VK_FORMAT_R32G32B32A32_SFLOAT;
                vi.range = VK_WHOLE_SIZE;
                QVK_CHECK_ON(*this, dev.vkd.vkCreateBufferView(dev.device, &vi, nullptr, &b->view));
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
    const VkDeviceSize kMaxFreeBytes = std::min<VkDeviceSize>(tuning.limits.maxBatchBytes * 2, VkDeviceSize(1) << 30);
    if (b->size > kMaxFreeBytes) return;
    std::size_t mem = b->memClass;
    pools.freeBytes += b->size;
    pools.freeBuffers[mem].push_back(std::move(b));
    for (auto& pool : pools.freeBuffers)
        while (pools.freeBytes > kMaxFreeBytes && !pool.empty()) {
            pools.freeBytes -= pool.front()->size;
            pool.erase(pool.begin());
        }
}

std::unique_ptr<vk::Buffer> Context::Impl::importHost(const void* p, VkDeviceSize bytes, VkDeviceSize offsetAlignment,
                                                      VkDeviceSize& offset, bool output) {
    offset = 0;
    if (!importable(p, 1) || bytes == 0 || bytes < tuning.importMinBytes) return nullptr;
    const auto handle = VK_EXTERNAL_MEMORY_HANDLE_TYPE_HOST_ALLOCATION_BIT_EXT;
    const std::uintptr_t a = std::uintptr_t(dev.importAlignment), at = reinterpret_cast<std::uintptr_t>(p);
    const std::uintptr_t base = at & ~(a - 1), end = (at + std::uintptr_t(bytes) + a - 1) & ~(a - 1);
    const VkDeviceSize off = at - base, size = end - base;
    auto fallback = [&]() -> std::unique_ptr<vk::Buffer> {
        (output ? counters.outputImportFallbacks : counters.hostImportFallbacks)++;
        return nullptr;
    };
    // The callers bind at `off` plus aligned offsets: `off` itself must be aligned for them.
    if (!importable(p, offsetAlignment)) return fallback();
    if (dev.maxAllocationBytes && size > dev.maxAllocationBytes) return fallback();
    void* host = reinterpret_cast<void*>(base);
    VkMemoryHostPointerPropertiesEXT hp{VK_STRUCTURE_TYPE_MEMORY_HOST_POINTER_PROPERTIES_EXT};
    if (dev.vkd.vkGetMemoryHostPointerPropertiesEXT(dev.device, handle, host, &hp) != VK_SUCCESS ||
        hp.memoryTypeBits == 0)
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
    if (dev.vkd.vkCreateBuffer(dev.device, &bi, nullptr, &b->buffer) != VK_SUCCESS) {
        b->buffer = VK_NULL_HANDLE;
        return fallback();
    }
    VkMemoryRequirements req;
    dev.vkd.vkGetBufferMemoryRequirements(dev.device, b->buffer, &req);
    // A host-coherent type the pointer allows (lavapipe has one): the device then sees what the
    // host wrote before the submit with no flush (an imported allocation is never mapped).
    int type = vk::pickMemoryType(dev.memProps, req.memoryTypeBits & hp.memoryTypeBits,
                                  VK_MEMORY_PROPERTY_HOST_COHERENT_BIT, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, 0);
    if (type < 0 || req.size > size) return fallback();  // ~Buffer destroys the buffer
    VkImportMemoryHostPointerInfoEXT imp{VK_STRUCTURE_TYPE_IMPORT_MEMORY_HOST_POINTER_INFO_EXT};
    imp.handleType = handle;
    imp.pHostPointer = host;
    VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO, &imp};
    ai.allocationSize = size;
    ai.memoryTypeIndex = std::uint32_t(type);
    if (dev.vkd.vkAllocateMemory(dev.device, &ai, nullptr, &b->memory) != VK_SUCCESS) {
        b->memory = VK_NULL_HANDLE;
        return fallback();
    }
    if (dev.vkd.vkBindBufferMemory(dev.device, b->buffer, b->memory, 0) != VK_SUCCESS) return fallback();
    offset = off;
    (output ? counters.outputImports : counters.hostImports)++;
    return b;
}

}  // namespace quatvk
