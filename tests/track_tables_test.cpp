// The tracks kernel's host-side tables (ops/track_tables.hpp) on hand-made tracks: no device.
#include <catch2/catch.hpp>

#include <cstdint>
#include <cstring>
#include <vector>

#include "ops/track_tables.hpp"

using namespace quatvk;
using namespace quatvk::ops;

namespace {

float scaleOf(std::uint32_t word) {
    float s;
    std::memcpy(&s, &word, 4);
    return s;
}

/// Two tracks of 4 keys: track 0 at 0, 1, 2, 3 s (evenly spaced), track 1 at 10, 10.5, 11, 16 s
/// (not: key 2 lies 1.5 places from where an even spacing puts it); 3 queries on track 0, 2 on 1.
struct TwoTracks {
    std::vector<std::uint32_t> keyOffsets{0, 4, 8};
    std::vector<double> times{0, 1, 2, 3, 10, 10.5, 11, 16};
    std::vector<Quat> keys = std::vector<Quat>(8, Quat{0, 0, 0, 1});
    std::vector<std::uint32_t> queryOffsets{0, 3, 5};
    KeyframeTracks tracks() const { return {keyOffsets, times, keys}; }
};

}  // namespace

TEST_CASE("track tables: evenly spaced keys", "[tracks]") {
    const double even[] = {0, 1, 2, 3}, uneven[] = {0, 1, 2, 10}, two[] = {0, 1};
    CHECK(evenlySpaced(even, 4));
    CHECK_FALSE(evenlySpaced(uneven, 4));  // key 2 lies 1.4 places from where an even spacing puts it
    CHECK_FALSE(evenlySpaced(two, 2));     // fewer than 3 keys: no guess
}

TEST_CASE("track tables: the bucket table of evenly spaced keys", "[tracks]") {
    // Keys at 0 .. 7 s: n / last = 8 / 7, so s = 2 (last * s = 14 in (8, 16]), 15 buckets of 0.5 s;
    // key k starts bucket 2k, so start[b] = ceil(b / 2), and start[15] = n.
    const float hi[] = {0, 1, 2, 3, 4, 5, 6, 7};
    std::vector<std::uint32_t> dst{99, 98};  // the table is appended
    const float s = bucketTable(hi, 1, 8, dst);
    CHECK(s == 2.0f);
    REQUIRE(dst.size() == 2 + 16);
    CHECK(dst[0] == 99);
    CHECK(dst[1] == 98);
    for (std::uint32_t b = 0; b < 15; ++b) CHECK(dst[2 + b] == (b + 1) / 2);
    CHECK(dst[2 + 15] == 8);

    // The same keys read with a stride (every other float).
    const float strided[] = {0, -1, 1, -1, 2, -1, 3, -1, 4, -1, 5, -1, 6, -1, 7, -1};
    std::vector<std::uint32_t> again;
    CHECK(bucketTable(strided, 2, 8, again) == 2.0f);
    CHECK(std::vector<std::uint32_t>(dst.begin() + 2, dst.end()) == again);

    // No table: fewer than 3 keys, or a span of zero.
    std::vector<std::uint32_t> none;
    CHECK(bucketTable(hi, 1, 2, none) == 0.0f);
    const float flat[] = {0, 0, 0};
    CHECK(bucketTable(flat, 1, 3, none) == 0.0f);
    CHECK(none.empty());
}

