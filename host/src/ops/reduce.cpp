// The reduction runner (see reduce.hpp).
#include "ops/reduce.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <string>

namespace quatvk::reduce {
namespace {

vk::Kernel& pipeline(Context::Impl& c, const Kernel& k, bool groups) {
    std::vector<VkDescriptorType> types(k.streams, VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER);
    types.resize(2 * k.streams + 3, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER);
    std::lock_guard lock(c.mutex);
    return c.kernel(k.shader, types, k.workgroupSize,
                    {groups ? 1 : 0, k.weighted ? 1 : 0, std::int32_t(k.itemsPerInvocation / 4), std::int32_t(k.inner),
                     std::int32_t(k.pass)});
}

std::uint64_t alignUp(std::uint64_t v, std::uint64_t a) { return (v + a - 1) / a * a; }

/// Limits of the reduction path: each chunk's texel views and each batch's buffers (created with a
/// whole-buffer texel view) within maxTexelBufferElements.
struct Limits {
    vk::PlanLimits plan;
    std::uint64_t texelBytes;
};

Limits limitsFor(const Context::Impl& c, const Kernel& k) {
    Limits l{c.limits, std::uint64_t(c.props.limits.maxTexelBufferElements) * 16};
    if (k.texelOnly) {
        // Views reach 16 bytes past the data (the last, partial texel): keep that within the limit.
        l.plan.maxBindingBytes = l.texelBytes - 16;
        if (c.options.maxBindingBytes) l.plan.maxBindingBytes = std::min<std::uint64_t>(l.plan.maxBindingBytes, c.options.maxBindingBytes);
    } else {
        l.plan.maxBindingBytes = std::min(l.plan.maxBindingBytes, l.texelBytes);
    }
    return l;
}

std::uint64_t ceil16(std::uint64_t v) { return (v + 15) / 16 * 16; }

/// Inputs and outputs of one batch: on a direct-mapped device, the workspace's buffers, written
/// and read in place; otherwise the batch's own (staged) buffers.
class Io {
public:
    Io(Context::Impl& c, vk::Batch& b, Buffers& ws) : c_(c), b_(b), ws_(ws), direct_(c.direct) {
        for (auto& s : ws_.slots) s.used = false;
    }

    /// stable: src is the caller's input, unchanged during the call (else: host scratch whose
    /// address may come back with other contents).
    const vk::Buffer& in(const void* src, std::uint64_t bytes, bool texel, bool stable) {
        if (!direct_) return b_.upload(src, bytes, texel);
        // The same bytes already there (an earlier pass of this call): nothing to copy.
        if (stable)
            for (auto& s : ws_.slots)
                if (!s.used && s.call == ws_.call && s.src == src && s.bytes == bytes) {
                    s.used = true;
                    return *s.buffer;
                }
        Buffers::Slot& s = slot(texel ? ceil16(bytes) : bytes);  // texel views may cover the last, partial texel
        if (bytes) std::memcpy(s.buffer->mapped, src, bytes);
        if (!s.buffer->coherent) {
            VkMappedMemoryRange r{VK_STRUCTURE_TYPE_MAPPED_MEMORY_RANGE, nullptr, s.buffer->memory, 0, VK_WHOLE_SIZE};
            QVK_CHECK(c_.vkd.vkFlushMappedMemoryRanges(c_.device, 1, &r));
        }
        s.src = stable ? src : nullptr;
        s.bytes = bytes;
        s.call = ws_.call;
        return *s.buffer;
    }

    /// A stream of the caller's input (unchanged during the call), bound at `offset` plus
    /// offsets aligned to `align`: on a direct device that can import host memory, the caller's
    /// own pages with no copy (vk::Batch::import); otherwise (or where the pointer is not aligned
    /// enough, or the driver refuses) a copy as in().
    struct Input {
        const vk::Buffer* buffer;
        VkDeviceSize offset;
    };
    Input caller(const void* src, std::uint64_t bytes, std::uint64_t align) {
        VkDeviceSize offset = 0;
        if (direct_)
            if (const vk::Buffer* b = b_.import(src, bytes, align, offset)) return {b, offset};
        return {&in(src, bytes, true, true), 0};
    }

    /// The batch's one output buffer; read it with result() after finish().
    const vk::Buffer& out(std::uint64_t bytes) {
        if (!direct_) {
            ws_.readback.resize(bytes / 4 + 1);
            return b_.output(bytes, ws_.readback.data());
        }
        Buffers::Slot& s = slot(bytes);
        out_ = s.buffer.get();
        return *out_;
    }

