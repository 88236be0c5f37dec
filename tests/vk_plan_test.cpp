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
    for (auto& [s, local] : heaps) p.memoryHeaps[p.memoryHeapCount++] = {s, local ? VkMemoryHeapFlags(VK_MEMORY_HEAP_DEVICE_LOCAL_BIT) : 0u};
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
    CHECK(pickMemoryType(p, ~0u, 0, DL, HV) == 0);            // device buffers: VRAM, not BAR
    CHECK(pickMemoryType(p, ~0u, HV, HC, DL | CA) == 1);      // upload staging
    CHECK(pickMemoryType(p, ~0u, HV, CA | HC, DL) == 2);      // readback staging: cached
    CHECK(pickMemoryType(p, 0b0001, HV, 0, 0) == -1);         // typeBits exclude host-visible types
    CHECK(pickMemoryType(p, 0b1000, HV, HC, DL) == 3);        // only the BAR type allowed
    CHECK(largestDeviceLocalHeap(p) == (8ull << 30));
}

TEST_CASE("memory types: integrated GPU and lavapipe map device memory directly", "[cpu][memory]") {
    auto integrated = props({{DL, 0}, {DL | HV | HC, 0}, {DL | HV | HC | CA, 0}}, {{16ull << 30, true}});
    CHECK(chooseDirectMapping(integrated, VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU));
    CHECK(pickMemoryType(integrated, ~0u, DL | HV, HC | CA, 0) == 2);
    auto lavapipe = props({{DL | HV | HC | CA, 0}}, {{8ull << 30, true}});
    CHECK(chooseDirectMapping(lavapipe, VK_PHYSICAL_DEVICE_TYPE_CPU));
    CHECK(pickMemoryType(lavapipe, ~0u, 0, DL, HV) == 0);     // the only type, even if "avoided"
    auto noHostVisibleLocal = props({{DL, 0}, {HV | HC, 1}}, {{4ull << 30, true}, {8ull << 30, false}});
    CHECK_FALSE(chooseDirectMapping(noHostVisibleLocal, VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU));
}
