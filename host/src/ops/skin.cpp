// GPU skinning (quatvk/skin.hpp; shaders/skin_fast.comp, the fast data path: 4 vertices an
// invocation, texel loads, 64-bit stores; shaders/skin.comp, the plain one: a vertex an invocation,
// storage buffers). The bone transforms are turned into what the kernel reads here, in double,
// rounded to float32 once per call: for linear blend a 3 x 4 matrix [R | t] per bone (plain) or the
// unit quaternion and t (fast), for dual quaternion the unit dual quaternion. Characters go in
// groups (at most kGroupCharacters a group): each batch binds a chunk of the vertices, their
// influences and the group's bones once, and dispatches the chunk once per character, writing each
// character's rows of out. The fast kernel flags a non-finite result (a dual-quaternion blend with
// a zero real part writes NaN) in a word per dispatch; the results are scanned for the first one
// only where a word is set (the plain path always scans).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <vector>

#include "common/impl_access.hpp"
#include "common/skin_checks.hpp"
#include "cpu/detail.hpp"
#include "ops/elementwise.hpp"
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
/// rotTrans (the fast kernel's linear blend): the unit quaternion and (t, 0), 2 vec4 a bone, in
/// place of the 3 x 4 matrix.
std::vector<float> boneData(SkinMethod method, bool rotTrans, std::span<const float> transforms, std::size_t poses,
                            std::size_t bones, std::size_t block) {
    const bool matrix = method == SkinMethod::linear && !rotTrans;
    const std::size_t stride = matrix ? 12 : 8;
    std::vector<float> out((poses / bones) * block, 0.0f);
    for (std::size_t i = 0; i < poses; ++i) {
        const float* p = transforms.data() + i * kSkinPoseSize;
        const Quatd q = cpu::detail::normalized(Quatd{double(p[0]), double(p[1]), double(p[2]), double(p[3])});
        const double t[3] = {double(p[4]), double(p[5]), double(p[6])};
        float* o = out.data() + (i / bones) * block + (i % bones) * stride;
        if (rotTrans) {
            const double v[8] = {q.x, q.y, q.z, q.w, t[0], t[1], t[2], 0.0};
            for (int j = 0; j < 8; ++j) o[j] = float(v[j]);
        } else if (matrix) {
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

/// The first skinned point that is not finite, as an InvalidArgument naming it.
void scanSkinResults(const char* op, SkinMethod method, std::span<const Vec3> out, std::size_t V) {
    for (std::size_t item = 0; item < out.size(); ++item) {
        const Vec3& p = out[item];
        if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) continue;
        if (method == SkinMethod::dualQuaternion && std::isnan(p.x)) detail::failSkinBlend(op, item / V, item % V);
        detail::failSkinResult(op, item / V, item % V);
    }
}

struct SkinFastPush {
    std::uint32_t n, bone, clear;  // clear: the dispatch that zeroes the n flag words
};
static_assert(sizeof(SkinFastPush) == 12);

/// A chunk's last n % 4 vertices, padded to one group of 4 (indices 0, weights 0) and run as a
/// dispatch of their own per character; their results come back into `result` (a stride per
/// character) and are copied into out after the batch.
struct SkinTail {
    std::size_t first = 0, count = 0;
    std::vector<Vec3> result;
};

/// The fast path (skin_fast.comp): the skinned points into out; whether a dispatch flagged a
/// non-finite one.
bool skinFast(Context::Impl& m, SkinMethod method, const SkinRig& rig, const std::vector<float>& bones, std::size_t C,
              std::size_t blockBytes, vk::PlanLimits L, std::span<Vec3> out) {
    const std::size_t V = rig.vertices.size(), K = rig.influences;
    const std::vector<VkDescriptorType> layout = {
        VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER,
        VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER,
        VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,       VK_DESCRIPTOR_TYPE_STORAGE_BUFFER};
    vk::Kernel& k =
        m.kernel(vk::ShaderId::skin_fast, layout, kWorkgroup, {std::int32_t(K), method == SkinMethod::linear ? 0 : 1});
    L.itemMultiple = 4;  // chunks of whole groups: every stream's chunk starts on a texel
    vk::Slots slots(m);
    slots.beginCall();
    vk::BatchRing ring(m);
    const vk::PlanLimits planned = ring.plan(L);
    const std::uint32_t ik = std::uint32_t(4 * K);
    const std::size_t flagStride = std::size_t(L.offsetAlignment / 4);  // words: a dispatch's own bytes
    const std::size_t tailStride = std::size_t((48 + L.offsetAlignment - 1) / L.offsetAlignment * L.offsetAlignment);
    bool flagged = false;
    auto overlaps = [&](const void* p, std::size_t bytes) {
        const char *a = reinterpret_cast<const char*>(out.data()), *b = static_cast<const char*>(p);
        return bytes && a < b + bytes && b < a + out.size_bytes();
    };
    const bool alias = overlaps(rig.vertices.data(), rig.vertices.size_bytes()) ||
                       overlaps(rig.boneIndex.data(), rig.boneIndex.size_bytes()) ||
                       overlaps(rig.boneWeight.data(), rig.boneWeight.size_bytes());
    for (std::size_t c0 = 0; c0 < C; c0 += kGroupCharacters) {
        const std::size_t nc = std::min(kGroupCharacters, C - c0);
        std::vector<std::uint32_t> perItem = {12, ik, ik};  // vertex, indices, weights, then out per character
        perItem.resize(3 + nc, 12);
        for (const vk::BatchPlan& bp : vk::planChunks(V, perItem, 4 * kWorkgroup, planned)) {
            vk::Batch& batch = ring.next(&slots);
            vk::Io& io = batch.io();
            const vk::Io::Input bv = io.caller(rig.vertices.data() + bp.first, bp.count * 12, true, L.offsetAlignment);
            const vk::Io::Input bi =
                io.caller(rig.boneIndex.data() + bp.first * K, bp.count * K * 4, true, L.offsetAlignment);
            const vk::Io::Input bw =
                io.caller(rig.boneWeight.data() + bp.first * K, bp.count * K * 4, true, L.offsetAlignment);
            const vk::Buffer& bb = io.in(bones.data() + c0 * (blockBytes / 4), nc * blockBytes, true, true);
            // Results straight into the caller's memory where the device can import it (and out
            // overlaps no input), else read back.
            std::vector<vk::Io::Input> bo(nc);
            for (std::size_t c = 0; c < nc; ++c) {
                Vec3* dst = out.data() + (c0 + c) * V + bp.first;
                VkDeviceSize off = 0;
                const vk::Buffer* b = alias ? nullptr : io.importOutput(dst, bp.count * 12, L.offsetAlignment, off);
                bo[c] = b ? vk::Io::Input{b, off} : vk::Io::Input{&io.out(bp.count * 12, dst), 0};
            }
            // The tails' padded inputs (uploaded before the first dispatch) and result buffers.
            auto tailsHeld = std::make_shared<std::vector<SkinTail>>();
            std::vector<const vk::Buffer*> tailIn, tailOut;
            std::size_t dispatches = 0;
            for (const vk::Chunk& ch : bp.chunks) {
                const std::size_t rem = ch.count % 4, first = ch.first + ch.count - rem;
                dispatches += nc * ((ch.count >= 4 ? 1 : 0) + (rem ? 1 : 0));
                if (!rem) continue;
                SkinTail& t = tailsHeld->emplace_back();
                t.first = first, t.count = rem;
                t.result.resize(nc * tailStride / 12 + 1);
                std::vector<float> pad(12 + 8 * K, 0.0f);
                std::memcpy(pad.data(), rig.vertices.data() + first, rem * 12);
                std::memcpy(pad.data() + 12, rig.boneIndex.data() + first * K, rem * K * 4);
                std::memcpy(pad.data() + 12 + 4 * K, rig.boneWeight.data() + first * K, rem * K * 4);
                tailIn.push_back(&io.in(pad.data(), 12 * 4, true));
                tailIn.push_back(&io.in(pad.data() + 12, 16 * K, true));
                tailIn.push_back(&io.in(pad.data() + 12 + 4 * K, 16 * K, true));
                tailOut.push_back(&io.out(nc * tailStride, t.result.data()));
            }
            // The flag words, read back into `flags`, kept until the batch's then() has read them.
            // Cleared in the mapped memory on a direct, host-coherent device, else by a dispatch.
            auto flagsHeld = std::make_shared<std::vector<std::uint32_t>>(dispatches * flagStride, 0);
            std::vector<std::uint32_t>& flags = *flagsHeld;
            vk::Buffer& bf = io.out(flags.size() * 4, flags.data());
            const bool hostClear = m.dev.direct && bf.mapped && bf.coherent;
            if (hostClear) std::memset(bf.mapped, 0, flags.size() * 4);
            const VkBufferView vb = batch.texelView(bb, 0, nc * blockBytes);
            std::size_t di = 0;
            auto run = [&](VkBufferView vv, VkBufferView vi, VkBufferView vw, vk::Range o, std::size_t c,
                           std::size_t n) {
                const VkBufferView views[4] = {vv, vi, vw, vb};
                const vk::Range r[2] = {o, {&bf, di * flagStride * 4, 4}};
                const SkinFastPush pc{std::uint32_t(n), std::uint32_t(c * blockBytes / 16), 0};
                batch.dispatch(k, r, &pc, sizeof pc, std::uint32_t((n + 4 * kWorkgroup - 1) / (4 * kWorkgroup)), views);
                ++di;
            };
            std::size_t ti = 0;
            for (const vk::Chunk& ch : bp.chunks) {
                const std::size_t local = ch.first - bp.first, full = ch.count - ch.count % 4;
                if (di == 0 && !hostClear) {  // clear the batch's flag words on the device
                    const VkBufferView views[4] = {vb, vb, vb, vb};
                    const vk::Range r[2] = {{&bf, 0, flags.size() * 4}, {&bf, 0, flags.size() * 4}};
                    const SkinFastPush pc{std::uint32_t(flags.size()), 0, 1};
                    batch.dispatch(k, r, &pc, sizeof pc, std::uint32_t((flags.size() + kWorkgroup - 1) / kWorkgroup),
                                   views);
                    batch.barrier();
                }
                if (full) {
                    const VkBufferView vv = batch.texelView(*bv.buffer, bv.offset + local * 12, full * 12);
                    const VkBufferView vi = batch.texelView(*bi.buffer, bi.offset + local * K * 4, full * K * 4);
                    const VkBufferView vw = batch.texelView(*bw.buffer, bw.offset + local * K * 4, full * K * 4);
                    for (std::size_t c = 0; c < nc; ++c)
                        run(vv, vi, vw, {bo[c].buffer, bo[c].offset + local * 12, full * 12}, c, full);
                }
                if (ch.count % 4) {
                    const VkBufferView vv = batch.texelView(*tailIn[3 * ti], 0, 48);
                    const VkBufferView vi = batch.texelView(*tailIn[3 * ti + 1], 0, 16 * K);
                    const VkBufferView vw = batch.texelView(*tailIn[3 * ti + 2], 0, 16 * K);
                    for (std::size_t c = 0; c < nc; ++c)
                        run(vv, vi, vw, {tailOut[ti], c * tailStride, 48}, c, ch.count % 4);
                    ++ti;
                }
            }
            batch.then([flagsHeld, tailsHeld, flagStride, tailStride, nc, c0, V, out, &flagged] {
                for (std::size_t d = 0; d < flagsHeld->size(); d += flagStride) flagged = flagged || (*flagsHeld)[d];
                for (const SkinTail& t : *tailsHeld)
                    for (std::size_t c = 0; c < nc; ++c)
                        std::memcpy(out.data() + (c0 + c) * V + t.first,
                                    reinterpret_cast<const char*>(t.result.data()) + c * tailStride, t.count * 12);
            });
            ring.submit();
        }
    }
    ring.drain();
    return flagged;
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
    const std::size_t plainBoneBytes = B * (method == SkinMethod::linear ? 48 : 32);
    if (plainBoneBytes > L.maxBindingBytes)
        detail::failArgument(op, "B = " + std::to_string(B) +
                                     " bones are more than one storage binding of this device holds (" +
                                     std::to_string(L.maxBindingBytes / (plainBoneBytes / B)) + ")");
    auto padded = [&L](std::size_t bytes) {
        return (bytes + L.offsetAlignment - 1) / L.offsetAlignment * L.offsetAlignment;
    };
    // The fast kernel reads 2 texels a bone for either method (linear blend: q and t; it rotates by q).
    const bool fast =
        ops::elementwiseFast(m) && std::min(C, kGroupCharacters) * padded(B * 32) <= vk::texelViewBytes(m);
    const std::size_t boneBytes = fast ? B * 32 : plainBoneBytes, blockBytes = padded(boneBytes);
    const std::vector<float> bones =
        boneData(method, fast && method == SkinMethod::linear, transforms, C * B, B, blockBytes / 4);
    const std::size_t groupBytes = std::min(C, kGroupCharacters) * blockBytes + 4 * L.offsetAlignment;
    auto leaveBones = [groupBytes](vk::PlanLimits& l) {
        l.maxBatchBytes = l.maxBatchBytes > 2 * groupBytes ? l.maxBatchBytes - groupBytes : l.maxBatchBytes / 2;
    };
    if (fast) {
        vk::PlanLimits T = vk::limits(m, vk::Binding::texel);
        T.offsetAlignment = std::max<std::uint64_t>(T.offsetAlignment, 16);
        leaveBones(T);
        if (skinFast(m, method, rig, bones, C, blockBytes, T, out)) scanSkinResults(op, method, out, V);
        return;
    }
    leaveBones(L);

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
    scanSkinResults(op, method, out, V);
}

}  // namespace quatvk::gpu
