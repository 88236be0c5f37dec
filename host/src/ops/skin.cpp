// GPU skinning (quatvk/skin.hpp; shaders/skin.comp: one invocation per (character, vertex)). The
// bone transforms are turned into what the kernel reads here, in double, rounded to float32 once
// per call: a 3 x 4 matrix [R | t] per bone (linear blend) or the unit dual quaternion (dual
// quaternion). Characters go in groups (at most kGroupCharacters a group): each batch binds a
// chunk of the vertices, their influences and the group's bones once, and dispatches the chunk
// once per character, writing each character's rows of out. The results are scanned for
// non-finite points afterwards (a dual-quaternion blend with a zero real part writes NaN).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "common/impl_access.hpp"
#include "common/skin_checks.hpp"
#include "cpu/detail.hpp"
#include "quatvk/skin.hpp"
#include "vk/vk.hpp"

namespace quatvk::gpu {
namespace {

constexpr std::uint32_t kWorkgroup = 64;
constexpr std::size_t kGroupCharacters = 64;

struct SkinPush {
    std::uint32_t n, k, method;
};
static_assert(sizeof(SkinPush) == 12);

/// The kernel's bones of every transform: `stride` vec4 (16 bytes) per bone, bones of character c
/// starting at c * block floats (block: the character's bones padded to the binding alignment).
std::vector<float> boneData(SkinMethod method, std::span<const float> transforms, std::size_t poses, std::size_t bones,
                            std::size_t block) {
    const std::size_t stride = method == SkinMethod::linear ? 12 : 8;
    std::vector<float> out((poses / bones) * block, 0.0f);
    for (std::size_t i = 0; i < poses; ++i) {
        const float* p = transforms.data() + i * kSkinPoseSize;
        const Quatd q = cpu::detail::normalized(Quatd{double(p[0]), double(p[1]), double(p[2]), double(p[3])});
        const double t[3] = {double(p[4]), double(p[5]), double(p[6])};
        float* o = out.data() + (i / bones) * block + (i % bones) * stride;
        if (method == SkinMethod::linear) {
            const Mat3d m = cpu::detail::quatToMatrix(q);
            for (int r = 0; r < 3; ++r) {
                for (int c = 0; c < 3; ++c) o[4 * r + c] = float(m(r, c));
                o[4 * r + 3] = float(t[r]);
            }
        } else {
            const Quatd d = cpu::detail::scale(cpu::detail::mul(Quatd{t[0], t[1], t[2], 0.0}, q), 0.5);
            const double v[8] = {q.x, q.y, q.z, q.w, d.x, d.y, d.z, d.w};
            for (int j = 0; j < 8; ++j) o[j] = float(v[j]);
        }
    }
    return out;
}

}  // namespace

void skin(Context& ctx, SkinMethod method, const SkinRig& rig, std::span<const float> transforms, std::span<Vec3> out) {
    const char* op = "skin";
    const std::size_t C = detail::checkSkinSizes(op, rig, transforms.size(), out.size());
    detail::checkSkinValues(op, rig, transforms);
    Context::Impl& m = detail::implOf(ctx);
    m.beginCall();
    const std::size_t V = rig.vertices.size(), K = rig.influences, B = rig.bones;
    if (V == 0 || C == 0) return;
    vk::PlanLimits L = vk::limits(m, vk::Binding::storage);
    L.offsetAlignment = std::max<std::uint64_t>(L.offsetAlignment, 16);
    const std::size_t boneBytes = B * (method == SkinMethod::linear ? 48 : 32);
    if (boneBytes > L.maxBindingBytes)
        detail::failArgument(op, "B = " + std::to_string(B) +
                                     " bones are more than one storage binding of this device holds (" +
                                     std::to_string(L.maxBindingBytes / (boneBytes / B)) + ")");
    const std::size_t blockBytes = (boneBytes + L.offsetAlignment - 1) / L.offsetAlignment * L.offsetAlignment;
    const std::vector<float> bones = boneData(method, transforms, C * B, B, blockBytes / 4);
    const std::size_t groupBytes = std::min(C, kGroupCharacters) * blockBytes + 4 * L.offsetAlignment;
    L.maxBatchBytes = L.maxBatchBytes > 2 * groupBytes ? L.maxBatchBytes - groupBytes : L.maxBatchBytes / 2;

    const std::vector<VkDescriptorType> layout(5, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER);
    vk::Kernel& k = m.kernel(vk::ShaderId::skin, layout, kWorkgroup);
    vk::Slots slots(m);
    slots.beginCall();
    vk::BatchRing ring(m);
    const vk::PlanLimits planned = ring.plan(L);
    const std::uint32_t ik = std::uint32_t(4 * K);
    for (std::size_t c0 = 0; c0 < C; c0 += kGroupCharacters) {
        const std::size_t nc = std::min(kGroupCharacters, C - c0);
        std::vector<std::uint32_t> perItem = {12, ik, ik};  // vertex, indices, weights, then out per character
        perItem.resize(3 + nc, 12);
        for (const vk::BatchPlan& bp : vk::planChunks(V, perItem, kWorkgroup, planned)) {
            vk::Batch& batch = ring.next(&slots);
            vk::Io& io = batch.io();
            const vk::Io::Input bv = io.caller(rig.vertices.data() + bp.first, bp.count * 12, false, L.offsetAlignment);
            const vk::Io::Input bi =
                io.caller(rig.boneIndex.data() + bp.first * K, bp.count * K * 4, false, L.offsetAlignment);
            const vk::Io::Input bw =
                io.caller(rig.boneWeight.data() + bp.first * K, bp.count * K * 4, false, L.offsetAlignment);
            const vk::Buffer& bb = io.in(bones.data() + c0 * (blockBytes / 4), nc * blockBytes, false, true);
            std::vector<const vk::Buffer*> bo(nc);
            for (std::size_t c = 0; c < nc; ++c) bo[c] = &io.out(bp.count * 12, out.data() + (c0 + c) * V + bp.first);
            for (const vk::Chunk& ch : bp.chunks) {
                const std::size_t local = ch.first - bp.first;
                for (std::size_t c = 0; c < nc; ++c) {
                    const vk::Range r[5] = {{bv.buffer, bv.offset + local * 12, ch.count * 12},
                                            {bi.buffer, bi.offset + local * K * 4, ch.count * K * 4},
                                            {bw.buffer, bw.offset + local * K * 4, ch.count * K * 4},
                                            {&bb, c * blockBytes, boneBytes},
                                            {bo[c], local * 12, ch.count * 12}};
                    const SkinPush pc{std::uint32_t(ch.count), std::uint32_t(K),
                                      method == SkinMethod::linear ? 0u : 1u};
                    batch.dispatch(k, r, &pc, sizeof pc, std::uint32_t((ch.count + kWorkgroup - 1) / kWorkgroup));
                }
            }
            ring.submit();
        }
    }
    ring.drain();
    for (std::size_t item = 0; item < C * V; ++item) {
        const Vec3& p = out[item];
        if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) continue;
        if (method == SkinMethod::dualQuaternion && std::isnan(p.x)) detail::failSkinBlend(op, item / V, item % V);
        detail::failSkinResult(op, item / V, item % V);
    }
}

}  // namespace quatvk::gpu
