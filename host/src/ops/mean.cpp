// GPU mean of rotations (align.hpp): M = sum w q q^T on the device (shaders/mean.comp via
// ops/reduce.cpp), combined in double; principal eigenvector on the host.
#include <cmath>

#include "common/checks.hpp"
#include "common/parallel.hpp"
#include "ops/reduce.hpp"
#include "quatvk/align.hpp"
#include "solve/finish.hpp"

namespace quatvk::gpu {
namespace {

constexpr std::uint64_t kMeanGroupMaxItems = 4096;

ops::ReduceKernel meanKernel(bool weighted) {
    ops::ReduceKernel k;
    k.shader = vk::ShaderId::mean;
    k.streams = 2;
    k.partialFloats = solve::kMeanPartialFloats;
    k.weighted = weighted;
    // One invocation sums a whole group in float32 (blocks of 64 merged): fine up to a few thousand
    // rotations; larger groups are reduced as single problems (1024 per partial, partials in double).
    k.maxGroupItems = kMeanGroupMaxItems;
    return k;
}

solve::MeanSums sumsOne(Context::Impl& c, ops::ReduceBuffers& ws, const Quat* q, const float* w, std::size_t n) {
    solve::MeanSums s;
    if (n == 0) return s;
    const float unused[4] = {0, 0, 0, 0};
    const ops::ReduceStream streams[2] = {{q, 16}, {w, 4}};
    ops::reduceOne(c, ws, meanKernel(w != nullptr), streams, n, unused, unused, {},
                   [&](std::size_t, std::size_t count, const float* part) {
                       for (std::size_t i = 0; i < count; ++i) s.addPartial(part + i * solve::kMeanPartialFloats);
                   });
    return s;
}

}  // namespace

MeanResult AlignWorkspace::mean(std::span<const Quat> q, std::span<const float> weights) {
    if (!weights.empty()) detail::checkSize("mean", "weights", weights.size(), q.size());
    auto& c = impl_->ctx();
    auto& ws = impl_->buffers;
    ws.beginCall();
    c.beginCall();
    const ops::WeightScale wsc = ops::scaleWeights(weights.empty() ? nullptr : weights.data(), q.size());
    MeanResult r = solve::finishMean(sumsOne(c, ws, q.data(), wsc.data, q.size()), q.size(), true);
    ops::unscale(r, wsc.factor(0));
    return r;
}

void AlignWorkspace::meanGroups(std::span<const Quat> q, std::span<const std::uint32_t> offsets,
                                std::span<MeanResult> out, std::span<const float> weights) {
    if (!weights.empty()) detail::checkSize("meanGroups", "weights", weights.size(), q.size());
    detail::checkOffsets("quatvk::meanGroups", offsets, q.size(), out.size());
    auto& c = impl_->ctx();
    auto& ws = impl_->buffers;
    ws.beginCall();
    c.beginCall();
    const ops::WeightScale wsc = ops::scaleWeights(weights.empty() ? nullptr : weights.data(), offsets);
    const float* w = wsc.data;
    const ops::ReduceStream streams[2] = {{q.data(), 16}, {w, 4}};
    std::vector<std::size_t> big;
    ops::reduceGroups(c, ws, meanKernel(w != nullptr), streams, offsets, big, {},
                      [&](std::size_t first, std::size_t count, const float* part) {
                          detail::parallelFor(count, 4096, [&](std::size_t i0, std::size_t i1) {
                              // Four groups at a time in vector lanes.
                              solve::finishMeanGroups(part + i0 * solve::kMeanPartialFloats,
                                                      offsets.data() + first + i0, i1 - i0, out.data() + first + i0);
                          });
                      });
    for (std::size_t g : big) {  // groups too large for one chunk: reduced as single problems
        std::size_t b = offsets[g], n = offsets[g + 1] - b;
        out[g] = solve::finishMean(sumsOne(c, ws, q.data() + b, w ? w + b : nullptr, n), n, true);
    }
    if (!wsc.exp.empty())
        for (std::size_t g = 0; g + 1 < offsets.size(); ++g) ops::unscale(out[g], wsc.factor(g));
}

MeanResult mean(Context& ctx, std::span<const Quat> q, std::span<const float> weights) {
    AlignWorkspace ws(ctx);
    return ws.mean(q, weights);
}

void meanGroups(Context& ctx, std::span<const Quat> q, std::span<const std::uint32_t> offsets,
                std::span<MeanResult> out, std::span<const float> weights) {
    AlignWorkspace ws(ctx);
    ws.meanGroups(q, offsets, out, weights);
}

}  // namespace quatvk::gpu
