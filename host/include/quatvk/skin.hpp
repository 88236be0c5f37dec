// Skinning of characters: linear-blend (LBS) and dual-quaternion (DQS, Kavan et al. 2007) skinning
// of V vertices, each with K (1 <= K <= kSkinMaxInfluences) influences (bone index, weight), by B
// bone transforms per character, for C characters in one call. The GPU path (quatvk::gpu, float32,
// shaders/skin.comp: one invocation per (character, vertex)) and the double CPU reference
// (quatvk::cpu) share the semantics:
//
//  - vertices: V points. boneIndex, boneWeight: V x K, row-major (vertex i's influences are
//    [i * K, i * K + K)). transforms: C x B bone transforms in the pose layout, 7 numbers each:
//    x, y, z, w (a quaternion of any finite non-zero norm, normalised first), tx, ty, tz (the
//    translation): a bone moves p to R p + t. C = transforms.size() / (7 B). out: C x V points,
//    character-major (character c's vertex i at c * V + i).
//  - linear: p' = sum_k w_k (R_k v + t_k).
//  - dualQuaternion: each influence's unit dual quaternion (q_k, 0.5 (t_k, 0) q_k) is negated
//    where the real-part dot product with the vertex's FIRST influence (column 0, whatever its
//    weight) is negative (exactly 0: kept as it is); the dual quaternions are summed with the
//    weights, divided by the norm of the summed real part, and applied to v.
//  - Weights are used as given (not renormalised); each row must sum to 1 within
//    kSkinWeightSumTol (summed in double).
//  - Bad input is an InvalidArgument naming the argument and the row (both paths; nothing is
//    written): a weight row whose sum is off, a NaN or infinite weight, a bone index >= B, a zero,
//    NaN or infinite quaternion or a non-finite translation in a transform, a NaN or infinite
//    vertex; K = 0 or > kSkinMaxInfluences, B = 0, sizes that do not match. A dual-quaternion
//    blend whose real part sums to zero (weights that cancel) has no rotation: an InvalidArgument
//    naming the character and the vertex (found after the computation on the GPU path; out is then
//    written up to it).
//  - Accuracy of the GPU path: kSkinRelTol (tolerances.hpp) x max(1, |p|) per point, against the
//    double reference, for vertices and translations no larger than the result's magnitude.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "quatvk/context.hpp"
#include "quatvk/tolerances.hpp"
#include "quatvk/types.hpp"

namespace quatvk {

/// Influences per vertex at most (K of a skinning call).
inline constexpr std::size_t kSkinMaxInfluences = 8;
/// Each vertex's weights must sum to 1 within this (the sum taken in double).
inline constexpr double kSkinWeightSumTol = 1e-5;
/// Numbers per bone transform (x, y, z, w, tx, ty, tz).
inline constexpr std::size_t kSkinPoseSize = 7;

enum class SkinMethod {
    linear,          ///< linear-blend skinning
    dualQuaternion,  ///< dual-quaternion skinning (Kavan et al. 2007)
};

/// The rig of a skinning call: V vertices, V x K influences, B bones per character.
template <class T> struct SkinRigT {
    std::span<const Vec3T<T>> vertices;
    std::span<const std::uint32_t> boneIndex;  ///< V x K
    std::span<const T> boneWeight;             ///< V x K
    std::size_t influences = 0;                ///< K
    std::size_t bones = 0;                     ///< B
};
using SkinRig = SkinRigT<float>;

}  // namespace quatvk

namespace quatvk::cpu {

/// See the header comment. Double arithmetic for float and double data.
template <class T>
void skin(SkinMethod method, const SkinRigT<T>& rig, std::span<const T> transforms, std::span<Vec3T<T>> out);

}  // namespace quatvk::cpu

namespace quatvk::gpu {

/// See the header comment. The bone transforms are normalised on the host (double, rounded to
/// float32 once: a 3 x 4 matrix per bone for linear, the unit dual quaternion for dualQuaternion);
/// the vertices are dispatched in chunks, one character after another.
void skin(Context& ctx, SkinMethod method, const SkinRig& rig, std::span<const float> transforms, std::span<Vec3> out);

}  // namespace quatvk::gpu
