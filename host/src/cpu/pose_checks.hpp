// The value checks of poseFromMatrix4 and poseFromDualQuat, shared by the GPU path and the CPU
// reference (both refuse the same elements, with the same message, before writing anything).
// Internal.
#pragma once

#include <cmath>
#include <cstdio>
#include <span>
#include <string>

#include "common/checks.hpp"
#include "quatvk/pose.hpp"

namespace quatvk::detail {

/// Throws InvalidArgument naming the first matrix with a non-finite entry, a last row other than
/// exactly 0 0 0 1, or a 3x3 part with determinant <= 0 (computed in double).
template <class T> void checkPoseMatrices(const char* op, std::span<const Mat4T<T>> m) {
    for (std::size_t i = 0; i < m.size(); ++i) {
        const T* e = m[i].m;
        const std::string at = "`m[" + std::to_string(i) + "]`";
        for (int c = 0; c < 16; ++c)
            if (!std::isfinite(double(e[c])))
                failArgument(op, at + " has a non-finite entry at row " + std::to_string(c / 4) + ", column " +
                                     std::to_string(c % 4));
        if (!(e[12] == 0 && e[13] == 0 && e[14] == 0 && e[15] == 1)) {
            char b[160];
            std::snprintf(b, sizeof b, " has last row (%.9g, %.9g, %.9g, %.9g), expected (0, 0, 0, 1)", double(e[12]),
                          double(e[13]), double(e[14]), double(e[15]));
            failArgument(op, at + b);
        }
        const double a00 = e[0], a01 = e[1], a02 = e[2], a10 = e[4], a11 = e[5], a12 = e[6], a20 = e[8], a21 = e[9],
                     a22 = e[10];
        const double det =
            a00 * (a11 * a22 - a12 * a21) - a01 * (a10 * a22 - a12 * a20) + a02 * (a10 * a21 - a11 * a20);
        if (!(det > 0)) {
            char b[160];
            std::snprintf(b, sizeof b,
                          ": the 3x3 part has determinant %.9g (<= 0: a reflection or singular, not a rotation)", det);
            failArgument(op, at + b);
        }
    }
}

/// Throws InvalidArgument naming the first dual quaternion whose real part is zero (all four
/// components 0: no rotation to normalise to). Non-finite values are left to the NaN rule.
template <class T> void checkDualQuats(const char* op, std::span<const DualQuatT<T>> d) {
    for (std::size_t i = 0; i < d.size(); ++i) {
        const QuatT<T>& r = d[i].real;
        if (r.x == 0 && r.y == 0 && r.z == 0 && r.w == 0)
            failArgument(op, "`d[" + std::to_string(i) + "]` has a zero real part (no rotation to normalise to)");
    }
}

}  // namespace quatvk::detail
