#include "vk/plan.hpp"

#include <algorithm>
#include <numeric>
#include <string>

#include "quatvk/errors.hpp"

namespace quatvk::vk {

std::vector<BatchPlan> planChunks(std::size_t n, std::span<const std::uint32_t> elemBytes,
                                  std::uint32_t itemsPerGroup, const PlanLimits& limits) {
    std::vector<BatchPlan> plan;
    if (n == 0) return plan;
    std::uint64_t align = std::max<std::uint64_t>(1, limits.offsetAlignment);
    std::uint64_t maxElem = 1, perItem = 0;
    // Granule: the smallest item count whose byte offset is aligned for every stream.
    std::uint64_t granule = 1;
    for (std::uint32_t b : elemBytes) {
        maxElem = std::max<std::uint64_t>(maxElem, b);
        perItem += b;
        std::uint64_t g = align / std::gcd<std::uint64_t>(align, b);
        granule = std::lcm(granule, g);
    }
    perItem = std::max<std::uint64_t>(perItem, 1);

    std::uint64_t chunk = limits.maxBindingBytes / maxElem;
    chunk = std::min<std::uint64_t>(chunk, std::uint64_t(limits.maxGroupsX) * itemsPerGroup);
    chunk -= chunk % granule;
    std::uint64_t batch = limits.maxBatchBytes / perItem;
    if (chunk == 0 || batch < granule)
        throw InvalidArgument("quatvk: device limits too small for one aligned block of " + std::to_string(granule) +
                              " items (binding " + std::to_string(limits.maxBindingBytes) + " bytes, batch " +
                              std::to_string(limits.maxBatchBytes) + " bytes)");
    const std::uint64_t unit = std::lcm(granule, std::max<std::uint64_t>(limits.itemMultiple, 1));
    if (chunk >= unit) chunk -= chunk % unit;
    if (batch >= chunk) batch -= batch % chunk;
    else if (batch >= unit) batch -= batch % unit;
    else batch -= batch % granule;

    for (std::size_t first = 0; first < n;) {
        BatchPlan b;
        b.first = first;
        b.count = std::size_t(std::min<std::uint64_t>(batch, n - first));
        for (std::size_t c = 0; c < b.count;) {
            std::size_t cnt = std::size_t(std::min<std::uint64_t>(chunk, b.count - c));
            b.chunks.push_back({first + c, cnt});
            c += cnt;
        }
        first += b.count;
        plan.push_back(std::move(b));
    }
    return plan;
}

}  // namespace quatvk::vk
