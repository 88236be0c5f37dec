// Marker faults of a take: label swaps between neighbouring markers and ghost markers (take.hpp).
#include <cmath>
#include <utility>

#include "qmath.hpp"
#include "quatvk/errors.hpp"
#include "take.hpp"

namespace quatvk::demo {

std::size_t Take::faulty(std::size_t g) const {
    if (fault.empty()) return 0;
    std::size_t n = 0;
    for (std::uint32_t i = offsets[g]; i < offsets[g + 1]; ++i) n += weight[i] > 0 && fault[i] != 0;
    return n;
}

void injectFaults(Take& take, std::uint64_t seed, double swapRate, double ghostRate) {
    if (!(swapRate >= 0 && swapRate <= 1) || !(ghostRate >= 0 && ghostRate <= 1))
        throw InvalidArgument("marker fault rates must be 0..1");
    take.fault.assign(take.dst.size(), 0);
    take.swapRate = swapRate, take.ghostRate = ghostRate;
    take.swapCount = take.ghostCount = 0;
    Rng rng(seed);
    std::vector<std::uint32_t> vis;
    for (std::size_t g = 0; g < take.groups(); ++g) {
        vis.clear();
        for (std::uint32_t i = take.offsets[g]; i < take.offsets[g + 1]; ++i)
            if (take.weight[i] > 0) vis.push_back(i);
        // one draw per group and per marker whatever the outcome, so the rates hold exactly in expectation
        const double u = rng.uniform();
        const std::uint64_t pick = rng.next();
        if (vis.size() >= 2 && u < swapRate) {
            std::size_t k = std::size_t(pick % vis.size());
            std::uint32_t a = vis[k], b = vis[(k + 1) % vis.size()];
            std::swap(take.dst[a], take.dst[b]);
            take.fault[a] = take.fault[b] = kFaultSwap;
            ++take.swapCount;
        }
        for (std::uint32_t i = take.offsets[g]; i < take.offsets[g + 1]; ++i) {
            const double v = rng.uniform();
            Vec3d d{rng.normal(), rng.normal(), rng.normal()};
            const double dist = rng.uniform(0.3, 1.0);
            if (!(take.weight[i] > 0) || !(v < ghostRate)) continue;
            const double n = vnorm(d);
            if (!(n > 0)) d = {1, 0, 0};
            Vec3d p = vadd(toVd(take.dst[i]), vscale(d, dist / (n > 0 ? n : 1)));
            take.dst[i] = toVf(p);
            take.fault[i] = kFaultGhost;
            ++take.ghostCount;
        }
    }
}

}  // namespace quatvk::demo