TEST_CASE("track tables: prepareChunk of two tracks", "[tracks]") {
    const TwoTracks t;
    const KeyframeTracks tracks = t.tracks();
    const PreparedChunk p = prepareChunk(tracks, t.queryOffsets, {0, 2, 0, 5}, 16, true, nullptr);
    CHECK(p.koff == std::vector<std::uint32_t>{0, 4, 8});
    CHECK(p.qoff == std::vector<std::uint32_t>{0, 3, 5});
    CHECK(p.keyTimeFloats == 16);    // 8 keys as (hi, lo) pairs: 4 texels
    CHECK(p.queryTimeFloats == 16);  // 5 queries padded to 8: 4 texels
    CHECK(p.evenQueries == 3);
    CHECK(p.groupTracks == std::vector<std::uint32_t>{0, 1});  // one workgroup, starting on track 0
    // The track table: 8 words from the host, then two tables of 8 the kernel builds (as withBucketTables).
    REQUIRE(p.trackData.size() == 8);
    REQUIRE(p.trackWords == 8 + 8 + 8);
    const std::vector<std::uint32_t> all = withBucketTables(tracks, {0, 2, 0, 5}, p);
    // The host's fill of the device's table (CPU devices) gives the same words.
    std::vector<std::uint32_t> filled(p.trackWords, 7);
    std::copy(p.trackData.begin(), p.trackData.end(), filled.begin());
    writeBucketTables(tracks, {0, 2, 0, 5}, p, filled.data());
    CHECK(filled == all);
    // Track 0: keys 0 .. 3 s, s = 2 (last * s = 6 in (4, 8]): 7 buckets of 0.5 s, start[b] = ceil(b / 2).
    CHECK(p.trackData[0] == 0);
    CHECK(p.trackData[1] == (4u | kEvenKeys | kBucketKeys));
    CHECK(p.trackData[2] == 8);
    CHECK(scaleOf(p.trackData[3]) == 2.0f);
    CHECK(std::vector<std::uint32_t>(all.begin() + 8, all.begin() + 16) ==
          std::vector<std::uint32_t>{0, 1, 1, 2, 2, 3, 3, 4});
    // Track 1: rebased keys 0, 0.5, 1, 6 s, s = 1 (last * s = 6 in (4, 8]): 7 buckets of 1 s, keys 0
    // and 1 in bucket 0, key 2 in bucket 1, key 3 in bucket 6.
    CHECK(p.trackData[4] == 4);
    CHECK(p.trackData[5] == (4u | kBucketKeys));
    CHECK(p.trackData[6] == 16);
    CHECK(scaleOf(p.trackData[7]) == 1.0f);
    CHECK(std::vector<std::uint32_t>(all.begin() + 16, all.end()) ==
          std::vector<std::uint32_t>{0, 2, 3, 3, 3, 3, 3, 4});

    // A chunk of track 1's second query only: offsets rebased to the chunk.
    const PreparedChunk q = prepareChunk(tracks, t.queryOffsets, {1, 2, 4, 5}, 16, true, nullptr);
    CHECK(q.koff == std::vector<std::uint32_t>{0, 4});
    CHECK(q.qoff == std::vector<std::uint32_t>{0, 1});
    CHECK(q.trackData[0] == 0);
    CHECK(q.evenQueries == 0);

    // Without the guess: no flags, no tables; a track sampled on the host gets none either.
    const PreparedChunk plain = prepareChunk(tracks, t.queryOffsets, {0, 2, 0, 5}, 16, false, nullptr);
    REQUIRE(plain.trackData.size() == 8);
    CHECK(plain.trackWords == 8);
    CHECK(plain.trackData[1] == 4);
    CHECK(plain.trackData[2] == 0);
    CHECK(scaleOf(plain.trackData[3]) == 0.0f);
    CHECK(plain.evenQueries == 0);
    const std::vector<char> host{1, 0};
    const PreparedChunk h = prepareChunk(tracks, t.queryOffsets, {0, 2, 0, 5}, 16, true, &host);
    CHECK(h.trackData[1] == 4);
    CHECK(h.trackData[5] == (4u | kBucketKeys));
    CHECK(h.evenQueries == 0);
}

TEST_CASE("track tables: key times rebased on each track's first key", "[tracks]") {
    const TwoTracks t;
    const KeyframeTracks tracks = t.tracks();
    const PreparedChunk p = prepareChunk(tracks, t.queryOffsets, {0, 2, 0, 5}, 16, true, nullptr);
    std::vector<float> dst(p.keyTimeFloats, -1.0f);
    writeKeyTimes(tracks, {0, 2, 0, 5}, dst.data(), dst.size(), nullptr);
    CHECK(dst == std::vector<float>{0, 0, 1, 0, 2, 0, 3, 0, 0, 0, 0.5f, 0, 1, 0, 6, 0});
    // Track 0 sampled on the host: stand-in times 0, 1, 2, ...; track 1 as before.
    const std::vector<char> host{1, 0};
    const double shifted[] = {100, 200, 300, 400, 10, 10.5, 11, 16};
    const KeyframeTracks moved{t.keyOffsets, shifted, t.keys};
    writeKeyTimes(moved, {0, 2, 0, 5}, dst.data(), dst.size(), &host);
    CHECK(dst == std::vector<float>{0, 0, 1, 0, 2, 0, 3, 0, 0, 0, 0.5f, 0, 1, 0, 6, 0});
}
