// The element-wise run loop (see elementwise.hpp).
#include "ops/elementwise.hpp"

#include <algorithm>
#include <string>

namespace quatvk::ops {

void runElementwise(Context::Impl& ctx, const ElementwiseCall& call) {
    ctx.beginCall();
    if (call.n == 0) return;
    std::vector<std::uint32_t> perItem;
    std::uint32_t bcast = 0;
    for (std::size_t s = 0; s < call.streams.size(); ++s) {
        const ElementStream& st = call.streams[s];
        if (st.count == call.n) perItem.push_back(st.elemBytes);
        else if (st.count == 1 && st.in) bcast |= 1u << s;
        else throw InvalidArgument("quatvk internal: stream " + std::to_string(s) + " has " + std::to_string(st.count) +
                                   " elements for " + std::to_string(call.n) + " items");
    }
    std::uint32_t perGroup = call.workgroupSize * call.itemsPerInvocation;
    std::size_t nb = std::max<std::size_t>(call.bindingCount, call.streams.size());
    std::vector<VkDescriptorType> types(nb, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER);
    vk::Kernel* k;
    {
        std::lock_guard lock(ctx.mutex);
        k = &ctx.kernel(call.shader, types, call.workgroupSize, call.spec);
    }
    for (const vk::BatchPlan& bp : vk::planChunks(call.n, perItem, perGroup, ctx.limits)) {
        vk::Batch batch(ctx);
        std::vector<const vk::Buffer*> bufs(call.streams.size());
        std::vector<VkDeviceSize> base(call.streams.size(), 0);  // byte offset of the batch's first item
        for (std::size_t s = 0; s < call.streams.size(); ++s) {
            const ElementStream& st = call.streams[s];
            if (bcast & (1u << s)) bufs[s] = &batch.upload(st.in, st.elemBytes);
            else if (st.in) {
                // The caller's input in place where the device can import it, else a copy.
                const void* src = static_cast<const char*>(st.in) + bp.first * st.elemBytes;
                const VkDeviceSize bytes = bp.count * st.elemBytes;
                bufs[s] = batch.import(src, bytes, ctx.limits.offsetAlignment, base[s]);
                if (!bufs[s]) bufs[s] = &batch.upload(src, bytes);
            } else bufs[s] = &batch.output(bp.count * st.elemBytes, static_cast<char*>(st.out) + bp.first * st.elemBytes);
        }
        std::vector<vk::Range> ranges(nb);
        for (std::size_t s = call.streams.size(); s < nb; ++s) ranges[s] = {&batch.scratch(16), 0, 16};
        for (const vk::Chunk& c : bp.chunks) {
            for (std::size_t s = 0; s < call.streams.size(); ++s) {
                std::uint32_t eb = call.streams[s].elemBytes;
                if (bcast & (1u << s)) ranges[s] = {bufs[s], 0, eb};
                else ranges[s] = {bufs[s], base[s] + (c.first - bp.first) * eb, c.count * eb};
            }
            ElementPush pc{std::uint32_t(c.count), bcast, {call.params[0], call.params[1], call.params[2], call.params[3]}};
            std::uint32_t groups = std::uint32_t((c.count + perGroup - 1) / perGroup);
            batch.dispatch(*k, ranges, &pc, sizeof(pc), groups);
        }
        batch.finish();
    }
}

}  // namespace quatvk::ops
