// cpu::fromAnyMatrix (see quatvk/any_matrix.hpp): scipy 1.10's from_matrix of any finite matrix, in double.
#include <algorithm>
#include <cmath>

#include "cpu/detail.hpp"
#include "quatvk/any_matrix.hpp"

namespace quatvk::cpu {

using namespace detail;

namespace {

/// Matrices with an entry above this are scaled, with the 1 of the formula, by the power of two
/// that brings the largest entry into [0.5, 1): exact, the same direction, and neither the sums
/// nor the squares of the norm overflow.
constexpr double kBig = 0x1p64;

Quatd anyMatrixToQuat(Mat3d m) {
    double amax = 0;
    for (double e : m.m) amax = std::max(amax, std::fabs(e));
    double one = 1.0;
    if (amax > kBig) {
        int e2 = 0;
        std::frexp(amax, &e2);
        one = std::ldexp(1.0, -e2);
        for (double& e : m.m) e *= one;
    }
    // scipy's argmax over (m00, m11, m22, tr): the first largest, with m_ii >= tr tested as
    // m_jj + m_kk <= 0 (a rounded sum has the exact sign: the choice is exact, the shader's too).
    const double a = m(0, 0), b = m(1, 1), c = m(2, 2);
    const int best = a >= b && a >= c && b + c <= 0 ? 0 : b >= c && a + c <= 0 ? 1 : a + b <= 0 ? 2 : 3;
    const double tr = a + b + c;
    Quatd q{};
    if (best == 3) {
        q = {m(2, 1) - m(1, 2), m(0, 2) - m(2, 0), m(1, 0) - m(0, 1), one + tr};
    } else {
        const int i = best, j = (i + 1) % 3, k = (j + 1) % 3;
        component(q, i) = one - tr + 2.0 * m(i, i);
        component(q, j) = m(j, i) + m(i, j);
        component(q, k) = m(k, i) + m(i, k);
        q.w = m(k, j) - m(j, k);
    }
    return canonical(normalized(q));
}

}  // namespace

template <class T> void fromAnyMatrix(std::span<const Mat3T<T>> m, std::span<QuatT<T>> out) {
    checkSize("cpu::fromAnyMatrix", "out", out.size(), m.size(), "size of m");
    for (std::size_t i = 0; i < m.size(); ++i) {
        const Mat3d d = load(m[i]);
        out[i] = store<T>(finite(d) ? anyMatrixToQuat(d) : nanQuat());
    }
}

template void fromAnyMatrix<float>(std::span<const Mat3T<float>>, std::span<QuatT<float>>);
template void fromAnyMatrix<double>(std::span<const Mat3T<double>>, std::span<QuatT<double>>);

}  // namespace quatvk::cpu
