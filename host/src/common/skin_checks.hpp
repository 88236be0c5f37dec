// Argument checks of skin (quatvk/skin.hpp), shared by the GPU (ops/skin.cpp) and CPU
// (cpu/skin.cpp) entry points and the Python binding (which passes its own argument names), in
// the message style of common/checks.hpp. Internal.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "common/checks.hpp"
#include "quatvk/skin.hpp"
#include "quatvk/types.hpp"

namespace quatvk::detail {

/// The names messages give the arguments (the C++ names by default).
struct SkinArgNames {
    const char* vertices = "vertices";
    const char* indices = "boneIndex";
    const char* weights = "boneWeight";
    const char* transforms = "transforms";
};

inline std::string skinNumber(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.9g", v);
    return b;
}

/// Characters of a skinning call (transforms.size() / (7 B)); checks K, B and every size.
template <class T>
std::size_t checkSkinSizes(const char* op, const SkinRigT<T>& rig, std::size_t transformValues, std::size_t outSize,
                           const SkinArgNames& n = {}) {
    if (rig.influences == 0 || rig.influences > kSkinMaxInfluences)
        failArgument(op, "influences per vertex K = " + std::to_string(rig.influences) + " must be 1 to " +
                             std::to_string(kSkinMaxInfluences));
    if (rig.bones == 0) failArgument(op, "bones per character B = 0: at least one bone is needed");
    const std::size_t v = rig.vertices.size(), vk = v * rig.influences;
    checkSize(op, n.indices, rig.boneIndex.size(), vk, "vertices x influences");
    checkSize(op, n.weights, rig.boneWeight.size(), vk, "vertices x influences");
    const std::size_t per = kSkinPoseSize * rig.bones;
    if (transformValues % per != 0)
        failArgument(op, std::string("`") + n.transforms + "` has " + std::to_string(transformValues) +
                             " numbers, not a multiple of 7 x B = " + std::to_string(per) +
                             " (characters x bones x [x, y, z, w, tx, ty, tz])");
    const std::size_t c = transformValues / per;
    checkSize(op, "out", outSize, c * v, "characters x vertices");
    return c;
}

/// Every value of a skinning call: transforms, vertices, then the influences row by row.
template <class T>
void checkSkinValues(const char* op, const SkinRigT<T>& rig, std::span<const T> transforms,
                     const SkinArgNames& n = {}) {
    const std::size_t poses = transforms.size() / kSkinPoseSize, B = rig.bones, K = rig.influences;
    for (std::size_t i = 0; i < poses; ++i) {
        const T* p = transforms.data() + i * kSkinPoseSize;
        bool finite = true;
        for (std::size_t j = 0; j < kSkinPoseSize; ++j) finite = finite && std::isfinite(p[j]);
        const bool zero = p[0] == T(0) && p[1] == T(0) && p[2] == T(0) && p[3] == T(0);
        if (!finite || zero) {
            std::string vals;
            for (std::size_t j = 0; j < kSkinPoseSize; ++j) vals += (j ? ", " : "") + skinNumber(double(p[j]));
            failArgument(op, std::string("`") + n.transforms + "[" + std::to_string(i) + "]` (character " +
                                 std::to_string(i / B) + ", bone " + std::to_string(i % B) + ") = (" + vals +
                                 ") is not a bone transform (" + (!finite ? "NaN or infinite" : "zero quaternion") +
                                 ")");
        }
    }
    for (std::size_t i = 0; i < rig.vertices.size(); ++i) {
        const Vec3T<T>& v = rig.vertices[i];
        if (!(std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z)))
            failArgument(op, std::string("`") + n.vertices + "[" + std::to_string(i) + "]` = (" +
                                 skinNumber(double(v.x)) + ", " + skinNumber(double(v.y)) + ", " +
                                 skinNumber(double(v.z)) + ") is NaN or infinite");
    }
    for (std::size_t i = 0; i < rig.vertices.size(); ++i) {
        double sum = 0;
        for (std::size_t k = 0; k < K; ++k) {
            const std::uint32_t b = rig.boneIndex[i * K + k];
            const T w = rig.boneWeight[i * K + k];
            if (b >= B)
                failArgument(op, std::string("`") + n.indices + "[" + std::to_string(i) + ", " + std::to_string(k) +
                                     "]` = " + std::to_string(b) + " is not a bone (B = " + std::to_string(B) + ")");
            if (!std::isfinite(w))
                failArgument(op, std::string("`") + n.weights + "[" + std::to_string(i) + ", " + std::to_string(k) +
                                     "]` = " + skinNumber(double(w)) + " is NaN or infinite");
            sum += double(w);
        }
        if (!(std::fabs(sum - 1.0) <= kSkinWeightSumTol))
            failArgument(op, std::string("`") + n.weights + "[" + std::to_string(i) + "]` sums to " + skinNumber(sum) +
                                 ", not 1 (within " + skinNumber(kSkinWeightSumTol) + ")");
    }
}

/// The dual-quaternion blend of a vertex whose real part sums to zero.
[[noreturn]] inline void failSkinBlend(const char* op, std::size_t character, std::size_t vertex,
                                       const SkinArgNames& n = {}) {
    failArgument(op, std::string("the dual-quaternion blend of `") + n.vertices + "[" + std::to_string(vertex) +
                         "]` for character " + std::to_string(character) +
                         " has a zero real part (the weights cancel): no rotation");
}

/// A skinned point that is not finite (float32 overflow of large inputs; on the GPU path also a
/// dual-quaternion blend with a zero real part).
[[noreturn]] inline void failSkinResult(const char* op, std::size_t character, std::size_t vertex,
                                        const SkinArgNames& n = {}) {
    failArgument(op, std::string("the skinned point of `") + n.vertices + "[" + std::to_string(vertex) +
                         "]` for character " + std::to_string(character) +
                         " is not finite (the inputs overflow float32, or a dual-quaternion blend has a zero real "
                         "part)");
}

}  // namespace quatvk::detail
