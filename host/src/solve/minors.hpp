// The twelve 2x2 minors of a 4x4 matrix (its first two rows, s, and last two rows, c), from which
// the determinant (Laplace expansion) and the adjugate follow. T: double, or a GCC vector of
// doubles in host/src/solve/finish_batch.cpp (hence always inlined: no vector crosses a call).
// Internal.
#pragma once

namespace quatvk::solve {

template <class T> struct Minors4 {
    T s0, s1, s2, s3, s4, s5;  ///< rows 0, 1 at columns (0,1) (0,2) (0,3) (1,2) (1,3) (2,3)
    T c0, c1, c2, c3, c4, c5;  ///< rows 2, 3 at the same column pairs
    [[gnu::always_inline]] T det() const { return s0 * c5 - s1 * c4 + s2 * c3 + s3 * c2 - s4 * c1 + s5 * c0; }
};

template <class T> [[gnu::always_inline]] inline Minors4<T> minors4(const T a[4][4]) {
    Minors4<T> m;
    m.s0 = a[0][0] * a[1][1] - a[1][0] * a[0][1], m.s1 = a[0][0] * a[1][2] - a[1][0] * a[0][2];
    m.s2 = a[0][0] * a[1][3] - a[1][0] * a[0][3], m.s3 = a[0][1] * a[1][2] - a[1][1] * a[0][2];
    m.s4 = a[0][1] * a[1][3] - a[1][1] * a[0][3], m.s5 = a[0][2] * a[1][3] - a[1][2] * a[0][3];
    m.c5 = a[2][2] * a[3][3] - a[3][2] * a[2][3], m.c4 = a[2][1] * a[3][3] - a[3][1] * a[2][3];
    m.c3 = a[2][1] * a[3][2] - a[3][1] * a[2][2], m.c2 = a[2][0] * a[3][3] - a[3][0] * a[2][3];
    m.c1 = a[2][0] * a[3][2] - a[3][0] * a[2][2], m.c0 = a[2][0] * a[3][1] - a[3][0] * a[2][1];
    return m;
}

}  // namespace quatvk::solve
