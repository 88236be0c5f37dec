// The element-wise run loop (see elementwise.hpp), and the gpu:: functions of the catalog's unary rows.
#include "ops/elementwise.hpp"

#include <algorithm>
#include <cstring>
#include <iterator>
#include <memory>
#include <string>

#include "ops/gpu_wrappers.hpp"
#include "shaders/ops.h"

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
        else
            throw InvalidArgument("quatvk internal: stream " + std::to_string(s) + " has " + std::to_string(st.count) +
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
    // Batches in flight (vk::BatchRing): on devices that stage, the copies of one overlap the
    // compute of another; on direct-mapped ones each is waited for before the next.
    vk::BatchRing ring(ctx);
    for (const vk::BatchPlan& bp : vk::planChunks(call.n, perItem, perGroup, ring.plan(ctx.tuning.limits))) {
        vk::Batch& batch = ring.next();
        std::vector<const vk::Buffer*> bufs(call.streams.size());
        std::vector<VkDeviceSize> base(call.streams.size(), 0);  // byte offset of the batch's first item
        for (std::size_t s = 0; s < call.streams.size(); ++s) {
            const ElementStream& st = call.streams[s];
            if (bcast & (1u << s)) bufs[s] = &batch.upload(st.in, st.elemBytes);
            else if (st.in) {
                // The caller's input in place where the device can import it, else a copy.
                const void* src = static_cast<const char*>(st.in) + bp.first * st.elemBytes;
                const VkDeviceSize bytes = bp.count * st.elemBytes;
                bufs[s] = batch.import(src, bytes, ctx.tuning.limits.offsetAlignment, base[s]);
                if (!bufs[s]) bufs[s] = &batch.upload(src, bytes);
            } else
                bufs[s] = &batch.output(bp.count * st.elemBytes, static_cast<char*>(st.out) + bp.first * st.elemBytes);
        }
        std::vector<vk::Range> ranges(nb);
        for (std::size_t s = call.streams.size(); s < nb; ++s) ranges[s] = {&batch.scratch(16), 0, 16};
        for (const vk::Chunk& c : bp.chunks) {
            for (std::size_t s = 0; s < call.streams.size(); ++s) {
                std::uint32_t eb = call.streams[s].elemBytes;
                if (bcast & (1u << s)) ranges[s] = {bufs[s], 0, eb};
                else ranges[s] = {bufs[s], base[s] + (c.first - bp.first) * eb, c.count * eb};
            }
            ElementPush pc{
                std::uint32_t(c.count), bcast, {call.params[0], call.params[1], call.params[2], call.params[3]}};
            std::uint32_t groups = std::uint32_t((c.count + perGroup - 1) / perGroup);
            batch.dispatch(*k, ranges, &pc, sizeof(pc), groups);
        }
        ring.submit();
    }
    ring.drain();
}

}  // namespace quatvk::ops

