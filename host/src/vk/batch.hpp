// vk::Batch: record, submit, wait, with the barriers of the data flow; its vk::Io moves the data.
// Internal.
#pragma once

#include <volk.h>

#include <cstdint>
#include <span>
#include <vector>

#include "vk/buffer.hpp"
#include "vk/context.hpp"
#include "vk/io.hpp"
#include "vk/kernel.hpp"

namespace quatvk::vk {

/// One command buffer, one submit, one wait, with the data movement of its Io (io()): inputs,
/// imports, outputs, staging and readback. Barriers: host/transfer writes -> compute before the
/// first dispatch; compute -> compute where the caller asks (`barrier()`); compute ->
/// transfer/host before readback.
class Batch {
public:
    /// slots: the buffers to reuse for io().in / io().out (nullptr: fresh ones from the free list).
    explicit Batch(Context::Impl& ctx, Slots* slots = nullptr);
    ~Batch();
    Batch(const Batch&) = delete;
    Batch& operator=(const Batch&) = delete;

    Io& io() { return io_; }

    // Shorthands of io() (the element-wise run loop uses them).
    /// Device buffer holding a copy of `bytes` of host data (staged if needed).
    Buffer& upload(const void* data, VkDeviceSize bytes, bool texelView = false) { return io_.in(data, bytes, texelView); }
    /// The caller's host range [data, data + bytes), unchanged until finish(), as a device buffer
    /// with no copy (Context::Impl::importHost; direct devices only), kept until the batch ends.
    /// nullptr where it cannot be imported (the caller uploads instead); `offset` receives the
    /// byte offset of data in the buffer, a multiple of offsetAlignment.
    const Buffer* import(const void* data, VkDeviceSize bytes, VkDeviceSize offsetAlignment, VkDeviceSize& offset) {
        return io_.import(data, bytes, offsetAlignment, offset);
    }
    /// The caller's output range written in place by the kernels (Io::importOutput), or nullptr.
    const Buffer* importOutput(void* data, VkDeviceSize bytes, VkDeviceSize offsetAlignment, VkDeviceSize& offset) {
        return io_.importOutput(data, bytes, offsetAlignment, offset);
    }
    /// Device buffer for results; read back into `dst` when the batch finishes.
    Buffer& output(VkDeviceSize bytes, void* dst) { return io_.out(bytes, dst); }
    /// Device buffer that never leaves the device (scratch).
    Buffer& scratch(VkDeviceSize bytes) { return io_.scratch(bytes); }

    /// An RGBA32F storage-texel-buffer view of bytes [offset, offset + bytes) of a buffer created
    /// with texelView = true (offset aligned to minTexelBufferOffsetAlignment, bytes a multiple of
    /// 16 or VK_WHOLE_SIZE). Owned by the batch.
    VkBufferView texelView(const Buffer& b, VkDeviceSize offset, VkDeviceSize bytes);

    /// Binds `ranges` to the kernel's storage-buffer bindings and `texels` to its texel-buffer
    /// bindings, each in binding order, pushes constants, dispatches groupsX workgroups.
    void dispatch(Kernel& k, std::span<const Range> ranges, const void* push, std::uint32_t pushBytes,
                  std::uint32_t groupsX, std::span<const VkBufferView> texels = {});
    VkCommandBuffer commandBuffer() const { return cmd_; }  ///< for tests that record raw commands
    /// compute write -> compute read, for dependent dispatches.
    void barrier();
    /// Submits, waits, copies results to their host destinations. Adds device time to ctx.
    void finish();

private:
    Context::Impl& ctx_;
    Io io_;
    VkCommandPool pool_ = VK_NULL_HANDLE;
    VkCommandBuffer cmd_ = VK_NULL_HANDLE;
    VkFence fence_ = VK_NULL_HANDLE;
    VkQueryPool queries_ = VK_NULL_HANDLE;
    std::vector<VkDescriptorPool> pools_;  ///< pools_[0, nextPool_) in use, the rest reset and unused
    std::size_t nextPool_ = 0;
    std::vector<VkBufferView> views_;
    std::uint32_t setsLeft_ = 0;
    bool recordingDispatches_ = false;
    bool finished_ = false;

    VkDescriptorSet allocateSet(Kernel& k);
    void beginDispatches();
};

}  // namespace quatvk::vk
