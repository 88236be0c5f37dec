// GPU SLERP / NLERP (shaders/slerp_pairs.comp: ShaderIds slerp, slerp_plain). Semantics: quatvk/slerp.hpp.
//
// Two kernel variants (docs/design/elementwise.md, "Which variant runs"): the fast one reads its inputs through RGBA32F
// storage texel buffers and writes u64vec2 (needs shaderInt64), the plain one uses storage buffers only. Both handle 4
// items per invocation; t (or the query times) of a trailing partial group of 4 travel in the push constants, so the
// caller's arrays are uploaded as they are (no padded copies). lavapipe runs both sides of every branch, so the
// extrapolation code (t outside [0, 1]) is a specialization constant, switched on only for chunks that need it. The
// pairs kernels also flag unusable inputs (NaN / infinite / all-zero q0 or q1, non-finite t): one word per chunk, read
// back with the results, reported as Context::lastInputFlag. The same word reports the t scans (a t outside [0, 1]:
// the chunk runs again with the extrapolation code; a t beyond +-kSlerpMaxT: the host's range check runs to name it),
// so that the host reads t only where the kernel raised one (per-item t; else the host scans t first).
#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <memory>
#include <vector>

#include "common/checks.hpp"
#include "ops/slerp_common.hpp"
#include "ops/slerp_internal.hpp"
#include "quatvk/slerp.hpp"
#include "vk/vk.hpp"

