// Pure parts of the Vulkan layer: chunk planning and memory-type choice with fake property sets.
#include <catch2/catch.hpp>

#include <numeric>

#include "quatvk/errors.hpp"
#include "vk/memory.hpp"
#include "vk/plan.hpp"

using namespace quatvk::vk;

namespace {

/// Every item covered exactly once, in order; limits and alignment respected.
void checkPlan(std::size_t n, std::vector<std::uint32_t> elem, std::uint32_t perGroup, const PlanLimits& L) {
    auto plan = planChunks(n, elem, perGroup, L);
    std::size_t next = 0;
    std::uint64_t perItem = std::accumulate(elem.begin(), elem.end(), std::uint64_t(0));
    std::uint32_t maxElem = *std::max_element(elem.begin(), elem.end());
    for (const auto& b : plan) {
        CHECK(b.first == next);
        CHECK(b.count * perItem <= L.maxBatchBytes);
        std::size_t c0 = b.first;
        for (const auto& c : b.chunks) {
            CHECK(c.first == c0);
            CHECK(c.count > 0);
            CHECK(c.count * maxElem <= L.maxBindingBytes);
            CHECK((c.count + perGroup - 1) / perGroup <= L.maxGroupsX);
            for (auto e : elem) CHECK(((c.first - b.first) * e) % L.offsetAlignment == 0);
            c0 += c.count;
        }
        CHECK(c0 == b.first + b.count);
        next += b.count;
    }
    CHECK(next == n);
}

}  // namespace

TEST_CASE("planChunks covers every item within the limits", "[cpu][plan]") {
    PlanLimits L;
    L.maxBindingBytes = 1u << 27;
    L.maxGroupsX = 65535;
    L.maxBatchBytes = 1u << 28;
    L.offsetAlignment = 16;
    for (std::size_t n : {0, 1, 255, 257, 10'000'000, 50'000'000}) checkPlan(n, {16, 36}, 64, L);
    CHECK(planChunks(0, std::vector<std::uint32_t>{16}, 64, L).empty());
    CHECK(planChunks(1, std::vector<std::uint32_t>{16}, 64, L).size() == 1);
    // 10^7 quaternions + matrices (520 MB) need several submits and bindings.
    auto big = planChunks(10'000'000, std::vector<std::uint32_t>{16, 36}, 64, L);
    CHECK(big.size() >= 2);
    PlanLimits wide = L;
    wide.maxBatchBytes = 1ull << 30;  // one submit spans several 128 MiB bindings
    checkPlan(30'000'000, {16, 36}, 64, wide);
    CHECK(planChunks(30'000'000, std::vector<std::uint32_t>{16, 36}, 64, wide)[0].chunks.size() >= 2);

    PlanLimits small = L;
    small.maxBindingBytes = 4096;
    small.maxBatchBytes = 50'000;
    small.offsetAlignment = 256;
    for (std::size_t n : {1, 100, 113, 114, 5000}) checkPlan(n, {12, 36, 4}, 64, small);
    PlanLimits groups = L;
    groups.maxGroupsX = 3;  // 3 groups of 64 items per dispatch
    checkPlan(1000, {16}, 64, groups);
    CHECK(planChunks(1000, std::vector<std::uint32_t>{16}, 64, groups)[0].chunks[0].count == 192);
}

TEST_CASE("planChunks refuses limits too small for one aligned block", "[cpu][plan]") {
    PlanLimits L;
    L.maxBindingBytes = 8;  // less than one 36-byte matrix
    CHECK_THROWS_AS(planChunks(10, std::vector<std::uint32_t>{36}, 64, L), quatvk::InvalidArgument);
}

