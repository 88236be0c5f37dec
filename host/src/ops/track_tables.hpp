// The host-side tables of the tracks kernel (shaders/slerp_tracks.comp), pure functions of the
// tracks and queries: the track table with its bucket tables, the rebased query offsets, the first
// track of each workgroup, and the (hi, lo) double-float key and query times.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "quatvk/tracks.hpp"
#include "vk/plan.hpp"

namespace quatvk::ops {

/// x as a double-float pair: hi = float(x), lo = float(x - hi).
inline void splitTime(double x, float* dst) {
    const float hi = float(x);
    dst[0] = hi;
    dst[1] = float(x - double(hi));
}

/// Bit 31 of a track's key count in the kernel's track table: its keys are evenly spaced, so the
/// kernel tries a guess before its binary search (shaders/slerp_tracks.comp, EVEN 1).
constexpr std::uint32_t kEvenKeys = 0x80000000u;
/// Bit 30: the track has a bucket table (the kernel's EVEN 2).
constexpr std::uint32_t kBucketKeys = 0x40000000u;

/// Whether every key of a track of n >= 3 keys lies within one place of where an even spacing of
/// its time span puts it: then the kernel's guess is within its two steps of the answer for every
/// query time.
bool evenlySpaced(const double* t, std::size_t n);

/// The bucket of a rebased time whose high float is hi, as the kernel computes it: s is a power of
/// two, so the product is exact (float on both sides), and the function is monotone in the
/// (hi, lo) pair order.
inline std::uint32_t bucketOf(float hi, float last, float s) { return std::uint32_t(std::clamp(hi, 0.0f, last) * s); }

/// A track's bucket table, appended to `dst`: start[b] (b = 0 .. nb) = the first key (of the
/// track) whose bucket is >= b, start[nb] = n, with nb = bucket(last key) + 1 buckets of equal
/// width over the track's span (between one and two per key; the choice is measured in
/// docs/guide/tracks.md, "Uneven keys"). The kernel looks up the bucket of a query
/// and searches only between start[b] - 1 and start[b + 1] (shaders/slerp_tracks.comp). Returns
/// the scale s (0: no table, the track is searched in full). hi: the keys' high floats, rebased.
/// The kernel builds these tables itself (shaders/slerp_tracks.comp, mode 2) from the key times it
/// reads; this is the host's statement of the same table (the tests compare them).
float bucketTable(const float* hiOf, std::size_t hiStride, std::size_t n, std::vector<std::uint32_t>& dst);

/// The scale s of a track of n keys whose last rebased high float is `last` (0: no table), and
/// nb, its bucket count (the table has nb + 1 entries): what bucketTable uses.
float bucketScale(float last, std::size_t n, std::uint32_t& nb);

/// Host-side tables of one chunk: offsets rebased to the chunk, the first track of each
/// workgroup's queries, the track table (its bucket tables placed, and built by the kernel: mode 2
/// of shaders/slerp_tracks.comp, before the samples). The key and query times, (hi, lo)
/// pairs rebased on their track's first key time (in double) and padded to whole texels, are
/// written straight into the device buffers by writeKeyTimes / writeQueryTimes.
struct PreparedChunk {
    std::vector<std::uint32_t> koff, qoff, groupTracks;
    /// Per track: first key, key count | flags, bucket table offset (in words of the device's
    /// track table), scale. The device's table has trackWords words: these, then the bucket tables.
    std::vector<std::uint32_t> trackData;
    std::size_t trackWords = 0;
    std::size_t keyTimeFloats = 0, queryTimeFloats = 0;
    std::size_t evenQueries = 0;  ///< queries on tracks with evenly spaced keys
    std::uint64_t bytes = 0;      ///< device memory the chunk needs
};

/// Per track, 1 where the host samples it (hostTracks); null or empty: none.
using HostTracks = const std::vector<char>*;
inline bool onHost(HostTracks host, std::size_t j) { return host && !host->empty() && (*host)[j]; }

/// A track the host samples gets stand-in key times 0, 1, 2, ... (its own need not fit float32).
void writeKeyTimes(const KeyframeTracks& tracks, const vk::TrackChunk& c, float* dst, std::size_t floats,
                   HostTracks host);

/// The query times, track by track, on several threads where the chunk has many queries (each
/// query is written by one thread: the bytes do not depend on the thread count).
/// Where every time outside the range gives an end key (endKeys: clamp, extend with step; and a
/// one-key track), an infinite time is sent as one second outside the range: the kernel then gives
/// the end key, as the CPU reference does (inf - base split into hi and lo was NaN: refused).
/// The queries of a track the host samples are sent at its first (stand-in) key time.
void writeQueryTimes(const KeyframeTracks& tracks, const PreparedChunk& p, std::span<const double> qt,
                     const vk::TrackChunk& c, float* dst, bool endKeys, HostTracks host);

/// The track table of chunk c with its bucket tables filled in as the kernel builds them (for tests).
std::vector<std::uint32_t> withBucketTables(const KeyframeTracks& tracks, const vk::TrackChunk& c,
                                            const PreparedChunk& p);

/// The bucket tables of chunk c written by the host (two threads on large chunks) into dst, the
/// device's track table (trackWords words; the places and scales of p.trackData), as the kernel's
/// mode 2 builds them (Context::Impl::Tuning::trackTablesOnDevice off).
void writeBucketTables(const KeyframeTracks& tracks, const vk::TrackChunk& c, const PreparedChunk& p,
                       std::uint32_t* dst);

/// The tables of chunk c: keyBytes, the device bytes per key (keys and tangents); trackGuess: the
/// evenly-spaced guess and the bucket tables (Context::Impl::trackGuess), never for tracks in `host`.
PreparedChunk prepareChunk(const KeyframeTracks& tracks, std::span<const std::uint32_t> qoff, const vk::TrackChunk& c,
                           std::uint64_t keyBytes, bool trackGuess, HostTracks host);

}  // namespace quatvk::ops
