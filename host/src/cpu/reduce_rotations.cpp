// CPU reference of reduceRotations (quatvk/symmetry.hpp), in double: for each p, |w| of
// l/|l| p/|p| r/|r| for every pair, then the first pair in l-major order within kReduceTieTol of
// the largest. Independent of the shader (shaders/reduce_rotations.comp).
#include <algorithm>
#include <cmath>
#include <vector>

#include "common/parallel.hpp"
#include "common/symmetry_checks.hpp"
#include "cpu/detail.hpp"
#include "quatvk/symmetry.hpp"

namespace quatvk::cpu {

template <class T>
void reduceRotations(std::span<const QuatT<T>> p, std::span<const QuatT<T>> left, std::span<const QuatT<T>> right,
                     std::span<QuatT<T>> out, std::span<std::uint32_t> leftIndex, std::span<std::uint32_t> rightIndex) {
    quatvk::detail::checkReduce<T>("cpu::reduceRotations", p, left, right, out.size(), leftIndex.size(),
                                   rightIndex.size());
    std::vector<Quatd> l(left.size()), r(right.size());
    for (std::size_t i = 0; i < l.size(); ++i) l[i] = detail::normalized(detail::load(left[i]));
    for (std::size_t j = 0; j < r.size(); ++j) r[j] = detail::normalized(detail::load(right[j]));
    const std::size_t nr = r.size(), pairs = l.size() * nr;
    // threads where the call has some 65536 pairs' work or more
    const std::size_t minParallel = std::max<std::size_t>(1, (std::size_t(1) << 16) / pairs);
    quatvk::detail::parallelFor(p.size(), minParallel, [&](std::size_t b, std::size_t e) {
        std::vector<double> w(pairs);  // |w| of every pair, l-major
        for (std::size_t k = b; k < e; ++k) {
            const Quatd u = detail::normalized(detail::load(p[k]));
            double best = -1;
            for (std::size_t i = 0; i < l.size(); ++i) {
                const Quatd a = detail::mul(l[i], u);
                for (std::size_t j = 0; j < nr; ++j) {
                    // the scalar part of a r
                    const double s = std::fabs(a.w * r[j].w - a.x * r[j].x - a.y * r[j].y - a.z * r[j].z);
                    w[i * nr + j] = s;
                    best = s > best ? s : best;
                }
            }
            const double threshold = best - kReduceTieTol;
            std::size_t pick = 0;
            while (w[pick] < threshold) ++pick;
            const std::size_t i = pick / nr, j = pick % nr;
            const Quatd q = detail::canonical(detail::normalized(detail::mul(detail::mul(l[i], u), r[j])));
            out[k] = detail::store<T>(q);
            if (!leftIndex.empty()) leftIndex[k] = std::uint32_t(i);
            if (!rightIndex.empty()) rightIndex[k] = std::uint32_t(j);
        }
    });
}

template void reduceRotations<float>(std::span<const Quat>, std::span<const Quat>, std::span<const Quat>,
                                     std::span<Quat>, std::span<std::uint32_t>, std::span<std::uint32_t>);
template void reduceRotations<double>(std::span<const Quatd>, std::span<const Quatd>, std::span<const Quatd>,
                                      std::span<Quatd>, std::span<std::uint32_t>, std::span<std::uint32_t>);

}  // namespace quatvk::cpu
