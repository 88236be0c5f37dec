// Reduction of rotations by symmetry (scipy's Rotation.reduce): for each rotation p, the pair
// (l, r) of left[] x right[] that maximises |w| of the Hamilton product l p r (the scalar part:
// |w| = cos(angle / 2), so the pair that brings p closest to the identity), its product and the
// two indices. The GPU path (quatvk::gpu, float32, shaders/reduce_rotations.comp: one invocation
// per p looping over every pair) and the double CPU reference (quatvk::cpu) share the semantics:
//
//  - Inputs are normalised first: p, every l and every r may have any finite non-zero norm, and
//    the result is the unit quaternion of l/|l| p/|p| r/|r| with the canonical sign (w > 0, or for
//    w == 0 the first non-zero of x, y, z positive).
//  - Ties: the chosen pair is the FIRST in l-major order (index i * |right| + j for left[i],
//    right[j]) whose |w| is within kReduceTieTol of the largest |w| over all pairs. Pairs that
//    give the same rotation (symmetric inputs: a group on both sides, p on the boundary of a
//    fundamental region) thus come out the same on both paths. The GPU (float32 arithmetic, |w|
//    off by up to a few 1e-7) and the CPU (double) choose the same pair wherever no pair's |w| lies
//    within float32 rounding of (largest - kReduceTieTol); elsewhere both choices are pairs whose
//    |w| is within kReduceTieTol (plus rounding) of the largest.
//  - left and right must hold at least one quaternion each (pass the identity for "none") and at
//    most kReduceMaxPairs pairs together (|left| * |right|); p may be empty. out has p.size()
//    elements; leftIndex and rightIndex each have p.size() elements or none (not wanted).
//  - A NaN, an infinity or an all-zero quaternion in p, left or right is an InvalidArgument naming
//    the argument and the index (both paths; nothing is written).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "quatvk/context.hpp"
#include "quatvk/types.hpp"

namespace quatvk {

/// Ties of reduceRotations: pairs whose |w| is within this of the largest count as tied (the first
/// in l-major order wins). Above twice the float32 error of |w| on the GPU path (a few 1e-7 for
/// unit inputs), so that exact ties stay ties there.
inline constexpr double kReduceTieTol = 2e-6;
/// reduceRotations: at most this many (l, r) pairs, |left| * |right| (each GPU invocation loops
/// over all of them; scipy's largest group, the icosahedral, on both sides is 3600).
inline constexpr std::size_t kReduceMaxPairs = std::size_t(1) << 20;

}  // namespace quatvk

namespace quatvk::cpu {

/// See the header comment. Double arithmetic for float and double spans.
template <class T>
void reduceRotations(std::span<const QuatT<T>> p, std::span<const QuatT<T>> left, std::span<const QuatT<T>> right,
                     std::span<QuatT<T>> out, std::span<std::uint32_t> leftIndex = {},
                     std::span<std::uint32_t> rightIndex = {});

}  // namespace quatvk::cpu

namespace quatvk::gpu {

/// See the header comment. One dispatch per chunk of p; left and right are normalised on the host
/// (double, rounded to float32) and read by every invocation.
void reduceRotations(Context& ctx, std::span<const Quat> p, std::span<const Quat> left, std::span<const Quat> right,
                     std::span<Quat> out, std::span<std::uint32_t> leftIndex = {},
                     std::span<std::uint32_t> rightIndex = {});

}  // namespace quatvk::gpu
