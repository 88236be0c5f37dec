// The batch recorder (see batch.hpp).
#include "vk/batch.hpp"

#include <algorithm>

namespace quatvk::vk {

namespace {

/// A command pool of queue family `family` and `count` primary command buffers from it.
void commandBuffers(Context::Impl& ctx, std::uint32_t family, VkCommandPool& pool, VkCommandBuffer* cmds,
                    std::uint32_t count) {
    auto& d = ctx.dev.vkd;
    VkCommandPoolCreateInfo pi{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    pi.flags = VK_COMMAND_POOL_CREATE_TRANSIENT_BIT;
    pi.queueFamilyIndex = family;
    QVK_CHECK_ON(ctx, d.vkCreateCommandPool(ctx.dev.device, &pi, nullptr, &pool));
    VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    ai.commandPool = pool;
    ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    ai.commandBufferCount = count;
    QVK_CHECK_ON(ctx, d.vkAllocateCommandBuffers(ctx.dev.device, &ai, cmds));
}

}  // namespace

Batch::Batch(Context::Impl& ctx, Slots* slots) : ctx_(ctx), io_(ctx, slots) {
    if (ctx_.dev.lost)
        throw DeviceLostError(
            "quatvk: the Vulkan device of this Context was lost earlier (Context::usable() is false); "
            "create a new Context",
            VK_ERROR_DEVICE_LOST);
    auto& d = ctx_.dev.vkd;
    {
        // The objects of an earlier batch, reset, where there are any.
        std::lock_guard lock(ctx_.mutex);
        if (!ctx_.pools.freeBatchObjects.empty()) {
            Context::Impl::BatchObjects o = std::move(ctx_.pools.freeBatchObjects.back());
            ctx_.pools.freeBatchObjects.pop_back();
            pool_ = o.pool;
            cmd_ = o.cmd;
            fence_ = o.fence;
            queries_ = o.queries;
            pools_ = std::move(o.descriptorPools);
            transferPool_ = o.transferPool;
            transferCmd_[0] = o.transferCmd[0];
            transferCmd_[1] = o.transferCmd[1];
            semaphores_[0] = o.semaphores[0];
            semaphores_[1] = o.semaphores[1];
        }
    }
    if (!pool_) {
        // A command pool of its own: recording from several threads at once needs no lock.
        commandBuffers(ctx_, ctx_.dev.queueFamily, pool_, &cmd_, 1);
        VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
        QVK_CHECK_ON(ctx_, d.vkCreateFence(ctx_.dev.device, &fi, nullptr, &fence_));
        if (ctx_.dev.timestampValidBits) {
            VkQueryPoolCreateInfo qi{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
            qi.queryType = VK_QUERY_TYPE_TIMESTAMP;
            qi.queryCount = 2;
            QVK_CHECK_ON(ctx_, d.vkCreateQueryPool(ctx_.dev.device, &qi, nullptr, &queries_));
        }
    }
    // Staging copies on the transfer queue: their own command buffers and two semaphores (made
    // once, kept with the batch objects).
    split_ = ctx_.tuning.splitTransfers && !ctx_.dev.direct;
    if (split_ && !transferPool_) {
        commandBuffers(ctx_, ctx_.dev.transferFamily, transferPool_, transferCmd_, 2);
        VkSemaphoreCreateInfo si{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
        for (auto& sem : semaphores_) QVK_CHECK_ON(ctx_, d.vkCreateSemaphore(ctx_.dev.device, &si, nullptr, &sem));
    }
    VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    QVK_CHECK_ON(ctx_, d.vkBeginCommandBuffer(cmd_, &bi));
    if (queries_) d.vkCmdResetQueryPool(cmd_, queries_, 0, 2);
    if (split_)
        for (auto c : transferCmd_) QVK_CHECK_ON(ctx_, d.vkBeginCommandBuffer(c, &bi));
}

Batch::~Batch() {
    auto& d = ctx_.dev.vkd;
    // An exception left work in flight: wait for it before its memory goes (a failed submit
    // between the split submits leaves no fence to wait for: wait for the device).
    if (fenceSubmitted_ && !finished_) d.vkWaitForFences(ctx_.dev.device, 1, &fence_, VK_TRUE, UINT64_MAX);
    else if (anySubmitted_ && !finished_) d.vkDeviceWaitIdle(ctx_.dev.device);
    Context::Impl::BatchObjects o{pool_,
                                  cmd_,
                                  fence_,
                                  queries_,
                                  std::move(pools_),
                                  transferPool_,
                                  {transferCmd_[0], transferCmd_[1]},
                                  {semaphores_[0], semaphores_[1]}};
    // A finished batch's objects are reset and kept for the next batch (descriptor sets before
    // the views and buffers they refer to); after an error they are destroyed.
    bool keep = finished_ && !ctx_.dev.lost;
    if (keep)
        for (auto p : o.descriptorPools) keep = keep && d.vkResetDescriptorPool(ctx_.dev.device, p, 0) == VK_SUCCESS;
    if (keep)
        keep = d.vkResetCommandPool(ctx_.dev.device, o.pool, 0) == VK_SUCCESS &&
               d.vkResetFences(ctx_.dev.device, 1, &o.fence) == VK_SUCCESS;
    if (keep && o.transferPool) keep = d.vkResetCommandPool(ctx_.dev.device, o.transferPool, 0) == VK_SUCCESS;
    if (keep) {
        std::lock_guard lock(ctx_.mutex);
        if (ctx_.pools.freeBatchObjects.size() < Context::Impl::kMaxFreeBatchObjects) {
            ctx_.pools.freeBatchObjects.push_back(std::move(o));
            keep = true;
        } else {
            keep = false;
        }
    }
    if (!keep) ctx_.destroy(o);
    for (auto v : views_) d.vkDestroyBufferView(ctx_.dev.device, v, nullptr);
}

void Batch::beginDispatches() {
    if (recordingDispatches_) return;
    recordingDispatches_ = true;
    auto& d = ctx_.dev.vkd;
    anyUploads_ = io_.recordUploads(split_ ? transferCmd_[0] : cmd_);
    // Split: the upload copies are ordered before the kernels by semaphore 0 alone (left out of
    // this barrier, so that synchronization validation checks the semaphore even where all the
    // submits share one queue, as in the tests on lavapipe).
    VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    mb.srcAccessMask = (split_ ? 0 : VK_ACCESS_TRANSFER_WRITE_BIT) | VK_ACCESS_HOST_WRITE_BIT;
    mb.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
    d.vkCmdPipelineBarrier(cmd_, (split_ ? 0 : VK_PIPELINE_STAGE_TRANSFER_BIT) | VK_PIPELINE_STAGE_HOST_BIT,
                           VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1, &mb, 0, nullptr, 0, nullptr);
    if (queries_) d.vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, queries_, 0);
}

VkDescriptorSet Batch::allocateSet(Kernel& k) {
    auto& d = ctx_.dev.vkd;
    constexpr std::uint32_t kSets = 64;
    if (setsLeft_ == 0 && nextPool_ < pools_.size()) {  // a pool of an earlier batch, reset
        ++nextPool_;
        setsLeft_ = kSets;
    }
    if (setsLeft_ == 0) {
        VkDescriptorPoolSize sizes[] = {{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, kSets * 8},
                                        {VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, kSets * 4}};
        VkDescriptorPoolCreateInfo pi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
        pi.maxSets = kSets;
        pi.poolSizeCount = 2;
        pi.pPoolSizes = sizes;
        VkDescriptorPool pool;
        QVK_CHECK_ON(ctx_, d.vkCreateDescriptorPool(ctx_.dev.device, &pi, nullptr, &pool));
        pools_.push_back(pool);
        nextPool_ = pools_.size();
        setsLeft_ = kSets;
    }
    --setsLeft_;
    VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    ai.descriptorPool = pools_[nextPool_ - 1];
    ai.descriptorSetCount = 1;
    ai.pSetLayouts = &k.setLayout;
    VkDescriptorSet set;
    QVK_CHECK_ON(ctx_, d.vkAllocateDescriptorSets(ctx_.dev.device, &ai, &set));
    return set;
}

VkBufferView Batch::texelView(const Buffer& b, VkDeviceSize offset, VkDeviceSize bytes) {
    VkBufferViewCreateInfo vi{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
    vi.buffer = b.buffer;
    vi.format = VK_FORMAT_R32G32B32A32_SFLOAT;
    vi.offset = offset;
    vi.range = bytes;
    VkBufferView view;
    QVK_CHECK_ON(ctx_, ctx_.dev.vkd.vkCreateBufferView(ctx_.dev.device, &vi, nullptr, &view));
    views_.push_back(view);
    return view;
}

void Batch::dispatch(Kernel& k, std::span<const Range> ranges, const void* push, std::uint32_t pushBytes,
                     std::uint32_t groupsX, std::span<const VkBufferView> texels) {
    beginDispatches();
    ++ctx_.stats().dispatches;
    auto& d = ctx_.dev.vkd;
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
    d.vkUpdateDescriptorSets(ctx_.dev.device, std::uint32_t(writes.size()), writes.data(), 0, nullptr);
    d.vkCmdBindPipeline(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, k.pipeline);
    d.vkCmdBindDescriptorSets(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, k.layout, 0, 1, &set, 0, nullptr);
    if (pushBytes) d.vkCmdPushConstants(cmd_, k.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, pushBytes, push);
    if (groupsX) d.vkCmdDispatch(cmd_, groupsX, 1, 1);
}

void Batch::barrier() {
    VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
    mb.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
    ctx_.dev.vkd.vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                                      0, 1, &mb, 0, nullptr, 0, nullptr);
}

void Batch::submit() {
    if (submitted_) throw Error("quatvk internal: a batch submitted twice");
    submitted_ = true;
    auto& d = ctx_.dev.vkd;
    beginDispatches();
    if (queries_) d.vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, queries_, 1);
    // Split: the kernels are ordered before the readback copies by semaphore 1 alone (as above).
    VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
    mb.dstAccessMask = (split_ ? 0 : VK_ACCESS_TRANSFER_READ_BIT) | VK_ACCESS_HOST_READ_BIT;
    d.vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                           (split_ ? 0 : VK_PIPELINE_STAGE_TRANSFER_BIT) | VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &mb, 0,
                           nullptr, 0, nullptr);
    VkCommandBuffer rb = split_ ? transferCmd_[1] : cmd_;
    const bool anyReadbacks = io_.recordReadbacks(rb);
    if (anyReadbacks) {
        VkMemoryBarrier hb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        hb.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
        hb.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
        d.vkCmdPipelineBarrier(rb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &hb, 0, nullptr, 0,
                               nullptr);
    }
    QVK_CHECK_ON(ctx_, d.vkEndCommandBuffer(cmd_));
    if (split_)
        for (auto c : transferCmd_) QVK_CHECK_ON(ctx_, d.vkEndCommandBuffer(c));
    // Split: [upload on the transfer queue] -> semaphore 0 -> compute -> semaphore 1 -> [readback
    // on the transfer queue], the fence on the last; the semaphores carry the memory dependencies
    // (the buffers are CONCURRENT: no ownership transfers). Otherwise one submit.
    VkSubmitInfo si[3] = {
        {VK_STRUCTURE_TYPE_SUBMIT_INFO}, {VK_STRUCTURE_TYPE_SUBMIT_INFO}, {VK_STRUCTURE_TYPE_SUBMIT_INFO}};
    VkQueue queues[3] = {ctx_.dev.queue, ctx_.dev.queue, ctx_.dev.queue};
    std::uint32_t count = 0;
    const VkPipelineStageFlags waitCompute = VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                               waitCopy = VK_PIPELINE_STAGE_TRANSFER_BIT;
    const bool uploadSubmit = split_ && anyUploads_, readbackSubmit = split_ && anyReadbacks;
    if (uploadSubmit) {
        si[count].commandBufferCount = 1;
        si[count].pCommandBuffers = &transferCmd_[0];
        si[count].signalSemaphoreCount = 1;
        si[count].pSignalSemaphores = &semaphores_[0];
        queues[count++] = ctx_.dev.transferQueue;
    }
    si[count].commandBufferCount = 1;
    si[count].pCommandBuffers = &cmd_;
    if (uploadSubmit) {
        si[count].waitSemaphoreCount = 1;
        si[count].pWaitSemaphores = &semaphores_[0];
        si[count].pWaitDstStageMask = &waitCompute;
    }
    if (readbackSubmit) {
        si[count].signalSemaphoreCount = 1;
        si[count].pSignalSemaphores = &semaphores_[1];
    }
    queues[count++] = ctx_.dev.queue;
    if (readbackSubmit) {
        si[count].commandBufferCount = 1;
        si[count].pCommandBuffers = &transferCmd_[1];
        si[count].waitSemaphoreCount = 1;
        si[count].pWaitSemaphores = &semaphores_[1];
        si[count].pWaitDstStageMask = &waitCopy;
        queues[count++] = ctx_.dev.transferQueue;
    }
    {
        std::lock_guard lock(ctx_.mutex);
        for (std::uint32_t i = 0; i < count; ++i) {
            const bool last = i + 1 == count;
            QVK_CHECK_ON(ctx_, d.vkQueueSubmit(queues[i], 1, &si[i], last ? fence_ : VK_NULL_HANDLE));
            anySubmitted_ = true;
            fenceSubmitted_ = last;
        }
        ++ctx_.stats().submits;
    }
}

void Batch::wait() {
    auto& d = ctx_.dev.vkd;
    if (!fenceSubmitted_) throw Error("quatvk internal: wait() on a batch that was not submitted");
    QVK_CHECK_ON(ctx_, d.vkWaitForFences(ctx_.dev.device, 1, &fence_, VK_TRUE, UINT64_MAX));
    finished_ = true;
    if (queries_) {
        std::uint64_t ts[2] = {0, 0};
        QVK_CHECK_ON(ctx_,
                     d.vkGetQueryPoolResults(ctx_.dev.device, queries_, 0, 2, sizeof(ts), ts, sizeof(std::uint64_t),
                                             VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
        std::uint64_t mask = ctx_.dev.timestampValidBits >= 64 ? ~0ull : ((1ull << ctx_.dev.timestampValidBits) - 1);
        std::uint64_t dt = ((ts[1] & mask) - (ts[0] & mask)) & mask;
        ctx_.stats().deviceNs += double(dt) * ctx_.dev.props.limits.timestampPeriod;
    }
    io_.readBack();
    for (auto& f : then_) f();
    then_.clear();
}

BatchRing::BatchRing(Context::Impl& ctx)
    : ctx_(ctx), depth_(ctx.dev.direct ? 1u : std::max<std::uint32_t>(ctx.tuning.pipelineDepth, 1)) {}

BatchRing::~BatchRing() {
    // Only after an exception are batches left: each waits for its own fence as it is destroyed.
    while (!flight_.empty()) flight_.pop_front();
}

PlanLimits BatchRing::plan(PlanLimits L) const {
    if (depth_ > 1)
        L.maxBatchBytes =
            std::min<std::uint64_t>(L.maxBatchBytes, std::max<std::uint64_t>(ctx_.tuning.pipelineBatchBytes, 1));
    return L;
}

Batch& BatchRing::next(Slots* slots) {
    if (open_) throw Error("quatvk internal: BatchRing::next() before the previous batch was submitted");
    while (flight_.size() >= depth_) retireOldest();
    flight_.push_back(std::make_unique<Batch>(ctx_, slots));
    open_ = true;
    return *flight_.back();
}

void BatchRing::submit() {
    if (!open_) throw Error("quatvk internal: BatchRing::submit() without a batch");
    open_ = false;
    flight_.back()->submit();
    const std::uint64_t n = flight_.size();
    std::uint64_t seen = ctx_.counters.maxBatchesInFlight.load();
    while (n > seen && !ctx_.counters.maxBatchesInFlight.compare_exchange_weak(seen, n)) {}
    if (depth_ == 1) retireOldest();
}

void BatchRing::drain() {
    if (open_) throw Error("quatvk internal: BatchRing::drain() with a batch not submitted");
    while (!flight_.empty()) retireOldest();
}

void BatchRing::retireOldest() {
    flight_.front()->wait();
    flight_.pop_front();
}

}  // namespace quatvk::vk
