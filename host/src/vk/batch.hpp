// vk::Batch: record, submit, wait, with the barriers of the data flow; its vk::Io moves the data.
// Internal.
#pragma once

#include <volk.h>

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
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
/// transfer/host before readback. With Context::Impl::splitTransfers the staging copies go in
/// command buffers of their own on the transfer queue: upload -> (semaphore) -> compute ->
/// (semaphore) -> readback, the fence on the last submit. submit() and wait() may be apart (other
/// batches recorded and submitted in between: vk::BatchRing); finish() is both.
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
    Buffer& upload(const void* data, VkDeviceSize bytes, bool texelView = false) {
        return io_.in(data, bytes, texelView);
    }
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
    /// Ends recording and submits (no wait). Counts one submit in this thread's figures.
    void submit();
    /// Waits for the submitted work, copies results to their host destinations, then runs the
    /// then() functions in order. Adds device time to this thread's figures.
    void wait();
    /// submit() and wait().
    void finish() {
        submit();
        wait();
    }
    /// Host work to run once the results are back (wait()): the copies of a run loop out of host
    /// memory the readback wrote (the function keeps that memory alive).
    void then(std::function<void()> f) { then_.push_back(std::move(f)); }
    bool submitted() const { return submitted_; }

private:
    Context::Impl& ctx_;
    Io io_;
    VkCommandPool pool_ = VK_NULL_HANDLE;
    VkCommandBuffer cmd_ = VK_NULL_HANDLE;
    VkFence fence_ = VK_NULL_HANDLE;
    VkQueryPool queries_ = VK_NULL_HANDLE;
    // splitTransfers: the transfer-family pool, upload and readback command buffers, semaphores.
    VkCommandPool transferPool_ = VK_NULL_HANDLE;
    VkCommandBuffer transferCmd_[2] = {VK_NULL_HANDLE, VK_NULL_HANDLE};
    VkSemaphore semaphores_[2] = {VK_NULL_HANDLE, VK_NULL_HANDLE};
    bool split_ = false;
    bool anyUploads_ = false;
    std::vector<std::function<void()>> then_;
    std::vector<VkDescriptorPool> pools_;  ///< pools_[0, nextPool_) in use, the rest reset and unused
    std::size_t nextPool_ = 0;
    std::vector<VkBufferView> views_;
    std::uint32_t setsLeft_ = 0;
    bool recordingDispatches_ = false;
    bool submitted_ = false;       ///< submit() was called
    bool anySubmitted_ = false;    ///< some vkQueueSubmit of this batch succeeded
    bool fenceSubmitted_ = false;  ///< the submit that signals fence_ succeeded
    bool finished_ = false;

    VkDescriptorSet allocateSet(Kernel& k);
    void beginDispatches();
};

/// The batches of one run loop in flight, oldest first. Each iteration takes next(), records,
/// submit()s; with `depth` batches in flight next() first waits for the oldest (its results are
/// copied and its then() functions run), so the host copies into and out of staging memory and
/// the device copies of other batches overlap each batch's compute. depth is
/// Context::Impl::pipelineDepth on devices that stage and 1 on direct-mapped ones, where submit()
/// waits at once (the batch-by-batch loop of before, whose Slots are shared by every batch).
/// One thread; drain() before reading results. On an exception the destructor waits for the
/// batches in flight and drops their results.
class BatchRing {
public:
    explicit BatchRing(Context::Impl& ctx);
    ~BatchRing();
    BatchRing(const BatchRing&) = delete;
    BatchRing& operator=(const BatchRing&) = delete;

    /// A new batch (see Batch(ctx, slots)); waits for the oldest while `depth` are in flight.
    Batch& next(Slots* slots = nullptr);
    /// Submits the batch of the last next(); depth 1: waits for it too.
    void submit();
    /// Waits for every batch in flight, oldest first.
    void drain();
    std::uint32_t depth() const { return depth_; }
    /// The planner limits for this ring: with depth > 1, batches of at most pipelineBatchBytes.
    PlanLimits plan(PlanLimits L) const;

private:
    void retireOldest();
    Context::Impl& ctx_;
    std::uint32_t depth_;
    std::deque<std::unique_ptr<Batch>> flight_;
    bool open_ = false;  ///< the newest batch is still being recorded
};

}  // namespace quatvk::vk