namespace {

VkPhysicalDeviceMemoryProperties props(std::initializer_list<std::pair<VkMemoryPropertyFlags, std::uint32_t>> types,
                                       std::initializer_list<std::pair<VkDeviceSize, bool>> heaps) {
    VkPhysicalDeviceMemoryProperties p{};
    for (auto& [f, h] : types) p.memoryTypes[p.memoryTypeCount++] = {f, h};
    for (auto& [s, local] : heaps)
        p.memoryHeaps[p.memoryHeapCount++] = {s, local ? VkMemoryHeapFlags(VK_MEMORY_HEAP_DEVICE_LOCAL_BIT) : 0u};
    return p;
}

constexpr VkMemoryPropertyFlags DL = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, HV = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT,
                                HC = VK_MEMORY_PROPERTY_HOST_COHERENT_BIT, CA = VK_MEMORY_PROPERTY_HOST_CACHED_BIT;

}  // namespace

TEST_CASE("memory types: discrete GPU stages, picks VRAM, write-combined upload, cached readback", "[cpu][memory]") {
    // Typical discrete NVIDIA/AMD: VRAM, host memory (coherent), host cached, small BAR window.
    auto p = props({{DL, 0}, {HV | HC, 1}, {HV | HC | CA, 1}, {DL | HV | HC, 2}},
                   {{8ull << 30, true}, {32ull << 30, false}, {256ull << 20, true}});
    CHECK_FALSE(chooseDirectMapping(p, VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU));
    CHECK(pickMemoryType(p, ~0u, 0, DL, HV) == 0);        // device buffers: VRAM, not BAR
    CHECK(pickMemoryType(p, ~0u, HV, HC, DL | CA) == 1);  // upload staging
    CHECK(pickMemoryType(p, ~0u, HV, CA | HC, DL) == 2);  // readback staging: cached
    CHECK(pickMemoryType(p, 0b0001, HV, 0, 0) == -1);     // typeBits exclude host-visible types
    CHECK(pickMemoryType(p, 0b1000, HV, HC, DL) == 3);    // only the BAR type allowed
    CHECK(largestDeviceLocalHeap(p) == (8ull << 30));
}

TEST_CASE("memory types: integrated GPU and lavapipe map device memory directly", "[cpu][memory]") {
    auto integrated = props({{DL, 0}, {DL | HV | HC, 0}, {DL | HV | HC | CA, 0}}, {{16ull << 30, true}});
    CHECK(chooseDirectMapping(integrated, VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU));
    CHECK(pickMemoryType(integrated, ~0u, DL | HV, HC | CA, 0) == 2);
    auto lavapipe = props({{DL | HV | HC | CA, 0}}, {{8ull << 30, true}});
    CHECK(chooseDirectMapping(lavapipe, VK_PHYSICAL_DEVICE_TYPE_CPU));
    CHECK(pickMemoryType(lavapipe, ~0u, 0, DL, HV) == 0);  // the only type, even if "avoided"
    auto noHostVisibleLocal = props({{DL, 0}, {HV | HC, 1}}, {{4ull << 30, true}, {8ull << 30, false}});
    CHECK_FALSE(chooseDirectMapping(noHostVisibleLocal, VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU));
}

