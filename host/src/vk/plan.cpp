#include "vk/plan.hpp"

#include <algorithm>
#include <numeric>
#include <string>

#include "quatvk/errors.hpp"

namespace quatvk::vk {

std::vector<BatchPlan> planChunks(std::size_t n, std::span<const std::uint32_t> elemBytes, std::uint32_t itemsPerGroup,
                                  const PlanLimits& limits) {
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

std::vector<TrackChunk> planTracks(std::span<const std::uint32_t> ko, std::span<const std::uint32_t> qoff,
                                   std::uint64_t maxKeys, std::uint64_t maxQueries, const char* op) {
    std::vector<TrackChunk> out;
    if (ko.empty()) return out;
    const std::size_t nt = ko.size() - 1;
    std::size_t j = 0, g = 0;
    while (true) {
        while (j < nt && qoff[j + 1] <= g) ++j;  // tracks without (remaining) queries
        if (j == nt) break;
        g = std::max<std::size_t>(g, qoff[j]);
        if (ko[j + 1] - ko[j] > maxKeys)
            throw InvalidArgument(std::string(op) + ": track " + std::to_string(j) + " has " +
                                  std::to_string(ko[j + 1] - ko[j]) + " keys, more than one binding holds (" +
                                  std::to_string(maxKeys) + ")");
        if (qoff[j + 1] - g > maxQueries) {
            out.push_back({j, j + 1, g, g + maxQueries});
            g += maxQueries;
            continue;
        }
        std::size_t j1 = j + 1;
        while (j1 < nt && ko[j1 + 1] - ko[j] <= maxKeys && qoff[j1 + 1] - g <= maxQueries) ++j1;
        out.push_back({j, j1, g, qoff[j1]});
        g = qoff[j1];
        j = j1;
    }
    return out;
}

TrackCaps trackCaps(const PlanLimits& L, std::uint64_t keyBytes, std::uint64_t queriesPerGroup) {
    TrackCaps c;
    c.maxKeys = std::min<std::uint64_t>(std::max<std::uint64_t>(L.maxBindingBytes / keyBytes, 1), 1u << 24);
    c.maxQueries = std::min<std::uint64_t>(L.maxBindingBytes / 16, std::uint64_t(L.maxGroupsX) * queriesPerGroup);
    c.maxQueries = std::min<std::uint64_t>(c.maxQueries, L.maxBatchBytes / 64);  // room for keys in a batch
    c.maxQueries -= c.maxQueries % 4;
    if (c.maxQueries == 0)
        throw InvalidArgument("quatvk::sampleTracks: device limits too small for one group of 4 queries");
    return c;
}

GroupPlan planGroups(std::span<const std::uint32_t> offsets, std::uint64_t maxBindingBytes, std::uint64_t batchBytes,
                     const GroupCosts& k) {
    GroupPlan plan;
    if (offsets.size() < 2) return plan;
    const std::size_t G = offsets.size() - 1;
    const std::uint64_t granule = std::max<std::uint64_t>(k.granule, 1), perItem = k.itemBytes, perGroup = k.groupBytes,
                        perChunk = k.chunkBytes;
    std::uint64_t capItems = maxBindingBytes / std::max<std::uint64_t>(k.maxElemBytes, 1);
    if (batchBytes <= perGroup + perChunk + 64) capItems = 0;
    else if (perItem) capItems = std::min(capItems, (batchBytes - perGroup - perChunk - 64) / perItem);
    capItems -= capItems % granule;
    if (capItems == 0)
        throw InvalidArgument("quatvk: device limits too small for one group of " + std::to_string(granule) +
                              " items (binding " + std::to_string(maxBindingBytes) + " bytes, batch " +
                              std::to_string(batchBytes) + " bytes)");
    plan.capItems = capItems;
    auto down = [granule](std::uint64_t i) { return i - i % granule; };
    auto isBig = [&](std::size_t g) {
        return offsets[g + 1] - down(offsets[g]) > capItems ||
               (k.maxGroupItems && offsets[g + 1] - offsets[g] > k.maxGroupItems);
    };
    std::size_t g = 0;
    while (g < G) {
        if (isBig(g)) {
            plan.big.push_back(g++);
            continue;
        }
        // One batch: consecutive chunks of consecutive groups within the memory budget.
        const std::size_t gB = g;
        GroupBatch b;
        b.first = down(offsets[g]);
        while (g < G && !isBig(g)) {
            const std::size_t gs = g;
            const std::uint64_t p0 = down(offsets[g]);
            while (g < G && !isBig(g)) {
                const std::uint64_t pe = offsets[g + 1];
                if (pe - p0 > capItems || g + 1 - gs > k.groupsPerChunk) break;
                const std::uint64_t bytes =
                    (pe - b.first) * perItem + (g + 1 - gB) * perGroup + (b.chunks.size() + 1) * perChunk;
                if (bytes > batchBytes) break;
                ++g;
            }
            if (g == gs) break;  // the batch is full
            b.chunks.push_back({gs, g, p0});
        }
        b.end = offsets[g];
        plan.batches.push_back(std::move(b));
    }
    return plan;
}

}  // namespace quatvk::vk
