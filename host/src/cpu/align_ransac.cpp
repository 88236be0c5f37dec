// CPU reference of RANSAC alignment (quatvk/ransac.hpp): every hypothesis of every problem scored
// in double, one thread, then the shared refinement (solve/ransac.hpp) with cpu::alignGroups.
#include <algorithm>

#include "quatvk/ransac.hpp"
#include "solve/ransac.hpp"

namespace quatvk {

template <class T>
std::vector<std::int64_t> solve::ransacBestCpu(std::span<const Vec3T<T>> src, std::span<const Vec3T<T>> dst,
                                               std::span<const std::uint32_t> offsets, const RansacOptions& options) {
    const double thr2 = options.threshold * options.threshold;
    std::vector<std::int64_t> best(offsets.size() - 1, -1);
    for (std::size_t g = 0; g + 1 < offsets.size(); ++g) {
        const std::uint32_t b = offsets[g], n = offsets[g + 1] - b;
        if (n < 3) continue;
        const Vec3T<T>* a = src.data() + b;
        const Vec3T<T>* d = dst.data() + b;
        solve::Score s;
        for (std::uint32_t h = 0; h < options.hypotheses; ++h) {
            std::uint32_t idx[3];
            ransacSample(options.seed, std::uint32_t(g), h, n, idx);
            solve::Triad t;
            if (!solve::triadFit(a, d, idx, t)) continue;
            std::uint32_t count = 0;
            double cost = 0;
            for (std::uint32_t i = 0; i < n; ++i) {
                const double r2 = solve::residual2(t, a[i], d[i]);
                if (r2 <= thr2) ++count, cost += r2;
                else cost += thr2;  // NaN residuals cost the threshold too
            }
            s.offer(count, cost, h);
        }
        if (s.count >= 3) best[g] = s.index;
    }
    return best;
}

namespace cpu {

template <class T>
void alignRansac(std::span<const Vec3T<T>> src, std::span<const Vec3T<T>> dst, std::span<const std::uint32_t> offsets,
                 std::span<AlignResult> out, std::span<std::uint8_t> inliers, const RansacOptions& options) {
    solve::checkRansac<T>("cpu::alignRansac", src, dst, offsets, out.size(), inliers.size(), options);
    const std::vector<std::int64_t> best = solve::ransacBestCpu<T>(src, dst, offsets, options);
    solve::ransacRefine<T>(
        src, dst, offsets, best, options, out, inliers,
        [](std::span<const Vec3T<T>> a, std::span<const Vec3T<T>> d, std::span<const std::uint32_t> off,
           std::span<AlignResult> res) { alignGroups<T>(a, d, off, res); });
}

template void alignRansac<float>(std::span<const Vec3>, std::span<const Vec3>, std::span<const std::uint32_t>,
                                 std::span<AlignResult>, std::span<std::uint8_t>, const RansacOptions&);
template void alignRansac<double>(std::span<const Vec3d>, std::span<const Vec3d>, std::span<const std::uint32_t>,
                                  std::span<AlignResult>, std::span<std::uint8_t>, const RansacOptions&);

}  // namespace cpu

template std::vector<std::int64_t> solve::ransacBestCpu<float>(std::span<const Vec3>, std::span<const Vec3>,
                                                               std::span<const std::uint32_t>, const RansacOptions&);
template std::vector<std::int64_t> solve::ransacBestCpu<double>(std::span<const Vec3d>, std::span<const Vec3d>,
                                                                std::span<const std::uint32_t>, const RansacOptions&);

}  // namespace quatvk
