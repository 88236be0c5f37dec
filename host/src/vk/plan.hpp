// Chunk planning, a pure function: splits n items into batches (one submit each, within a memory
// budget) and chunks (one dispatch each, within the binding range and the group-count limit,
// with every binding offset aligned).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace quatvk::vk {

struct PlanLimits {
    std::uint64_t maxBindingBytes = 1ull << 27;   ///< maxStorageBufferRange (or a test cap)
    std::uint32_t maxGroupsX = 65535;            ///< maxComputeWorkGroupCount[0]
    std::uint64_t maxBatchBytes = 1ull << 28;     ///< device memory one submit may use
    std::uint64_t offsetAlignment = 256;          ///< minStorageBufferOffsetAlignment (and texel)
    /// Chunks and batches are cut at multiples of this many items wherever the limits hold that
    /// many (reductions: the items of one partial, so that partial sums, and with them results,
    /// do not depend on where chunks end).
    std::uint64_t itemMultiple = 1;
};

struct Chunk {
    std::size_t first = 0, count = 0;
};

struct BatchPlan {
    std::size_t first = 0, count = 0;
    std::vector<Chunk> chunks;  ///< absolute item indices
};

/// `elemBytes`: bytes per item of each per-item stream (broadcast streams excluded).
/// `itemsPerGroup`: items one workgroup handles. Throws InvalidArgument if even one aligned
/// granule of items does not fit the limits.
std::vector<BatchPlan> planChunks(std::size_t n, std::span<const std::uint32_t> elemBytes,
                                  std::uint32_t itemsPerGroup, const PlanLimits& limits);

}  // namespace quatvk::vk