namespace quatvk::ops {
namespace {

/// PairsPush::bcast bit 3: the dispatch that clears the flag words (shaders/slerp_pairs.comp).
constexpr std::uint32_t kInitFlags = 8;

struct PairsPush {
    std::uint32_t n, bcast;
    float tconst;
    std::uint32_t maxT;  ///< kMaxTBits
    float tail[4];
};
static_assert(sizeof(PairsPush) == 32);

/// Flag word bits (shaders/slerp_pairs.comp): an unusable input, a t outside [0, 1] (or NaN), a t
/// outside +-kSlerpMaxT (or NaN).
constexpr std::uint32_t kFlagUnusable = 1, kFlagExtrapolate = 2, kFlagRange = 4;
/// The push constant's maxT: float(kSlerpMaxT) in bits.
constexpr std::uint32_t kMaxTBits = std::bit_cast<std::uint32_t>(float(kSlerpMaxT));

/// Which chunks of a pass run the EXTRAP kernel: none (the kernel flags those that need it), those
/// whose t the host finds outside [0, 1], all.
enum class Extrap { none, hostScan, all };
/// A chunk of a pass: its items and the flag word it reported.
struct ChunkFlags {
    std::size_t first, count;
    std::uint32_t bits;
};

/// Whether any t is outside [0, 1] or NaN (a loop the compiler vectorises).
bool anyOutside01(const float* t, std::size_t n) {
    bool bad = false;
    for (std::size_t i = 0; i < n; ++i) bad |= !(t[i] >= 0.0f && t[i] <= 1.0f);
    return bad;
}

}  // namespace

SlerpPath resolveSlerpPath(const Context::Impl& ctx, SlerpPath path) {
    if (path == SlerpPath::automatic) return ctx.dev.shaderInt64 ? SlerpPath::fast : SlerpPath::plain;
    if (path == SlerpPath::fast && !ctx.dev.shaderInt64)
        throw InvalidArgument("quatvk: the fast SLERP kernels need shaderInt64, which this device lacks");
    return path;
}

namespace {

/// One pass of the pairs kernels over out (n > 0 items; inputs broadcast as in slerpPairs). extrap:
/// which chunks run the EXTRAP kernel. Appends each chunk's first item, count and flag word to
/// `chunks`.
void pairsPass(Context::Impl& ctx, SlerpPath path, bool nlerp, std::span<const Quat> q0, std::span<const Quat> q1,
               std::span<const float> t, std::span<Quat> out, gpu::SlerpWorkspace* ws, Extrap extrap,
               std::vector<ChunkFlags>& chunks) {
    const std::size_t n = out.size();
    Context::Impl& m = ctx;
    std::unique_ptr<vk::Slots> own;
    vk::Slots& slots = slotsFor(ctx, ws, own);
    const bool fast = resolveSlerpPath(ctx, path) == SlerpPath::fast;
    // n == 1: every input counts as broadcast (the kernel reads element 0 either way).
    const bool b0 = q0.size() != n || n == 1, b1 = q1.size() != n || n == 1, bt = t.size() != n || n == 1;
    const std::uint32_t bcast = (b0 ? 1u : 0u) | (b1 ? 2u : 0u) | (bt ? 4u : 0u);

    std::vector<std::uint32_t> perItem{16};  // out
    if (!b0) perItem.push_back(16);
    if (!b1) perItem.push_back(16);
    if (!bt) perItem.push_back(4);
    std::uint64_t itemBytes = 0;
    for (auto b : perItem) itemBytes += b;
    vk::PlanLimits L = limitsFor(m, fast);
    // Whole-buffer texel views of a batch's inputs stay within maxTexelBufferElements.
    if (fast) L.maxBatchBytes = std::min<std::uint64_t>(L.maxBatchBytes, vk::texelViewBytes(m) / 16 * itemBytes);

    // Spec constants: OP (0 slerp, 1 nlerp), EXTRAP (the extrapolation code, only for chunks with a
    // t outside [0, 1]).
    auto kernel = [&](bool extrapolate) -> vk::Kernel& {
        std::vector<std::int32_t> spec{nlerp ? 1 : 0, extrapolate && !nlerp ? 1 : 0};
        return m.kernel(fast ? vk::ShaderId::slerp : vk::ShaderId::slerp_plain, kWorkgroup, spec);
    };

    // Each batch adds its device time to this thread's figures (Context::lastDeviceTimeNs).
    // Input flag (Context::lastInputFlag): each chunk ORs its own word (binding 4), at a multiple
    // of the offset alignment so that no two dispatches touch the same bytes, read back with the
    // results. The words are cleared before the chunks run: in the mapped memory on a direct,
    // host-coherent device (before the submit, which makes host writes visible to the device,
    // saving a small call an extra dispatch and barrier), else by a clearing dispatch and a barrier.
    // Batches in flight (vk::BatchRing): on devices that stage, the copies of one overlap the
    // compute of another; on direct-mapped ones each is waited for before the next (they share
    // the Slots).
    const std::size_t flagStride = std::size_t(L.offsetAlignment / 4);  // words
    vk::BatchRing ring(m);
    L = ring.plan(L);
    const std::vector<vk::BatchPlan> plans = vk::planChunks(n, perItem, kPerGroup, L);
    const std::size_t chunk0 = chunks.size();
    for (const vk::BatchPlan& bp : plans)
        for (const vk::Chunk& c : bp.chunks) chunks.push_back({c.first, c.count, 0});
    std::size_t chunkAt = chunk0;
    for (const vk::BatchPlan& bp : plans) {
        vk::Batch& batch = ring.next(&slots);
        vk::Io& io = batch.io();
        // Broadcast inputs (one element) are copied; per-item ones read in place where possible.
        auto in = [&](std::span<const Quat> q, bool bc) -> vk::Io::Input {
            return bc ? vk::Io::Input{&io.in(q.data(), 16, fast), 0}
                      : io.caller(q.data() + bp.first, bp.count * 16, fast, L.offsetAlignment);
        };
        const vk::Io::Input bq0 = in(q0, b0), bq1 = in(q1, b1);
        const vk::Io::Input btb = bt ? bq0 : io.caller(t.data() + bp.first, bp.count * 4, fast, L.offsetAlignment);
        // Results straight into the caller's memory where the device can import it, else read back.
        VkDeviceSize outOff = 0;
        const bool alias = overlaps(out.data(), n * 16, q0.data(), q0.size() * 16) ||
                           overlaps(out.data(), n * 16, q1.data(), q1.size() * 16) ||
                           overlaps(out.data(), n * 16, t.data(), t.size() * 4);
        const vk::Buffer* imported =
            alias ? nullptr : io.importOutput(out.data() + bp.first, bp.count * 16, L.offsetAlignment, outOff);
        const vk::Buffer& bo = imported ? *imported : io.out(bp.count * 16, out.data() + bp.first);
        // The flag words are read back into `flags`, kept until the batch's then() has read them.
        auto flagsHeld = std::make_shared<std::vector<std::uint32_t>>(bp.chunks.size() * flagStride, 0);
        std::vector<std::uint32_t>& flags = *flagsHeld;
        vk::Buffer& bf = io.out(flags.size() * 4, flags.data());
        const bool hostClear = m.dev.direct && bf.mapped && bf.coherent;
        if (hostClear) std::memset(bf.mapped, 0, flags.size() * 4);
        // One dispatch over chunk c's bindings with the flag range `flag`.
        auto run = [&](const vk::Chunk& c, vk::Kernel& k, const PairsPush& pc, std::uint32_t groups, vk::Range flag) {
            const std::size_t local = c.first - bp.first, full4 = c.count / 4;
            if (fast) {
                VkBufferView views[3] = {
                    batch.texelView(*bq0.buffer, bq0.offset + (b0 ? 0 : local * 16), b0 ? 16 : c.count * 16),
                    batch.texelView(*bq1.buffer, bq1.offset + (b1 ? 0 : local * 16), b1 ? 16 : c.count * 16),
                    // t: the complete groups of 4 (a dummy view where there are none; never read)
                    (bt || full4 == 0) ? batch.texelView(*bq0.buffer, bq0.offset, 16)
                                       : batch.texelView(*btb.buffer, btb.offset + local * 4, full4 * 16)};
                vk::Range r[2] = {{&bo, outOff + local * 16, c.count * 16}, flag};
                batch.dispatch(k, r, &pc, sizeof pc, groups, views);
            } else {
                vk::Range r[5] = {{bq0.buffer, bq0.offset + (b0 ? 0 : local * 16), b0 ? 16 : c.count * 16},
                                  {bq1.buffer, bq1.offset + (b1 ? 0 : local * 16), b1 ? 16 : c.count * 16},
                                  {btb.buffer, btb.offset + local * 4, full4 * 16},
                                  {&bo, outOff + local * 16, c.count * 16},
                                  flag};
                if (bt || full4 == 0) r[2] = {bq0.buffer, bq0.offset, 16};
                batch.dispatch(k, r, &pc, sizeof pc, groups);
            }
        };
        for (std::size_t ci = 0; ci < bp.chunks.size(); ++ci) {
            const vk::Chunk& c = bp.chunks[ci];
            const std::size_t full4 = c.count / 4;
            const bool extrapolate =
                extrap == Extrap::all || (extrap == Extrap::hostScan &&
                                          (bt ? anyOutside01(t.data(), 1) : anyOutside01(t.data() + c.first, c.count)));
            vk::Kernel& k = kernel(extrapolate);
            if (ci == 0 && !hostClear) {  // clear the batch's flag words on the device
                const PairsPush init{std::uint32_t(flags.size()), kInitFlags, 0.0f, kMaxTBits, {0, 0, 0, 0}};
                run(c, k, init, std::uint32_t((flags.size() + kWorkgroup - 1) / kWorkgroup),
                    {&bf, 0, flags.size() * 4});
                batch.barrier();
            }
            PairsPush pc{std::uint32_t(c.count), bcast, bt ? t[0] : 0.0f, kMaxTBits, {0, 0, 0, 0}};
            if (!bt)
                for (std::size_t e = 4 * full4; e < c.count; ++e) pc.tail[e - 4 * full4] = t[c.first + e];
            const std::uint32_t groups = std::uint32_t((c.count + kPerGroup - 1) / kPerGroup);
            run(c, k, pc, groups, {&bf, ci * flagStride * 4, 4});
        }
        batch.then([flagsHeld, flagStride, count = bp.chunks.size(), at = chunkAt, &chunks] {
            for (std::size_t ci = 0; ci < count; ++ci) chunks[at + ci].bits = (*flagsHeld)[ci * flagStride];
        });
        chunkAt += bp.chunks.size();
        ring.submit();
    }
    ring.drain();
}

}  // namespace

void slerpPairs(Context::Impl& ctx, SlerpPath path, bool nlerp, std::span<const Quat> q0, std::span<const Quat> q1,
                std::span<const float> t, std::span<Quat> out, gpu::SlerpWorkspace* ws, bool checkTimes) {
    const char* op = nlerp ? "nlerp" : "slerp";
    const std::size_t n = out.size();
    detail::checkBroadcast(op, "q0", q0.size(), n);
    detail::checkBroadcast(op, "q1", q1.size(), n);
    detail::checkBroadcast(op, "t", t.size(), n);
    Context::Impl& m = ctx;
    m.beginCall();
    if (n == 0) return;
    // t per item, results not over an input: the kernel reports the t scans (range, EXTRAP) in its
    // flag words and the host looks at t only where one is raised. Else (a broadcast t: one value;
    // results over an input, which a second pass would read) the host scans t first.
    const bool alias = overlaps(out.data(), n * 16, q0.data(), q0.size() * 16) ||
                       overlaps(out.data(), n * 16, q1.data(), q1.size() * 16) ||
                       overlaps(out.data(), n * 16, t.data(), t.size() * 4);
    const bool deviceScan = t.size() == n && n > 1 && !alias;
    if (checkTimes && !deviceScan) detail::checkSlerpTimes<float>(op, t);
    std::vector<ChunkFlags> chunks;
    pairsPass(ctx, path, nlerp, q0, q1, t, out, ws, deviceScan ? Extrap::none : Extrap::hostScan, chunks);
    bool flagged = false, range = false;
    for (const ChunkFlags& c : chunks) flagged |= (c.bits & kFlagUnusable) != 0, range |= (c.bits & kFlagRange) != 0;
    if (deviceScan) {
        // The first t out of range, named as before (the kernel's test is the host's, in bits).
        if (checkTimes && range) detail::checkSlerpTimes<float>(op, t);
        // The chunks with a t outside [0, 1] again with the extrapolation code: each chunk's items
        // get the kernel the host's scan chose for them before.
        if (!nlerp) {
            std::vector<ChunkFlags> again;
            for (const ChunkFlags& c : chunks) {
                if (!(c.bits & kFlagExtrapolate)) continue;
                auto part = [&c](std::span<const Quat> q) { return q.size() == 1 ? q : q.subspan(c.first, c.count); };
                pairsPass(ctx, path, nlerp, part(q0), part(q1), t.subspan(c.first, c.count),
                          out.subspan(c.first, c.count), ws, Extrap::all, again);
            }
        }
    }
    m.stats().input = flagged ? InputFlag::flagged : InputFlag::clean;
}

}  // namespace quatvk::ops

