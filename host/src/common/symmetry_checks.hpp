// Argument checks of reduceRotations (quatvk/symmetry.hpp), shared by the GPU (ops/reduce_rotations.cpp)
// and CPU (cpu/reduce_rotations.cpp) entry points, in the message style of common/checks.hpp. Internal.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "common/checks.hpp"
#include "quatvk/symmetry.hpp"
#include "quatvk/types.hpp"

namespace quatvk::detail {

/// Throws InvalidArgument naming `arg` and the index of its first NaN, infinite or all-zero
/// quaternion (float32 components are checked as they are: a finite float is fine at any size).
template <class T> void checkReduceQuats(const char* op, const char* arg, std::span<const QuatT<T>> q) {
    for (std::size_t i = 0; i < q.size(); ++i) {
        const QuatT<T>& a = q[i];
        const bool finite = std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z) && std::isfinite(a.w);
        if (!finite || (a.x == T(0) && a.y == T(0) && a.z == T(0) && a.w == T(0)))
            failArgument(op, std::string("`") + arg + "[" + std::to_string(i) + "]` = (" + std::to_string(double(a.x)) +
                                 ", " + std::to_string(double(a.y)) + ", " + std::to_string(double(a.z)) + ", " +
                                 std::to_string(double(a.w)) + ") is not a rotation (" +
                                 (finite ? "all zero" : "NaN or infinite") + ")");
    }
}

/// Sizes and values of one reduceRotations call.
template <class T>
void checkReduce(const char* op, std::span<const QuatT<T>> p, std::span<const QuatT<T>> left,
                 std::span<const QuatT<T>> right, std::size_t outSize, std::size_t leftIndexSize,
                 std::size_t rightIndexSize) {
    if (left.empty()) failArgument(op, "`left` is empty: at least one rotation is needed (the identity for none)");
    if (right.empty()) failArgument(op, "`right` is empty: at least one rotation is needed (the identity for none)");
    if (left.size() > kReduceMaxPairs / right.size())
        failArgument(op, "`left` x `right` has " + std::to_string(left.size()) + " x " + std::to_string(right.size()) +
                             " pairs, more than kReduceMaxPairs = " + std::to_string(kReduceMaxPairs));
    checkSize(op, "out", outSize, p.size(), "one per rotation of p");
    if (leftIndexSize) checkSize(op, "leftIndex", leftIndexSize, p.size(), "one per rotation of p, or none");
    if (rightIndexSize) checkSize(op, "rightIndex", rightIndexSize, p.size(), "one per rotation of p, or none");
    checkReduceQuats(op, "left", left);
    checkReduceQuats(op, "right", right);
    checkReduceQuats(op, "p", p);
}

}  // namespace quatvk::detail