namespace {

/// CSR offsets from group sizes.
std::vector<std::uint32_t> csr(std::initializer_list<std::uint32_t> sizes) {
    std::vector<std::uint32_t> o{0};
    for (auto s : sizes) o.push_back(o.back() + s);
    return o;
}

/// Every query covered once, in order, by chunks within the caps; the chunk's tracks are those
/// of its queries (and hold at most maxKeys keys, unless one track is split over several chunks).
void checkTracks(const std::vector<std::uint32_t>& ko, const std::vector<std::uint32_t>& qo, std::uint64_t maxKeys,
                 std::uint64_t maxQueries) {
    const auto plan = planTracks(ko, qo, maxKeys, maxQueries);
    std::size_t next = 0;
    for (const TrackChunk& c : plan) {
        CHECK(c.g0 == next);
        CHECK(c.g1 > c.g0);
        CHECK(c.g1 - c.g0 <= maxQueries);
        CHECK(c.j1 > c.j0);
        CHECK(qo[c.j0] <= c.g0);  // the chunk starts inside its first track's queries
        CHECK(c.g0 < qo[c.j0 + 1]);
        CHECK(qo[c.j1] >= c.g1);  // and ends inside (or at the end of) its last track's
        CHECK(ko[c.j1] - ko[c.j0] <= maxKeys);
        if (c.j1 - c.j0 > 1) CHECK(c.g1 == qo[c.j1]);  // several tracks: whole tracks only
        next = c.g1;
    }
    CHECK(next == qo.back());
}

/// Every group in exactly one chunk or in `big`, in order; chunks within the caps; batches within
/// the budget; chunk starts aligned to the granule.
void checkGroups(const std::vector<std::uint32_t>& off, std::uint64_t binding, std::uint64_t budget,
                 const GroupCosts& k) {
    const GroupPlan plan = planGroups(off, binding, budget, k);
    const std::size_t G = off.size() - 1;
    std::vector<int> seen(G, 0);
    for (std::size_t g : plan.big) ++seen[g];
    std::size_t last = 0;
    for (const GroupBatch& b : plan.batches) {
        REQUIRE_FALSE(b.chunks.empty());
        CHECK(b.first == b.chunks.front().p0);
        CHECK(b.end == off[b.chunks.back().g1]);
        std::uint64_t groups = 0;
        for (const GroupChunk& c : b.chunks) {
            CHECK(c.g1 > c.g0);
            CHECK(c.g0 >= last);
            last = c.g1;
            CHECK(c.p0 % k.granule == 0);
            CHECK(c.p0 <= off[c.g0]);
            CHECK(off[c.g0] - c.p0 < k.granule);
            CHECK(off[c.g1] - c.p0 <= plan.capItems);
            CHECK(c.g1 - c.g0 <= k.groupsPerChunk);
            for (std::size_t g = c.g0; g < c.g1; ++g) {
                ++seen[g];
                if (k.maxGroupItems) CHECK(off[g + 1] - off[g] <= k.maxGroupItems);
            }
            groups += c.g1 - c.g0;
        }
        CHECK((b.end - b.first) * k.itemBytes + groups * k.groupBytes + b.chunks.size() * k.chunkBytes <= budget);
    }
    for (std::size_t g = 0; g < G; ++g) CHECK(seen[g] == 1);
    for (std::size_t i = 1; i < plan.big.size(); ++i) CHECK(plan.big[i] > plan.big[i - 1]);
    for (std::size_t g : plan.big)
        CHECK((off[g + 1] - (off[g] - off[g] % k.granule) > plan.capItems ||
               (k.maxGroupItems && off[g + 1] - off[g] > k.maxGroupItems)));
}

}  // namespace

TEST_CASE("planTracks covers every query once within the key and query caps", "[cpu][plan]") {
    CHECK(planTracks(csr({}), csr({}), 10, 8).empty());                                    // no tracks
    CHECK(planTracks(csr({3, 2}), csr({0, 0}), 10, 8).empty());                            // no queries
    CHECK(planTracks(csr({1}), csr({1}), 1, 4) == std::vector<TrackChunk>{{0, 1, 0, 1}});  // N = 1
    // Small tracks share a chunk; tracks without queries are skipped.
    CHECK(planTracks(csr({2, 3, 1}), csr({1, 0, 2}), 10, 8) == std::vector<TrackChunk>{{0, 3, 0, 3}});
    // A track with more queries than a chunk holds is split; its last part shares a chunk with the next track.
    CHECK(planTracks(csr({2, 2}), csr({10, 1}), 10, 4) ==
          std::vector<TrackChunk>{{0, 1, 0, 4}, {0, 1, 4, 8}, {0, 2, 8, 11}});
    // The key cap closes a chunk.
    CHECK(planTracks(csr({3, 3, 3}), csr({1, 1, 1}), 6, 100) == std::vector<TrackChunk>{{0, 2, 0, 2}, {2, 3, 2, 3}});
    checkTracks(csr({5, 1, 7, 2, 2, 9, 1}), csr({3, 0, 20, 1, 0, 7, 13}), 9, 8);
    checkTracks(csr({1, 1, 1, 1}), csr({4, 4, 4, 4}), 1, 4);
    // A track with more keys than one binding holds: an InvalidArgument naming it.
    CHECK_THROWS_WITH(planTracks(csr({2, 12}), csr({1, 1}), 10, 8), Catch::Contains("track 1 has 12 keys"));
}