namespace quatvk::gpu {

void slerp(Context& ctx, std::span<const Quat> q0, std::span<const Quat> q1, std::span<const float> t,
           std::span<Quat> out) {
    ops::slerpPairs(ctx, ops::SlerpPath::automatic, false, q0, q1, t, out);
}

void nlerp(Context& ctx, std::span<const Quat> q0, std::span<const Quat> q1, std::span<const float> t,
           std::span<Quat> out) {
    ops::slerpPairs(ctx, ops::SlerpPath::automatic, true, q0, q1, t, out);
}

SlerpWorkspace::SlerpWorkspace(Context& ctx) : impl_(std::make_unique<Impl>(detail::implOf(ctx))) {}
// The buffers go back to the Context (paged in already): the next call, one-shot or not, reuses them.
SlerpWorkspace::~SlerpWorkspace() = default;
SlerpWorkspace::SlerpWorkspace(SlerpWorkspace&&) noexcept = default;
SlerpWorkspace& SlerpWorkspace::operator=(SlerpWorkspace&&) noexcept = default;

void SlerpWorkspace::slerp(std::span<const Quat> q0, std::span<const Quat> q1, std::span<const float> t,
                           std::span<Quat> out) {
    ops::slerpPairs(impl_->slots.owner(), ops::SlerpPath::automatic, false, q0, q1, t, out, this);
}

void SlerpWorkspace::nlerp(std::span<const Quat> q0, std::span<const Quat> q1, std::span<const float> t,
                           std::span<Quat> out) {
    ops::slerpPairs(impl_->slots.owner(), ops::SlerpPath::automatic, true, q0, q1, t, out, this);
}

std::size_t SlerpWorkspace::bytes() const { return impl_->slots.bytes(); }

}  // namespace quatvk::gpu
