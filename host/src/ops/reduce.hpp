// The reduction runner shared by the Horn and mean kernels (shaders/align.comp, mean.comp):
// streams of tightly packed items read through RGBA32F texel views only (the last partial block
// is masked), partial sums written per invocation, combined by the caller in double in index
// order. Internal.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <vector>

#include "quatvk/align.hpp"
#include "vk/vk.hpp"

namespace quatvk::ops {

/// What a workspace keeps from call to call: the device buffers (vk::Slots: reused across batches
/// and calls, and a second pass over the same data in one call copies nothing) and host scratch
/// (fresh host memory faults in just as slowly as fresh device memory).
struct ReduceBuffers {
    explicit ReduceBuffers(Context::Impl& ctx) : slots(ctx) {}
    vk::Slots slots;
    std::vector<std::uint32_t> offsets;
    std::vector<float> params, fit;
    void beginCall() { slots.beginCall(); }
    std::size_t bytes() const { return slots.bytes(); }
};

/// One input stream; data == nullptr: absent (a dummy is bound; e.g. no weights).
struct ReduceStream {
    const void* data = nullptr;
    std::uint32_t elemBytes = 0;
};

/// A reduction kernel whose bindings are: texel views of the S streams (0 .. S-1), the same
/// streams as storage buffers (S .. 2S-1), the group offsets (2S), per-group parameters (2S+1),
/// the partials (2S+2); spec constants GROUPS, WEIGHTED, BLOCKS (= itemsPerInvocation / 4),
/// INNER, PASS.
struct ReduceKernel {
    vk::ShaderId shader;
    std::uint32_t streams = 0;
    std::uint32_t partialFloats = 0;
    bool weighted = false;
    std::uint32_t itemsPerInvocation = 1024;  ///< one-problem mode, a multiple of 4
    std::uint32_t inner = 16;                 ///< blocks per local sum
    std::uint32_t workgroupSize = 64;
    std::uint32_t pass = 0;         ///< kernel-specific (align: 0 sums, 1 residuals)
    std::uint32_t paramFloats = 0;  ///< parameters per group (one set in one-problem mode)
    /// The kernel reads its streams only through the texel views (which then cover the data
    /// rounded up to whole texels): chunks are cut by maxTexelBufferElements alone, not by
    /// maxStorageBufferRange, and the storage-buffer bindings of the streams get a dummy.
    bool texelOnly = false;
    /// reduceGroups(): groups with more items than this (0: no limit) go to `big` (reduced by
    /// reduceOne(), many partials combined in double) instead of one invocation's float sums, whose rounding
    /// grows with the group (a single mean group of 1M rotations was 2.6e-3 rad off).
    std::uint64_t maxGroupItems = 0;
};

/// Push constants of the reduction kernels.
struct ReducePush {
    std::uint32_t n = 0, groups = 0, base = 0, pad = 0;
    float p0[4] = {0, 0, 0, 0}, p1[4] = {0, 0, 0, 0};
};

/// Receives the partials of one chunk, right after its batch finished: `count` partials of
/// kernel.partialFloats floats at `partials` (valid during the call only), numbered from `first`
/// (reduceOne(): partial index, in order; reduceGroups(): group index). Chunks arrive in order.
using ReduceSink = std::function<void(std::size_t first, std::size_t count, const float* partials)>;

/// One problem of n items (streams[s] holds n items each). p0, p1: the push-constant parameters;
/// params: kernel.paramFloats floats (or empty).
void reduceOne(Context::Impl& ctx, ReduceBuffers& ws, const ReduceKernel& kernel, std::span<const ReduceStream> streams,
               std::size_t n, const float p0[4], const float p1[4], std::span<const float> params,
               const ReduceSink& sink);

/// CSR groups over the streams (offsets: groups + 1 entries, checked by the caller): one partial
/// per group. A group with more items than one chunk can hold (one binding, one batch) is not
/// reduced (the sink never sees it) but listed in `big`, in order, for the caller to reduce with
/// reduceOne(). params: kernel.paramFloats floats per group (or empty).
void reduceGroups(Context::Impl& ctx, ReduceBuffers& ws, const ReduceKernel& kernel,
                  std::span<const ReduceStream> streams, std::span<const std::uint32_t> offsets,
                  std::vector<std::size_t>& big, std::span<const float> params, const ReduceSink& sink);

/// Weights prepared for the device's float32 sums: where a problem's (group's)
/// largest |w| lies outside [2^-20, 2^20], or it has a non-zero weight below 2^-100 (subnormal
/// weights such as 1e-45 are flushed to zero by devices), its weights are multiplied by 2^-e
/// (exact) so that the largest lies in [0.5, 1). Results mean the same: rotation, translation,
/// scale and rmsd do not depend on a common factor of the weights; weight and eigenvalues are
/// scaled back (unscale). Only then is a copy made; otherwise `data` is the caller's pointer.
struct WeightScale {
    std::vector<float> copy;
    std::vector<int> exp;  ///< per problem (empty: none scaled)
    const float* data = nullptr;
    double factor(std::size_t g) const;
};
/// offsets: CSR of the problems ({0, n} for one problem). w == nullptr: no weights.
WeightScale scaleWeights(const float* w, std::span<const std::uint32_t> offsets);
WeightScale scaleWeights(const float* w, std::size_t n);  ///< one problem of n items
void unscale(AlignResult& r, double factor);
void unscale(MeanResult& r, double factor);

}  // namespace quatvk::ops

namespace quatvk::gpu {

/// Holds the Context::Impl (through its buffers), which a move of the Context does not change.
struct AlignWorkspace::Impl {
    explicit Impl(Context::Impl& c) : buffers(c) {}
    ops::ReduceBuffers buffers;
    Context::Impl& ctx() { return buffers.slots.owner(); }
};

}  // namespace quatvk::gpu