    /// Submits and waits; the output is then readable at result().
    void finish() {
        b_.finish();
        if (out_ && !out_->coherent) {
            VkMappedMemoryRange mr{VK_STRUCTURE_TYPE_MAPPED_MEMORY_RANGE, nullptr, out_->memory, 0, VK_WHOLE_SIZE};
            QVK_CHECK(c_.vkd.vkInvalidateMappedMemoryRanges(c_.device, 1, &mr));
        }
    }
    const float* result() const { return out_ ? static_cast<const float*>(out_->mapped) : ws_.readback.data(); }

private:
    /// A free slot of at least `bytes` (the smallest that fits), else the largest free one grown,
    /// else a new one. Every slot buffer has a texel view (usable either way).
    Buffers::Slot& slot(std::uint64_t bytes) {
        Buffers::Slot* best = nullptr;
        for (auto& s : ws_.slots)
            if (!s.used && s.buffer->size >= bytes && (!best || s.buffer->size < best->buffer->size)) best = &s;
        if (!best) {
            for (auto& s : ws_.slots)
                if (!s.used && (!best || s.buffer->size > best->buffer->size)) best = &s;
            if (!best) best = &ws_.slots.emplace_back();
            c_.recycleBuffer(std::move(best->buffer));  // back to the Context's free list
            std::uint64_t want = std::max<std::uint64_t>(bytes + bytes / 8, 256);
            want = (want + 255) / 256 * 256;
            // The buffer's whole texel view stays within maxTexelBufferElements (inputs are planned so).
            want = std::max<std::uint64_t>(bytes, std::min<std::uint64_t>(want, std::uint64_t(c_.props.limits.maxTexelBufferElements) * 16));
            best->buffer = c_.acquireBuffer(want, Context::Impl::Mem::device, true);
        }
        best->used = true;
        best->src = nullptr;
        return *best;
    }