TEST_CASE("trackCaps: keys per binding, queries per dispatch and batch, multiples of 4", "[cpu][plan]") {
    PlanLimits L;
    L.maxBindingBytes = 1600;
    L.maxGroupsX = 2;
    L.maxBatchBytes = 1u << 20;
    const TrackCaps c = trackCaps(L, 16, 256);
    CHECK(c.maxKeys == 100);
    CHECK(c.maxQueries == 100);  // 1600 / 16, below 2 groups of 256
    L.maxBatchBytes = 64 * 50;   // room for 50 queries (with keys) in a batch: 48
    CHECK(trackCaps(L, 96, 256).maxQueries == 48);
    CHECK(trackCaps(L, 96, 256).maxKeys == 16);
    L.maxBatchBytes = 64 * 3;  // not even 4 queries
    CHECK_THROWS_AS(trackCaps(L, 16, 256), quatvk::InvalidArgument);
}

TEST_CASE("planGroups covers every group once: chunks within the binding, batches within the budget, big groups apart",
          "[cpu][plan]") {
    GroupCosts k;
    k.maxElemBytes = 12;
    k.itemBytes = 28;
    k.granule = 64;  // 256-byte alignment of 12- and 4-byte items
    k.groupBytes = 4 + 16 * 4;
    k.chunkBytes = 6 * 256 + 64;
    k.groupsPerChunk = 64 * 3;
    CHECK(planGroups(csr({}), 1u << 20, 1u << 20, k).batches.empty());  // G = 0
    const GroupPlan one = planGroups(csr({5}), 1u << 20, 1u << 20, k);  // G = 1
    REQUIRE(one.batches.size() == 1);
    CHECK(one.batches[0].chunks.size() == 1);
    CHECK(one.big.empty());
    CHECK(planGroups(csr({0, 0, 0}), 1u << 20, 1u << 20, k).batches.size() == 1);  // empty groups
    // Many small groups: several chunks (groupsPerChunk) and batches (budget).
    std::vector<std::uint32_t> many{0};
    for (std::uint32_t g = 0; g < 5000; ++g) many.push_back(many.back() + g % 17);
    checkGroups(many, 1u << 20, 1u << 20, k);
    checkGroups(many, 12 * 1024, 64 * 1024, k);
    CHECK(planGroups(many, 12 * 1024, 64 * 1024, k).batches.size() > 1);
    // Groups bigger than a chunk (binding of 1024 items) go to `big`, in order; the rest around them planned.
    const auto mixed = csr({10, 5000, 3, 0, 1100, 7, 1020});
    checkGroups(mixed, 12 * 1024, 1u << 20, k);
    const GroupPlan m = planGroups(mixed, 12 * 1024, 1u << 20, k);
    CHECK(m.capItems == 1024);
    CHECK(m.big == std::vector<std::size_t>{1, 4, 6});  // 6: 1020 items, but from 6080 (its granule) it spans 1060
    // maxGroupItems sends groups above it to `big` even where they fit a chunk.
    k.maxGroupItems = 8;
    checkGroups(mixed, 12 * 1024, 1u << 20, k);
    CHECK(planGroups(mixed, 12 * 1024, 1u << 20, k).big == std::vector<std::size_t>{0, 1, 4, 6});
    // Streams read in place (itemBytes 0): the budget bounds groups and chunks only.
    k.maxGroupItems = 0;
    k.itemBytes = 0;
    checkGroups(many, 1u << 20, 1u << 20, k);
    // Limits too small for one granule of items: an InvalidArgument.
    CHECK_THROWS_AS(planGroups(many, 12 * 32, 1u << 20, k), quatvk::InvalidArgument);
    CHECK_THROWS_AS(planGroups(many, 1u << 20, k.groupBytes + k.chunkBytes + 64, k), quatvk::InvalidArgument);
}
