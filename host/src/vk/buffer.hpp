// Device buffers: RAII over VkBuffer + VkDeviceMemory (+ an optional whole-buffer texel view),
// made, recycled through the Context's free list and imported from host memory by
// Context::Impl::createBuffer / acquireBuffer / recycleBuffer / importHost (buffer.cpp). Internal.
#pragma once

#include <volk.h>

#include <cstdint>

#include "quatvk/context.hpp"

namespace quatvk::vk {

struct Buffer {
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkBufferView view = VK_NULL_HANDLE;  ///< optional RGBA32F texel view
    void* mapped = nullptr;
    VkDeviceSize size = 0;
    bool coherent = true;
    bool imported = false;      ///< wraps a caller's host memory (importHost): never recycled
    std::uint8_t memClass = 0;  ///< Context::Impl::Mem it was allocated as
    Context::Impl* owner = nullptr;

    Buffer() = default;
    Buffer(Buffer&& o) noexcept { *this = std::move(o); }
    Buffer& operator=(Buffer&& o) noexcept;
    ~Buffer();
};

/// Usage of buffers over imported host memory: read by the kernels as storage buffers and
/// through texel views.
constexpr VkBufferUsageFlags kImportUsage =
    VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT;

/// Storage-buffer binding of a byte range of a buffer.
struct Range {
    const Buffer* buffer;
    VkDeviceSize offset;
    VkDeviceSize bytes;
};

}  // namespace quatvk::vk
