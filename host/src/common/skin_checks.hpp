// Argument checks of skin (quatvk/skin.hpp), shared by the GPU (ops/skin.cpp) and CPU
// (cpu/skin.cpp) entry points and the Python binding (which passes its own argument names), in
// the message style of common/checks.hpp. Internal.
#pragma once

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <type_traits>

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

/// Whether every vertex is finite and every influence row has its indices below B and its weights
/// summing (in double, as below) to 1 within kSkinWeightSumTol: one pass without branches, so
/// that the call with good input pays for no more (a NaN or infinite weight makes its sum fail).
/// Where it fails, checkSkinValues's loops find and name the first bad value.
template <class T, std::size_t K> bool skinRowsPass(const SkinRigT<T>& rig) {
    using Bits = std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>;
    constexpr Bits kAbs = ~Bits(0) >> 1, kExp = sizeof(T) == 4 ? Bits(0x7f800000u) : Bits(0x7ff0000000000000ull);
    const std::size_t V = rig.vertices.size(), B = rig.bones;
    Bits top = 0;
    for (const Vec3T<T>& v : rig.vertices)
        top = std::max({top, Bits(std::bit_cast<Bits>(v.x) & kAbs), Bits(std::bit_cast<Bits>(v.y) & kAbs),
                        Bits(std::bit_cast<Bits>(v.z) & kAbs)});
    const std::uint32_t* idx = rig.boneIndex.data();
    const T* w = rig.boneWeight.data();
    std::uint32_t bmax = 0;
    bool ok = true;
    for (std::size_t i = 0; i < V; ++i) {
        double sum = 0;
        for (std::size_t k = 0; k < K; ++k) {
            bmax = std::max(bmax, idx[i * K + k]);
            sum += double(w[i * K + k]);
        }
        ok &= std::fabs(sum - 1.0) <= kSkinWeightSumTol;
    }
    return ok && top < kExp && (V == 0 || bmax < B);
}

template <class T> bool skinRowsPass(const SkinRigT<T>& rig) {
    switch (rig.influences) {
        case 1: return skinRowsPass<T, 1>(rig);
        case 2: return skinRowsPass<T, 2>(rig);
        case 3: return skinRowsPass<T, 3>(rig);
        case 4: return skinRowsPass<T, 4>(rig);
        case 5: return skinRowsPass<T, 5>(rig);
        case 6: return skinRowsPass<T, 6>(rig);
        case 7: return skinRowsPass<T, 7>(rig);
        case 8: return skinRowsPass<T, 8>(rig);
        default: return false;
    }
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
    if (skinRowsPass(rig)) return;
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