namespace quatvk::ops {
namespace {

constexpr std::uint32_t kConvertWorkgroup = 64;
constexpr std::uint32_t kItemsPerInvocation = 4;
constexpr std::size_t kMaxRecord = 64;  // Mat4

/// A device range bound to one binding for a batch: buffer and the byte offset of the batch's first item.
struct Bound {
    const vk::Buffer* buffer = nullptr;
    VkDeviceSize base = 0;
};

/// The last count % 4 items of a chunk, run as one padded group: inputs copied into 4-item buffers
/// (zeros after the items), results read back into `result` and copied to the caller after finish().
struct Tail {
    std::size_t first = 0, count = 0;  ///< absolute item index, items (1..3)
    std::array<const vk::Buffer*, 2> in{}, out{};
    std::array<std::array<unsigned char, 4 * kMaxRecord>, 2> result{};
};

}  // namespace

// The kernel of each operation: convert_<op> / convert_<op>_plain, in QVK_OP_* order (the list
// QVK_CONVERT_OPS in CMakeLists.txt compiles them and writes shaders/convert_ops.inc).
vk::ShaderId convertShader(std::int32_t op, bool fast) {
    using S = vk::ShaderId;
#define QUATVK_CONVERT_OP(op) S::convert_##op,
    static constexpr S kFast[] = {
#include "shaders/convert_ops.inc"
    };
#undef QUATVK_CONVERT_OP
#define QUATVK_CONVERT_OP(op) S::convert_##op##_plain,
    static constexpr S kPlain[] = {
#include "shaders/convert_ops.inc"
    };
#undef QUATVK_CONVERT_OP
    static_assert(std::size(kFast) == QVK_OP_COUNT && std::size(kPlain) == std::size(kFast),
                  "QVK_CONVERT_OPS (CMakeLists.txt) must list every QVK_OP_* of shaders/ops.h, in order");
    static_assert(kFast[QVK_OP_TO_MATRIX] == S::convert_to_matrix && kFast[QVK_OP_FROM_EULER] == S::convert_from_euler);
    if (op < 0 || std::size_t(op) >= std::size(kFast))
        throw Error("quatvk internal: no element-wise operation " + std::to_string(op));
    return fast ? kFast[op] : kPlain[op];
}

void runConvert(Context::Impl& ctx, const ConvertCall& call) {
    ctx.beginCall();
    const std::size_t n = call.n;
    if (n == 0) return;
    const bool fast = elementwiseFast(ctx);
    std::vector<std::uint32_t> perItem;
    std::uint32_t bcast = 0;
    for (std::size_t s = 0; s < 2; ++s) {
        const ElementStream& st = call.inputs[s];
        if (!st.elemBytes) continue;
        if (st.elemBytes > kMaxRecord || !st.in)
            throw InvalidArgument("quatvk internal: bad convert input " + std::to_string(s));
        if (st.count == n) perItem.push_back(st.elemBytes);
        else if (st.count == 1 && (st.elemBytes == 16 || st.elemBytes == 28)) bcast |= 1u << s;  // Quat, Pose
        else
            throw InvalidArgument("quatvk internal: input " + std::to_string(s) + " has " + std::to_string(st.count) +
                                  " elements for " + std::to_string(n) + " items");
    }
    for (std::size_t s = 0; s < 2; ++s) {
        const ElementStream& st = call.outputs[s];
        if (!st.elemBytes) continue;
        if (st.elemBytes > kMaxRecord || st.count != n)
            throw InvalidArgument("quatvk internal: bad convert output " + std::to_string(s));
        perItem.push_back(st.elemBytes);
    }
    // Every binding offset 16-byte aligned at least and chunks cut at whole groups of 4 items: a
    // chunk's records then start on a texel boundary for every record size. Texel views count
    // against maxTexelBufferElements.
    vk::PlanLimits L = vk::limits(ctx, fast ? vk::Binding::texel : vk::Binding::storage);
    L.offsetAlignment = std::max<std::uint64_t>(L.offsetAlignment, 16);
    L.itemMultiple = kItemsPerInvocation;
    vk::Kernel* k = &ctx.kernel(convertShader(call.op, fast), kConvertWorkgroup, call.spec);
    const std::uint32_t perGroup = kConvertWorkgroup * kItemsPerInvocation;
    // Batches in flight (vk::BatchRing): on devices that stage, the host and device copies of
    // one overlap the compute of another; on direct-mapped ones each is waited for before the next.
    vk::BatchRing ring(ctx);
    L = ring.plan(L);
    for (const vk::BatchPlan& bp : vk::planChunks(n, perItem, perGroup, L)) {
        vk::Batch& batch = ring.next();
        std::array<Bound, 2> in{}, out{};
        std::array<VkDeviceSize, 2> inBytes{16, 16}, outBytes{16, 16};  // bytes per item as bound (dummy: 16)
        // Dummy bindings: one for unused inputs (never written), and for unused outputs a 16-byte
        // range of its own per dispatch (a statically used output binding counts as written by
        // every dispatch: shared, it would be a write-after-write hazard).
        const vk::Buffer& dummy = batch.scratch(16);
        std::size_t dispatches = 0;
        for (const vk::Chunk& c : bp.chunks)
            dispatches += (c.count >= kItemsPerInvocation ? 1 : 0) + (c.count % kItemsPerInvocation ? 1 : 0);
        const VkDeviceSize dummyStride = L.offsetAlignment;
        const vk::Buffer& dummyOut = batch.scratch(dispatches * dummyStride);
        std::size_t dispatchIndex = 0;
        auto nextDummyOut = [&] { return vk::Range{&dummyOut, dummyStride * dispatchIndex, 16}; };
        for (std::size_t s = 0; s < 2; ++s) {
            const ElementStream& st = call.inputs[s];
            if (!st.elemBytes) {
                in[s] = {&dummy, 0};
                continue;
            }
            inBytes[s] = st.elemBytes;
            if (bcast & (1u << s)) {  // the one record, zero-padded to whole texels
                std::array<unsigned char, kMaxRecord> pad{};
                std::memcpy(pad.data(), st.in, st.elemBytes);
                in[s] = {&batch.upload(pad.data(), (st.elemBytes + 15) / 16 * 16), 0};
                continue;
            }
            // The caller's input in place where the device can import it, else a copy.
            const void* src = static_cast<const char*>(st.in) + bp.first * st.elemBytes;
            const VkDeviceSize bytes = bp.count * st.elemBytes;
            VkDeviceSize off = 0;
            const vk::Buffer* b = batch.import(src, bytes, L.offsetAlignment, off);
            in[s] = b ? Bound{b, off} : Bound{&batch.upload(src, bytes), 0};
        }
        for (std::size_t s = 0; s < 2; ++s) {
            const ElementStream& st = call.outputs[s];
            if (!st.elemBytes) continue;  // bound per dispatch (nextDummyOut)
            outBytes[s] = st.elemBytes;
            const VkDeviceSize bytes = bp.count * st.elemBytes;
            if (!st.out) {
                out[s] = {&batch.scratch(bytes), 0};
                continue;
            }
            // Results straight into the caller's memory where the device can import it, else read back.
            void* dst = static_cast<char*>(st.out) + bp.first * st.elemBytes;
            VkDeviceSize off = 0;
            const vk::Buffer* b = batch.importOutput(dst, bytes, L.offsetAlignment, off);
            out[s] = b ? Bound{b, off} : Bound{&batch.output(bytes, dst), 0};
        }
        // Tails: their padded inputs are uploaded before the first dispatch of the batch. Their
        // results are read back into the Tails, which live until the batch's then() has copied them.
        auto tailsHeld = std::make_shared<std::vector<Tail>>();
        std::vector<Tail>& tails = *tailsHeld;
        for (const vk::Chunk& c : bp.chunks) {
            const std::size_t rem = c.count % kItemsPerInvocation;
            if (!rem) continue;
            Tail& t = tails.emplace_back();
            t.first = c.first + c.count - rem;
            t.count = rem;
            for (std::size_t s = 0; s < 2; ++s) {
                const ElementStream& st = call.inputs[s];
                if (!st.elemBytes || (bcast & (1u << s))) {
                    t.in[s] = in[s].buffer;  // dummy or the broadcast record, bound at 0
                    continue;
                }
                std::array<unsigned char, 4 * kMaxRecord> pad{};
                std::memcpy(pad.data(), static_cast<const char*>(st.in) + t.first * st.elemBytes, rem * st.elemBytes);
                t.in[s] = &batch.upload(pad.data(), 4 * st.elemBytes);
            }
        }
        for (Tail& t : tails)
            for (std::size_t s = 0; s < 2; ++s) {
                const ElementStream& st = call.outputs[s];
                if (!st.elemBytes) continue;  // bound per dispatch (nextDummyOut)
                if (!st.out) t.out[s] = &batch.scratch(4 * st.elemBytes);
                else t.out[s] = &batch.output(4 * st.elemBytes, t.result[s].data());
            }

        auto dispatch = [&](std::array<vk::Range, 2> ins, std::array<vk::Range, 2> outs, std::size_t items) {
            ElementPush pc{
                std::uint32_t(items), bcast, {call.params[0], call.params[1], call.params[2], call.params[3]}};
            const std::uint32_t groups = std::uint32_t((items + perGroup - 1) / perGroup);
            if (fast) {
                VkBufferView views[2] = {batch.texelView(*ins[0].buffer, ins[0].offset, ins[0].bytes),
                                         batch.texelView(*ins[1].buffer, ins[1].offset, ins[1].bytes)};
                batch.dispatch(*k, outs, &pc, sizeof pc, groups, views);
            } else {
                vk::Range r[4] = {ins[0], ins[1], outs[0], outs[1]};
                batch.dispatch(*k, r, &pc, sizeof pc, groups);
            }
            ++dispatchIndex;
        };
        auto bcastOrDummy = [&](std::size_t s) { return !call.inputs[s].elemBytes || (bcast & (1u << s)); };
        // The bytes bound for a dummy (16) or broadcast input (its record in whole texels).
        auto oneBytes = [&](std::size_t s) { return std::max<VkDeviceSize>(16, (inBytes[s] + 15) / 16 * 16); };
        for (const vk::Chunk& c : bp.chunks) {
            const std::size_t full = c.count - c.count % kItemsPerInvocation, local = c.first - bp.first;
            if (!full) continue;
            std::array<vk::Range, 2> ins, outs;
            for (std::size_t s = 0; s < 2; ++s) {
                ins[s] = bcastOrDummy(s) ? vk::Range{in[s].buffer, 0, oneBytes(s)}
                                         : vk::Range{in[s].buffer, in[s].base + local * inBytes[s], full * inBytes[s]};
                outs[s] = !call.outputs[s].elemBytes
                              ? nextDummyOut()
                              : vk::Range{out[s].buffer, out[s].base + local * outBytes[s], full * outBytes[s]};
            }
            dispatch(ins, outs, full);
        }
        for (const Tail& t : tails) {
            std::array<vk::Range, 2> ins, outs;
            for (std::size_t s = 0; s < 2; ++s) {
                ins[s] = bcastOrDummy(s) ? vk::Range{t.in[s], 0, oneBytes(s)} : vk::Range{t.in[s], 0, 4 * inBytes[s]};
                outs[s] = !call.outputs[s].elemBytes ? nextDummyOut() : vk::Range{t.out[s], 0, 4 * outBytes[s]};
            }
            dispatch(ins, outs, kItemsPerInvocation);
        }
        if (!tails.empty())
            batch.then([tailsHeld, outputs = call.outputs] {
                for (const Tail& t : *tailsHeld)
                    for (std::size_t s = 0; s < 2; ++s) {
                        const ElementStream& st = outputs[s];
                        if (st.elemBytes && st.out)
                            std::memcpy(static_cast<char*>(st.out) + t.first * st.elemBytes, t.result[s].data(),
                                        t.count * st.elemBytes);
                    }
            });
        ring.submit();
    }
    ring.drain();
}

}  // namespace quatvk::ops

