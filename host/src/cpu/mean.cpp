// CPU reference of Markley's quaternion mean (align.hpp): M = sum w q q^T in double over the
// normalised inputs, then the shared host finish (principal eigenvector, Jacobi).
#include "cpu/detail.hpp"
#include "quatvk/align.hpp"
#include "solve/finish.hpp"

namespace quatvk::cpu {
namespace {

template <class T> MeanResult meanRange(const QuatT<T>* q, const T* w, std::size_t n) {
    solve::MeanSums s;
    for (std::size_t i = 0; i < n; ++i) {
        double wi = w ? double(w[i]) : 1.0;
        Quatd u = detail::normalized(detail::load(q[i]));
        double v[4] = {u.x, u.y, u.z, u.w};
        s.w += wi;
        int k = 0;
        for (int a = 0; a < 4; ++a)
            for (int b = a; b < 4; ++b) s.m[k++] += wi * v[a] * v[b];
    }
    return solve::finishMean(s, n);
}

}  // namespace

template <class T> MeanResult mean(std::span<const QuatT<T>> q, std::span<const T> weights) {
    if (!weights.empty())
        detail::checkSize("cpu::mean", "weights", weights.size(), q.size(), "one per quaternion, or none");
    return meanRange(q.data(), weights.empty() ? nullptr : weights.data(), q.size());
}

template <class T>
void meanGroups(std::span<const QuatT<T>> q, std::span<const std::uint32_t> offsets, std::span<MeanResult> out,
                std::span<const T> weights) {
    const char* op = "cpu::meanGroups";
    if (!weights.empty()) detail::checkSize(op, "weights", weights.size(), q.size(), "one per quaternion, or none");
    detail::checkOffsets(op, offsets, q.size(), out.size());
    for (std::size_t g = 0; g < out.size(); ++g) {
        std::size_t b = offsets[g], n = offsets[g + 1] - offsets[g];
        out[g] = meanRange(q.data() + b, weights.empty() ? nullptr : weights.data() + b, n);
    }
}

template MeanResult mean<float>(std::span<const Quat>, std::span<const float>);
template MeanResult mean<double>(std::span<const Quatd>, std::span<const double>);
template void meanGroups<float>(std::span<const Quat>, std::span<const std::uint32_t>, std::span<MeanResult>,
                                std::span<const float>);
template void meanGroups<double>(std::span<const Quatd>, std::span<const std::uint32_t>, std::span<MeanResult>,
                                 std::span<const double>);

}  // namespace quatvk::cpu