    Context::Impl& c_;
    vk::Batch& b_;
    Buffers& ws_;
    bool direct_;
    const vk::Buffer* out_ = nullptr;
};

/// The per-batch device buffers of the streams (the batch's first item at byte `base` of each)
/// and the dummy bound in place of absent ones.
struct Uploads {
    std::vector<const vk::Buffer*> stream;
    std::vector<VkDeviceSize> base;
    const vk::Buffer* dummy = nullptr;  // 16 zero bytes with a texel view
};

/// `align`: the binding offset alignment the chunks of the batch are planned for.
Uploads uploadStreams(Io& io, std::span<const Stream> streams, std::size_t first, std::size_t count, std::uint64_t align) {
    static const float zeros[4] = {0, 0, 0, 0};
    Uploads u;
    u.dummy = &io.in(zeros, sizeof zeros, true, true);
    for (const Stream& s : streams) {
        if (!s.data) {
            u.stream.push_back(nullptr);
            u.base.push_back(0);
        } else {
            Io::Input in = io.caller(static_cast<const char*>(s.data) + first * s.elemBytes, count * s.elemBytes, align);
            u.stream.push_back(in.buffer);
            u.base.push_back(in.offset);
        }
    }
    return u;
}

/// Records one dispatch over items [first, first + count) of the batch's uploads (item offsets
/// relative to the batch), with the given offsets, parameters and partials ranges.
void record(vk::Batch& b, vk::Kernel& k, const Kernel& kd, std::span<const Stream> streams, const Uploads& u,
            std::size_t first, std::size_t count, vk::Range offsets, vk::Range params, vk::Range out, const Push& push,
            std::uint32_t groupsX) {
    std::vector<VkBufferView> views;
    std::vector<vk::Range> ranges;
    for (std::size_t s = 0; s < streams.size(); ++s) {
        const vk::Buffer* buf = u.stream[s];
        // Whole texels only, or (texelOnly) the data rounded up to whole texels: the uploads leave
        // room for that (imports: the caller's pages), and the kernel masks what lies past the data.
        std::uint64_t e = streams[s].elemBytes, bytes = kd.texelOnly ? ceil16(count * e) : count * e / 16 * 16;
        if (!buf || bytes == 0) views.push_back(u.dummy->view);
        else views.push_back(b.texelView(*buf, u.base[s] + first * e, bytes));
    }
    for (std::size_t s = 0; s < streams.size(); ++s) {
        const vk::Buffer* buf = u.stream[s];
        std::uint64_t e = streams[s].elemBytes;
        if (!buf || count == 0 || kd.texelOnly) ranges.push_back({u.dummy, 0, 16});
        else ranges.push_back({buf, u.base[s] + first * e, count * e});
    }
    ranges.push_back(offsets);
    ranges.push_back(params);
    ranges.push_back(out);
    b.dispatch(k, ranges, &push, sizeof push, groupsX, views);
}

}  // namespace

void one(Context::Impl& c, Buffers& ws, const Kernel& kd, std::span<const Stream> streams, std::size_t n,
         const float p0[4], const float p1[4], std::span<const float> params, const Sink& sink) {
    if (n == 0) return;
    Limits L = limitsFor(c, kd);
    std::vector<std::uint32_t> elems;
    std::uint64_t maxElem = 1, perItem = 0;
    for (const Stream& s : streams)
        if (s.data) {
            elems.push_back(s.elemBytes);
            maxElem = std::max<std::uint64_t>(maxElem, s.elemBytes);
            perItem += s.elemBytes;
        }
    L.plan.maxBatchBytes = std::min(L.plan.maxBatchBytes, L.texelBytes / maxElem * perItem);
    const std::uint32_t perInv = kd.itemsPerInvocation;
    L.plan.itemMultiple = perInv;  // results independent of the chunking (where chunks hold >= perInv items)
    vk::Kernel& k = pipeline(c, kd, false);
    const std::uint64_t align = std::max<std::uint64_t>(1, L.plan.offsetAlignment);
    const std::uint64_t pf = kd.partialFloats;
    std::size_t next = 0;
    for (const vk::BatchPlan& bp : vk::planChunks(n, elems, kd.workgroupSize * perInv, L.plan)) {
        vk::Batch b(c);
        Io io(c, b, ws);
        Uploads u = uploadStreams(io, streams, bp.first, bp.count, align);
        vk::Range prm{u.dummy, 0, 16};
        if (!params.empty()) prm = {&io.in(params.data(), params.size_bytes(), false, false), 0, params.size_bytes()};
        std::vector<std::uint64_t> slots, outOff;
        std::uint64_t outBytes = 0;
        for (const vk::Chunk& ch : bp.chunks) {
            slots.push_back((ch.count + perInv - 1) / perInv);
            outOff.push_back(outBytes);
            outBytes = alignUp(outBytes + slots.back() * pf * 4, align);
        }
        const vk::Buffer& out = io.out(outBytes);
        for (std::size_t i = 0; i < bp.chunks.size(); ++i) {
            const vk::Chunk& ch = bp.chunks[i];
            Push push;
            push.n = std::uint32_t(ch.count);
            std::copy(p0, p0 + 4, push.p0);
            std::copy(p1, p1 + 4, push.p1);
            std::uint32_t groupsX = std::uint32_t((slots[i] + kd.workgroupSize - 1) / kd.workgroupSize);
            record(b, k, kd, streams, u, ch.first - bp.first, ch.count, {u.dummy, 0, 16}, prm, {&out, outOff[i], slots[i] * pf * 4},
                   push, groupsX);
        }
        io.finish();
        for (std::size_t i = 0; i < bp.chunks.size(); ++i) {
            sink(next, slots[i], io.result() + outOff[i] / 4);
            next += slots[i];
        }
    }
}

void groups(Context::Impl& c, Buffers& ws, const Kernel& kd, std::span<const Stream> streams,
            std::span<const std::uint32_t> offsets, std::vector<std::size_t>& big, std::span<const float> params,
            const Sink& sink) {
    const std::size_t G = offsets.size() - 1;
    if (G == 0) return;
    const std::uint64_t pf = kd.partialFloats;
    Limits L = limitsFor(c, kd);
    const std::uint64_t align = std::max<std::uint64_t>(1, L.plan.offsetAlignment);
    // perItem: the device memory an item takes in a batch. Streams the device reads in place
    // (host import, see Io::caller) take none, so on such devices the budget bounds only the
    // offsets and partials: 10^5 groups of up to 1000 points in one batch and one dispatch.
    std::uint64_t maxElem = 1, perItem = 0, granule = 1;
    for (const Stream& s : streams)
        if (s.data) {
            maxElem = std::max<std::uint64_t>(maxElem, s.elemBytes);
            if (!c.importable(s.data, align)) perItem += s.elemBytes;
            granule = std::lcm(granule, align / std::gcd<std::uint64_t>(align, s.elemBytes));
        }
    // Device memory per group: its offset, parameters and partial (+ alignment slack per chunk).
    const std::uint64_t prmF = params.empty() ? 0 : kd.paramFloats;
    const std::uint64_t perGroup = 4 + pf * 4 + prmF * 4, perChunk = 6 * align + 64;
    const std::uint64_t batchBytes = L.plan.maxBatchBytes;
    std::uint64_t capItems = std::min(L.plan.maxBindingBytes, L.texelBytes) / maxElem;
    if (batchBytes <= perGroup + perChunk + 64) capItems = 0;
    else if (perItem) capItems = std::min(capItems, (batchBytes - perGroup - perChunk - 64) / perItem);
    capItems -= capItems % granule;
    if (capItems == 0)
        throw InvalidArgument("quatvk: device limits too small for one group of " + std::to_string(granule) + " items (binding " +
                              std::to_string(L.plan.maxBindingBytes) + " bytes, batch " + std::to_string(batchBytes) + " bytes)");
    const std::uint64_t maxGroupsChunk = std::uint64_t(L.plan.maxGroupsX) * kd.workgroupSize;
    auto down = [granule](std::uint64_t i) { return i - i % granule; };
    auto isBig = [&](std::size_t g) {
        return offsets[g + 1] - down(offsets[g]) > capItems || (kd.maxGroupItems && offsets[g + 1] - offsets[g] > kd.maxGroupItems);
    };
    vk::Kernel& k = pipeline(c, kd, true);

    struct ChunkG {
        std::size_t g0, g1;  // groups [g0, g1)
        std::uint64_t p0;    // first item (aligned down)
    };
    std::vector<ChunkG> chunks;
    std::vector<std::uint64_t> offAt, outAt, prmAt;
    std::size_t g = 0;
    while (g < G) {
        if (isBig(g)) {
            big.push_back(g++);
            continue;
        }
        // One batch: consecutive chunks of consecutive groups within the memory budget.
        const std::size_t gB = g;
        const std::uint64_t pB = down(offsets[g]);
        chunks.clear();
        while (g < G && !isBig(g)) {
            const std::size_t gs = g;
            const std::uint64_t p0 = down(offsets[g]);
            while (g < G && !isBig(g)) {
                std::uint64_t pe = offsets[g + 1];
                if (pe - p0 > capItems || g + 1 - gs > maxGroupsChunk) break;
                std::uint64_t bytes = (pe - pB) * perItem + (g + 1 - gB) * perGroup + (chunks.size() + 1) * perChunk;
                if (bytes > batchBytes) break;
                ++g;
            }
            if (g == gs) break;  // the batch is full
            chunks.push_back({gs, g, p0});
        }
        const std::uint64_t pE = offsets[g];
        vk::Batch b(c);
        Io io(c, b, ws);
        Uploads u = uploadStreams(io, streams, pB, pE - pB, align);
        // Offsets and parameters of every chunk, and its partials, each region aligned for its binding.
        auto& offHost = ws.offsets;
        auto& prmHost = ws.params;
        offHost.clear();
        prmHost.clear();
        offAt.clear();
        outAt.clear();
        prmAt.clear();
        std::uint64_t outBytes = 0;
        for (const ChunkG& ch : chunks) {
            offHost.resize(alignUp(offHost.size() * 4, align) / 4);
            offAt.push_back(offHost.size() * 4);
            offHost.insert(offHost.end(), offsets.begin() + std::ptrdiff_t(ch.g0), offsets.begin() + std::ptrdiff_t(ch.g1 + 1));
            outAt.push_back(outBytes);
            outBytes = alignUp(outBytes + (ch.g1 - ch.g0) * pf * 4, align);
            if (prmF) {
                prmHost.resize(alignUp(prmHost.size() * 4, align) / 4);
                prmAt.push_back(prmHost.size() * 4);
                prmHost.insert(prmHost.end(), params.begin() + std::ptrdiff_t(ch.g0 * prmF), params.begin() + std::ptrdiff_t(ch.g1 * prmF));
            }
        }
        const vk::Buffer& offBuf = io.in(offHost.data(), offHost.size() * 4, false, false);
        const vk::Buffer* prmBuf = prmF ? &io.in(prmHost.data(), prmHost.size() * 4, false, false) : nullptr;
        const vk::Buffer& out = io.out(outBytes);
        for (std::size_t i = 0; i < chunks.size(); ++i) {
            const ChunkG& ch = chunks[i];
            std::uint64_t items = offsets[ch.g1] - ch.p0;
            Push push;
            push.n = std::uint32_t(items);
            push.groups = std::uint32_t(ch.g1 - ch.g0);
            push.base = std::uint32_t(ch.p0);
            std::uint32_t groupsX = std::uint32_t((push.groups + kd.workgroupSize - 1) / kd.workgroupSize);
            vk::Range prm{u.dummy, 0, 16};
            if (prmBuf && ch.g1 > ch.g0) prm = {prmBuf, prmAt[i], (ch.g1 - ch.g0) * prmF * 4};
            record(b, k, kd, streams, u, ch.p0 - pB, items, {&offBuf, offAt[i], (ch.g1 - ch.g0 + 1) * 4}, prm,
                   {&out, outAt[i], (ch.g1 - ch.g0) * pf * 4}, push, groupsX);
        }
        io.finish();
        for (std::size_t i = 0; i < chunks.size(); ++i) sink(chunks[i].g0, chunks[i].g1 - chunks[i].g0, io.result() + outAt[i] / 4);
    }
}

double WeightScale::factor(std::size_t g) const { return exp.empty() ? 1.0 : std::ldexp(1.0, exp[g]); }

namespace {
template <class Off> WeightScale scaleWeightsOf(const float* w, std::span<const Off> offsets) {
    WeightScale r;
    r.data = w;
    if (!w || offsets.size() < 2) return r;
    const std::size_t G = offsets.size() - 1;
    std::vector<int> e(G, 0);
    bool any = false;
    for (std::size_t g = 0; g < G; ++g) {
        float mx = 0, mn = std::numeric_limits<float>::infinity();
        bool finite = true;
        for (std::size_t i = offsets[g]; i < offsets[g + 1]; ++i) {
            const float a = std::fabs(w[i]);
            finite = finite && std::isfinite(a);
            mx = std::max(mx, a);
            if (a > 0) mn = std::min(mn, a);
        }
        // Non-finite weights are left as they are (the problem is flagged either way).
        if (!finite || !(mx > 0)) continue;
        if (mx > 0x1p20f || mx < 0x1p-20f || mn < 0x1p-100f) {
            e[g] = std::ilogb(mx) + 1;
            any = any || e[g] != 0;
        }
    }
    if (!any) return r;
    r.copy.resize(offsets[G]);
    for (std::size_t g = 0; g < G; ++g)
        for (std::size_t i = offsets[g]; i < offsets[g + 1]; ++i) r.copy[i] = float(std::ldexp(double(w[i]), -e[g]));
    r.exp = std::move(e);
    r.data = r.copy.data();
    return r;
}
}  // namespace

WeightScale scaleWeights(const float* w, std::span<const std::uint32_t> offsets) { return scaleWeightsOf(w, offsets); }
WeightScale scaleWeights(const float* w, std::size_t n) {
    const std::uint64_t whole[2] = {0, n};
    return scaleWeightsOf(w, std::span<const std::uint64_t>(whole));
}

void unscale(AlignResult& r, double f) {
    if (f == 1.0) return;
    r.weight *= f;
    for (double& e : r.eigenvalues) e *= f;
}

void unscale(MeanResult& r, double f) {
    if (f == 1.0) return;
    r.weight *= f;
    for (double& e : r.eigenvalues) e *= f;
}

std::size_t Buffers::bytes() const {
    std::size_t n = 0;
    for (const auto& s : slots) n += s.buffer ? std::size_t(s.buffer->size) : 0;
    return n;
}

}  // namespace quatvk::reduce

namespace quatvk::gpu {

AlignWorkspace::AlignWorkspace(Context& ctx) : impl_(std::make_unique<Impl>()) { impl_->ctx = &ctx; }
AlignWorkspace::~AlignWorkspace() {
    // The buffers go back to the Context (paged in already): the next call, one-shot or not, reuses them.
    if (impl_)
        for (auto& slot : impl_->buffers.slots) impl_->ctx->impl().recycleBuffer(std::move(slot.buffer));
}
AlignWorkspace::AlignWorkspace(AlignWorkspace&&) noexcept = default;
AlignWorkspace& AlignWorkspace::operator=(AlignWorkspace&&) noexcept = default;
std::size_t AlignWorkspace::bytes() const { return impl_->buffers.bytes(); }

}  // namespace quatvk::gpu
