// The reduction runner (see reduce.hpp).
#include "ops/reduce.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <string>

namespace quatvk::ops {
namespace {

vk::Kernel& pipeline(Context::Impl& c, const ReduceKernel& k, bool groups) {
    if (vk::layoutOf(k.shader).size() != 2 * k.streams + 3)
        throw Error("quatvk internal: the reduction's stream count does not match its shader's layout");
    return c.kernel(k.shader, k.workgroupSize,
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

Limits limitsFor(const Context::Impl& c, const ReduceKernel& k) {
    return {vk::limits(c, k.texelOnly ? vk::Binding::texelOnly : vk::Binding::texel), vk::texelViewBytes(c)};
}

std::uint64_t ceil16(std::uint64_t v) { return (v + 15) / 16 * 16; }

/// The per-batch device buffers of the streams (the batch's first item at byte `base` of each)
/// and the dummy bound in place of absent ones.
struct Uploads {
    std::vector<const vk::Buffer*> stream;
    std::vector<VkDeviceSize> base;
    const vk::Buffer* dummy = nullptr;  // 16 zero bytes with a texel view
};

/// `align`: the binding offset alignment the chunks of the batch are planned for.
Uploads uploadStreams(vk::Io& io, std::span<const ReduceStream> streams, std::size_t first, std::size_t count,
                      std::uint64_t align) {
    static const float zeros[4] = {0, 0, 0, 0};
    Uploads u;
    u.dummy = &io.in(zeros, sizeof zeros, true, true);
    for (const ReduceStream& s : streams) {
        if (!s.data) {
            u.stream.push_back(nullptr);
            u.base.push_back(0);
        } else {
            vk::Io::Input in =
                io.caller(static_cast<const char*>(s.data) + first * s.elemBytes, count * s.elemBytes, true, align);
            u.stream.push_back(in.buffer);
            u.base.push_back(in.offset);
        }
    }
    return u;
}

/// Records one dispatch over items [first, first + count) of the batch's uploads (item offsets
/// relative to the batch), with the given offsets, parameters and partials ranges.
void record(vk::Batch& b, vk::Kernel& k, const ReduceKernel& kd, std::span<const ReduceStream> streams,
            const Uploads& u, std::size_t first, std::size_t count, vk::Range offsets, vk::Range params, vk::Range out,
            const ReducePush& push, std::uint32_t groupsX) {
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

void reduceOne(Context::Impl& c, ReduceBuffers& ws, const ReduceKernel& kd, std::span<const ReduceStream> streams,
               std::size_t n, const float p0[4], const float p1[4], std::span<const float> params,
               const ReduceSink& sink) {
    if (n == 0) return;
    Limits L = limitsFor(c, kd);
    std::vector<std::uint32_t> elems;
    std::uint64_t maxElem = 1, perItem = 0;
    for (const ReduceStream& s : streams)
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
        vk::Batch b(c, &ws.slots);
        vk::Io& io = b.io();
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
            ReducePush push;
            push.n = std::uint32_t(ch.count);
            std::copy(p0, p0 + 4, push.p0);
            std::copy(p1, p1 + 4, push.p1);
            std::uint32_t groupsX = std::uint32_t((slots[i] + kd.workgroupSize - 1) / kd.workgroupSize);
            record(b, k, kd, streams, u, ch.first - bp.first, ch.count, {u.dummy, 0, 16}, prm,
                   {&out, outOff[i], slots[i] * pf * 4}, push, groupsX);
        }
        b.finish();
        const float* result = static_cast<const float*>(io.result(out));
        for (std::size_t i = 0; i < bp.chunks.size(); ++i) {
            sink(next, slots[i], result + outOff[i] / 4);
            next += slots[i];
        }
    }
}

void reduceGroups(Context::Impl& c, ReduceBuffers& ws, const ReduceKernel& kd, std::span<const ReduceStream> streams,
                  std::span<const std::uint32_t> offsets, std::vector<std::size_t>& big, std::span<const float> params,
                  const ReduceSink& sink) {
    const std::size_t G = offsets.size() - 1;
    if (G == 0) return;
    const std::uint64_t pf = kd.partialFloats;
    Limits L = limitsFor(c, kd);
    const std::uint64_t align = std::max<std::uint64_t>(1, L.plan.offsetAlignment);
    // itemBytes: the device memory an item takes in a batch. Streams the device reads in place
    // (host import, see vk::Io::caller) take none, so on such devices the budget bounds only the
    // offsets and partials: 10^5 groups of up to 1000 points in one batch and one dispatch.
    vk::GroupCosts costs;
    for (const ReduceStream& s : streams)
        if (s.data) {
            costs.maxElemBytes = std::max<std::uint64_t>(costs.maxElemBytes, s.elemBytes);
            if (!c.importable(s.data, align)) costs.itemBytes += s.elemBytes;
            costs.granule = std::lcm(costs.granule, align / std::gcd<std::uint64_t>(align, s.elemBytes));
        }
    // Device memory per group: its offset, parameters and partial (+ alignment slack per chunk).
    const std::uint64_t prmF = params.empty() ? 0 : kd.paramFloats;
    costs.groupBytes = 4 + pf * 4 + prmF * 4;
    costs.chunkBytes = 6 * align + 64;
    costs.groupsPerChunk = std::uint64_t(L.plan.maxGroupsX) * kd.workgroupSize;
    costs.maxGroupItems = kd.maxGroupItems;
    const vk::GroupPlan plan =
        vk::planGroups(offsets, std::min(L.plan.maxBindingBytes, L.texelBytes), L.plan.maxBatchBytes, costs);
    big.insert(big.end(), plan.big.begin(), plan.big.end());
    vk::Kernel& k = pipeline(c, kd, true);

    std::vector<std::uint64_t> offAt, outAt, prmAt;
    for (const vk::GroupBatch& batch : plan.batches) {
        const std::vector<vk::GroupChunk>& chunks = batch.chunks;
        const std::uint64_t pB = batch.first, pE = batch.end;
        vk::Batch b(c, &ws.slots);
        vk::Io& io = b.io();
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
        for (const vk::GroupChunk& ch : chunks) {
            offHost.resize(alignUp(offHost.size() * 4, align) / 4);
            offAt.push_back(offHost.size() * 4);
            offHost.insert(offHost.end(), offsets.begin() + std::ptrdiff_t(ch.g0),
                           offsets.begin() + std::ptrdiff_t(ch.g1 + 1));
            outAt.push_back(outBytes);
            outBytes = alignUp(outBytes + (ch.g1 - ch.g0) * pf * 4, align);
            if (prmF) {
                prmHost.resize(alignUp(prmHost.size() * 4, align) / 4);
                prmAt.push_back(prmHost.size() * 4);
                prmHost.insert(prmHost.end(), params.begin() + std::ptrdiff_t(ch.g0 * prmF),
                               params.begin() + std::ptrdiff_t(ch.g1 * prmF));
            }
        }
        const vk::Buffer& offBuf = io.in(offHost.data(), offHost.size() * 4, false, false);
        const vk::Buffer* prmBuf = prmF ? &io.in(prmHost.data(), prmHost.size() * 4, false, false) : nullptr;
        const vk::Buffer& out = io.out(outBytes);
        for (std::size_t i = 0; i < chunks.size(); ++i) {
            const vk::GroupChunk& ch = chunks[i];
            std::uint64_t items = offsets[ch.g1] - ch.p0;
            ReducePush push;
            push.n = std::uint32_t(items);
            push.groups = std::uint32_t(ch.g1 - ch.g0);
            push.base = std::uint32_t(ch.p0);
            std::uint32_t groupsX = std::uint32_t((push.groups + kd.workgroupSize - 1) / kd.workgroupSize);
            vk::Range prm{u.dummy, 0, 16};
            if (prmBuf && ch.g1 > ch.g0) prm = {prmBuf, prmAt[i], (ch.g1 - ch.g0) * prmF * 4};
            record(b, k, kd, streams, u, ch.p0 - pB, items, {&offBuf, offAt[i], (ch.g1 - ch.g0 + 1) * 4}, prm,
                   {&out, outAt[i], (ch.g1 - ch.g0) * pf * 4}, push, groupsX);
        }
        b.finish();
        const float* result = static_cast<const float*>(io.result(out));
        for (std::size_t i = 0; i < chunks.size(); ++i)
            sink(chunks[i].g0, chunks[i].g1 - chunks[i].g0, result + outAt[i] / 4);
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

}  // namespace quatvk::ops

namespace quatvk::gpu {

AlignWorkspace::AlignWorkspace(Context& ctx) : impl_(std::make_unique<Impl>(detail::implOf(ctx))) {}
// The buffers go back to the Context (paged in already): the next call, one-shot or not, reuses them.
AlignWorkspace::~AlignWorkspace() = default;
AlignWorkspace::AlignWorkspace(AlignWorkspace&&) noexcept = default;
AlignWorkspace& AlignWorkspace::operator=(AlignWorkspace&&) noexcept = default;
std::size_t AlignWorkspace::bytes() const { return impl_->buffers.bytes(); }

}  // namespace quatvk::gpu