namespace quatvk::gpu {

using ops::unary;

// The unary rows of the catalog (catalog/elementwise.def): the size check, the automatic policy's
// host path, the kernel. The other forms are written out in ops/algebra.cpp and ops/convert.cpp.
#define QVK_GPU_unary(ID, api, In, Out)                                               \
    void api(Context& ctx, std::span<const In> in, std::span<Out> out) {              \
        unary(ctx, QVK_OP_##ID, #api, in, out, {}, hostpath::Op::api, hostpath::api); \
    }
#define QVK_GPU_unary_angles(ID, api, In, Out)
#define QVK_GPU_multiply(ID, api, In, Out)
#define QVK_GPU_rotate(ID, api, In, Out)
#define QVK_GPU_to_euler(ID, api, In, Out)
#define QVK_GPU_from_euler(ID, api, In, Out)
#define QVK_ELEMENTWISE(ID, api, snake, form, In, In2, Out, ...) QVK_GPU_##form(ID, api, In, Out)
#include "catalog/elementwise.def"
#undef QVK_GPU_unary
#undef QVK_GPU_unary_angles
#undef QVK_GPU_multiply
#undef QVK_GPU_rotate
#undef QVK_GPU_to_euler
#undef QVK_GPU_from_euler

}  // namespace quatvk::gpu
