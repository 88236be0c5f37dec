// The planners, pure functions with the device limits injected: planChunks splits n items into
// batches (one submit each, within a memory budget) and chunks (one dispatch each, within the
// binding range and the group-count limit, with every binding offset aligned); planTracks cuts
// keyframe tracks and their queries into dispatches; planGroups cuts CSR groups into chunks and
// batches (and lists the groups too large for one chunk).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace quatvk::vk {

struct PlanLimits {
    std::uint64_t maxBindingBytes = 1ull << 27;  ///< maxStorageBufferRange (or a test cap)
    std::uint32_t maxGroupsX = 65535;            ///< maxComputeWorkGroupCount[0]
    std::uint64_t maxBatchBytes = 1ull << 28;    ///< device memory one submit may use
    std::uint64_t offsetAlignment = 256;         ///< minStorageBufferOffsetAlignment (and texel)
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
std::vector<BatchPlan> planChunks(std::size_t n, std::span<const std::uint32_t> elemBytes, std::uint32_t itemsPerGroup,
                                  const PlanLimits& limits);

/// One dispatch of the tracks kernel: tracks [j0, j1), queries [g0, g1) (a track with more queries
/// than one dispatch takes is split over several chunks; tracks without queries are skipped).
struct TrackChunk {
    std::size_t j0 = 0, j1 = 0, g0 = 0, g1 = 0;
    bool operator==(const TrackChunk&) const = default;
};

/// keyOffsets, queryOffsets: CSR offsets of the keys and the queries of each track (T + 1 entries
/// each, checked by the caller). A chunk holds at most maxKeys keys and maxQueries queries; every
/// query is covered once, in order. Throws InvalidArgument naming the track (as `op`) if one
/// track has more keys than maxKeys.
std::vector<TrackChunk> planTracks(std::span<const std::uint32_t> keyOffsets,
                                   std::span<const std::uint32_t> queryOffsets, std::uint64_t maxKeys,
                                   std::uint64_t maxQueries, const char* op = "quatvk::sampleTracks");

/// The caps of planTracks for keys of `keyBytes` bytes (one binding each) and query chunks of
/// whole workgroups of `queriesPerGroup`, within `limits`; maxQueries a multiple of 4. Throws
/// InvalidArgument where not even 4 queries fit.
struct TrackCaps {
    std::uint64_t maxKeys, maxQueries;
};
TrackCaps trackCaps(const PlanLimits& limits, std::uint64_t keyBytes, std::uint64_t queriesPerGroup);

/// What a CSR group reduction needs per item, group and chunk (ops::reduceGroups).
struct GroupCosts {
    std::uint64_t maxElemBytes = 1;    ///< largest item of any stream (one binding per stream and chunk)
    std::uint64_t itemBytes = 0;       ///< batch memory per item (streams not read in place)
    std::uint64_t granule = 1;         ///< a chunk's items start at a multiple of this (aligned offsets)
    std::uint64_t groupBytes = 0;      ///< batch memory per group (offset, parameters, partial)
    std::uint64_t chunkBytes = 0;      ///< batch memory per chunk (alignment slack)
    std::uint64_t groupsPerChunk = 1;  ///< groups one dispatch takes (maxGroupsX * workgroup size)
    std::uint64_t maxGroupItems = 0;   ///< larger groups are `big` (0: no limit)
};

/// One dispatch: groups [g0, g1), reading items from p0 (offsets[g0] aligned down to the granule).
struct GroupChunk {
    std::size_t g0 = 0, g1 = 0;
    std::uint64_t p0 = 0;
};
/// One submit: consecutive chunks; items [first, end) of the streams (first = the first chunk's p0).
struct GroupBatch {
    std::uint64_t first = 0, end = 0;
    std::vector<GroupChunk> chunks;
};
struct GroupPlan {
    std::vector<GroupBatch> batches;
    std::vector<std::size_t> big;  ///< groups too large for one chunk (or above maxGroupItems), in order
    std::uint64_t capItems = 0;    ///< items one chunk may span
};

/// offsets: G + 1 CSR entries (checked by the caller). Every group is in exactly one chunk or in
/// `big`; a chunk spans at most capItems items (from p0) and groupsPerChunk groups; a batch's
/// memory (items from its first, groups, chunks) stays within maxBatchBytes. Throws
/// InvalidArgument where not even one granule of items fits.
GroupPlan planGroups(std::span<const std::uint32_t> offsets, std::uint64_t maxBindingBytes, std::uint64_t maxBatchBytes,
                     const GroupCosts& costs);

}  // namespace quatvk::vk
