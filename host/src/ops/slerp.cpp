// GPU SLERP / NLERP (shaders/slerp_pairs.comp: ShaderIds slerp, slerp_plain) and keyframe tracks
// (shaders/slerp_tracks.comp: slerp_tracks, slerp_tracks_plain). Semantics: quatvk/slerp.hpp,
// quatvk/tracks.hpp.
//
// Two kernel variants (docs/design/elementwise.md, "Which variant runs"): the fast one reads its inputs through RGBA32F storage texel
// buffers and writes u64vec2 (needs shaderInt64), the plain one uses storage buffers only. Both
// handle 4 items per invocation; t (or the query times) of a trailing partial group of 4 travel in
// the push constants, so the caller's arrays are uploaded as they are (no padded copies).
// lavapipe runs both sides of every branch, so the extrapolation code (t outside [0, 1]) is a
// specialization constant, switched on only for chunks that need it.
// The pairs kernels also flag unusable inputs (NaN / infinite / all-zero q0 or q1, non-finite t):
// one word per chunk, read back with the results, reported as Context::lastInputFlag.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "common/checks.hpp"
#include "ops/slerp_internal.hpp"
#include "quatvk/slerp.hpp"
#include "common/parallel.hpp"
#include "vk/vk.hpp"

namespace quatvk::gpu {

/// The buffers kept between calls; holds the Context::Impl (unchanged when the Context moves).
struct SlerpWorkspace::Impl {
    explicit Impl(Context::Impl& c) : slots(c) {}
    vk::Slots slots;
};

}  // namespace quatvk::gpu

namespace quatvk::detail {
namespace {

constexpr std::uint32_t kWorkgroup = 64;
constexpr std::uint32_t kPerInvocation = 4;
constexpr std::uint32_t kPerGroup = kWorkgroup * kPerInvocation;

/// PairsPush::bcast bit 3: the dispatch that clears the flag words (shaders/slerp_pairs.comp).
constexpr std::uint32_t kInitFlags = 8;

struct PairsPush {
    std::uint32_t n, bcast;
    float tconst;
    std::uint32_t pad;
    float tail[4];
};
static_assert(sizeof(PairsPush) == 32);

struct TracksPush {
    std::uint32_t n, nTracks, clampMode, flagIndex, mode, pad[3];
};
static_assert(sizeof(TracksPush) == 32);

/// Whether any t is outside [0, 1] or NaN (a loop the compiler vectorises).
bool anyOutside01(const float* t, std::size_t n) {
    bool bad = false;
    for (std::size_t i = 0; i < n; ++i) bad |= !(t[i] >= 0.0f && t[i] <= 1.0f);
    return bad;
}

/// Limits for one call: texel views count against maxTexelBufferElements, and every binding offset
/// is 16-byte aligned at least (chunks of t then start on a texel boundary).
vk::PlanLimits limitsFor(const Context::Impl& m, bool fast) {
    vk::PlanLimits L = vk::limits(m, fast ? vk::Binding::texel : vk::Binding::storage);
    L.offsetAlignment = std::max<std::uint64_t>(L.offsetAlignment, 16);
    return L;
}

/// The buffers of the caller's workspace, or `own` (buffers for this call only) if there is none.
vk::Slots& slotsFor(Context::Impl& ctx, gpu::SlerpWorkspace* ws, std::unique_ptr<vk::Slots>& own) {
    if (ws && &detail::implOf(*ws).slots.owner() != &ctx) throw InvalidArgument("quatvk: SlerpWorkspace used with another Context");
    vk::Slots& s = ws ? detail::implOf(*ws).slots : *(own = std::make_unique<vk::Slots>(ctx));
    s.beginCall();  // the caller's memory may have changed since the last call
    return s;
}

/// Whether [a, a + na) and [b, b + nb) (bytes) overlap: a result that aliases an input is read
/// back rather than written in place (another invocation may still read what it overwrites).
bool overlaps(const void* a, std::size_t na, const void* b, std::size_t nb) {
    const auto x = reinterpret_cast<std::uintptr_t>(a), y = reinterpret_cast<std::uintptr_t>(b);
    return na && nb && x < y + nb && y < x + na;
}

}  // namespace

SlerpPath resolveSlerpPath(const Context::Impl& ctx, SlerpPath path) {
    if (path == SlerpPath::automatic) return ctx.shaderInt64 ? SlerpPath::fast : SlerpPath::plain;
    if (path == SlerpPath::fast && !ctx.shaderInt64)
        throw InvalidArgument("quatvk: the fast SLERP kernels need shaderInt64, which this device lacks");
    return path;
}

void slerpPairs(Context::Impl& ctx, SlerpPath path, bool nlerp, std::span<const Quat> q0, std::span<const Quat> q1,
                std::span<const float> t, std::span<Quat> out, gpu::SlerpWorkspace* ws, bool checkTimes) {
    const char* op = nlerp ? "nlerp" : "slerp";
    const std::size_t n = out.size();
    checkBroadcast(op, "q0", q0.size(), n);
    checkBroadcast(op, "q1", q1.size(), n);
    checkBroadcast(op, "t", t.size(), n);
    Context::Impl& m = ctx;
    m.beginCall();
    if (n == 0) return;
    if (checkTimes) checkSlerpTimes<float>(op, t);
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
    if (fast)
        L.maxBatchBytes = std::min<std::uint64_t>(L.maxBatchBytes, vk::texelViewBytes(m) / 16 * itemBytes);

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
    bool flagged = false;
    const std::size_t flagStride = std::size_t(L.offsetAlignment / 4);  // words
    vk::BatchRing ring(m);
    L = ring.plan(L);
    for (const vk::BatchPlan& bp : vk::planChunks(n, perItem, kPerGroup, L)) {
        vk::Batch& batch = ring.next(&slots);
        vk::Io& io = batch.io();
        // Broadcast inputs (one element) are copied; per-item ones read in place where possible.
        auto in = [&](std::span<const Quat> q, bool bc) -> vk::Io::Input {
            return bc ? vk::Io::Input{&io.in(q.data(), 16, fast), 0} : io.caller(q.data() + bp.first, bp.count * 16, fast, L.offsetAlignment);
        };
        const vk::Io::Input bq0 = in(q0, b0), bq1 = in(q1, b1);
        const vk::Io::Input btb = bt ? bq0 : io.caller(t.data() + bp.first, bp.count * 4, fast, L.offsetAlignment);
        // Results straight into the caller's memory where the device can import it, else read back.
        VkDeviceSize outOff = 0;
        const bool alias = overlaps(out.data(), n * 16, q0.data(), q0.size() * 16) ||
                           overlaps(out.data(), n * 16, q1.data(), q1.size() * 16) ||
                           overlaps(out.data(), n * 16, t.data(), t.size() * 4);
        const vk::Buffer* imported = alias ? nullptr : io.importOutput(out.data() + bp.first, bp.count * 16, L.offsetAlignment, outOff);
        const vk::Buffer& bo = imported ? *imported : io.out(bp.count * 16, out.data() + bp.first);
        // The flag words are read back into `flags`, kept until the batch's then() has read them.
        auto flagsHeld = std::make_shared<std::vector<std::uint32_t>>(bp.chunks.size() * flagStride, 0);
        std::vector<std::uint32_t>& flags = *flagsHeld;
        vk::Buffer& bf = io.out(flags.size() * 4, flags.data());
        const bool hostClear = m.direct && bf.mapped && bf.coherent;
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
            const bool extrapolate = bt ? anyOutside01(t.data(), 1) : anyOutside01(t.data() + c.first, c.count);
            vk::Kernel& k = kernel(extrapolate);
            if (ci == 0 && !hostClear) {  // clear the batch's flag words on the device
                const PairsPush init{std::uint32_t(flags.size()), kInitFlags, 0.0f, 0, {0, 0, 0, 0}};
                run(c, k, init, std::uint32_t((flags.size() + kWorkgroup - 1) / kWorkgroup), {&bf, 0, flags.size() * 4});
                batch.barrier();
            }
            PairsPush pc{std::uint32_t(c.count), bcast, bt ? t[0] : 0.0f, 0, {0, 0, 0, 0}};
            if (!bt)
                for (std::size_t e = 4 * full4; e < c.count; ++e) pc.tail[e - 4 * full4] = t[c.first + e];
            const std::uint32_t groups = std::uint32_t((c.count + kPerGroup - 1) / kPerGroup);
            run(c, k, pc, groups, {&bf, ci * flagStride * 4, 4});
        }
        batch.then([flagsHeld, flagStride, chunks = bp.chunks.size(), &flagged] {
            for (std::size_t ci = 0; ci < chunks; ++ci) flagged |= (*flagsHeld)[ci * flagStride] != 0;
        });
        ring.submit();
    }
    ring.drain();
    m.stats().input = flagged ? InputFlag::flagged : InputFlag::clean;
}

namespace {

using vk::TrackChunk;

/// x as a double-float pair: hi = float(x), lo = float(x - hi).
inline void splitTime(double x, float* dst) {
    const float hi = float(x);
    dst[0] = hi;
    dst[1] = float(x - double(hi));
}

/// Bit 31 of a track's key count in the kernel's track table: its keys are evenly spaced, so the
/// kernel tries a guess before its binary search (shaders/slerp_tracks.comp, EVEN 1).
constexpr std::uint32_t kEvenKeys = 0x80000000u;
/// Bit 30: the track has a bucket table (the kernel's EVEN 2).
constexpr std::uint32_t kBucketKeys = 0x40000000u;

/// Whether every key of a track of n >= 3 keys lies within one place of where an even spacing of
/// its time span puts it: then the kernel's guess is within its two steps of the answer for every
/// query time.
bool evenlySpaced(const double* t, std::size_t n) {
    if (n < 3) return false;
    const double span = t[n - 1] - t[0];
    if (!(span > 0)) return false;
    const double scale = double(n - 1) / span;
    for (std::size_t k = 1; k + 1 < n; ++k)
        if (!(std::fabs((t[k] - t[0]) * scale - double(k)) <= 1.0)) return false;
    return true;
}

/// The bucket of a rebased time whose high float is hi, as the kernel computes it: s is a power of
/// two, so the product is exact (float on both sides), and the function is monotone in the
/// (hi, lo) pair order.
inline std::uint32_t bucketOf(float hi, float last, float s) {
    return std::uint32_t(std::clamp(hi, 0.0f, last) * s);
}

/// A track's bucket table, appended to `dst`: start[b] (b = 0 .. nb) = the first key (of the
/// track) whose bucket is >= b, start[nb] = n, with nb = bucket(last key) + 1 buckets of equal
/// width over the track's span (between one and two per key; the choice is measured in
/// docs/guide/tracks.md, "Uneven keys"). The kernel looks up the bucket of a query
/// and searches only between start[b] - 1 and start[b + 1] (shaders/slerp_tracks.comp). Returns
/// the scale s (0: no table, the track is searched in full). hi: the keys' high floats, rebased.
float bucketTable(const float* hiOf, std::size_t hiStride, std::size_t n, std::vector<std::uint32_t>& dst) {
    if (n < 3 || n > (1u << 22)) return 0.0f;
    const float last = hiOf[(n - 1) * hiStride];
    if (!(last > 1e-30f) || !std::isfinite(last)) return 0.0f;
    // s = 2^e with last * s in (n, 2n]: nb in (n, 2n + 1].
    int e = 0;
    std::frexp(double(n) / double(last), &e);  // n / last = m * 2^e, m in [0.5, 1)
    const float s = float(std::ldexp(1.0, e));
    if (!(s > 0.0f) || !std::isfinite(s) || !std::isnormal(s)) return 0.0f;
    const std::uint32_t nb = bucketOf(last, last, s) + 1;
    const std::size_t at = dst.size();
    dst.resize(at + nb + 1);
    std::uint32_t b = 0;  // buckets [0, b) have their start
    for (std::size_t k = 0; k < n; ++k) {
        const std::uint32_t bk = bucketOf(hiOf[k * hiStride], last, s);
        while (b <= bk) dst[at + b++] = std::uint32_t(k);
    }
    while (b <= nb) dst[at + b++] = std::uint32_t(n);
    return s;
}

/// Host-side tables of one chunk: offsets rebased to the chunk, the first track of each
/// workgroup's queries, the track table (+ bucket tables). The key and query times, (hi, lo)
/// pairs rebased on their track's first key time (in double) and padded to whole texels, are
/// written straight into the device buffers by writeKeyTimes / writeQueryTimes.
struct PreparedChunk {
    std::vector<std::uint32_t> koff, qoff, groupTracks;
    std::vector<std::uint32_t> trackData;  ///< per track: first key, key count | flags, bucket table, scale; then the tables
    std::size_t keyTimeFloats = 0, queryTimeFloats = 0;
    std::size_t evenQueries = 0;     ///< queries on tracks with evenly spaced keys
    std::uint64_t bytes = 0;         ///< device memory the chunk needs
};

/// Per track, 1 where the host samples it (hostTracks); null or empty: none.
using HostTracks = const std::vector<char>*;
inline bool onHost(HostTracks host, std::size_t j) { return host && !host->empty() && (*host)[j]; }

/// A track the host samples gets stand-in key times 0, 1, 2, ... (its own need not fit float32).
void writeKeyTimes(const KeyframeTracks& tracks, const TrackChunk& c, float* dst, std::size_t floats, HostTracks host) {
    const std::uint32_t kb = tracks.keyOffsets[c.j0];
    for (std::size_t j = c.j0; j < c.j1; ++j) {
        const std::uint32_t k0 = tracks.keyOffsets[j], k1 = tracks.keyOffsets[j + 1];
        const double base = tracks.times[k0];
        const bool stand = onHost(host, j);
        for (std::uint32_t k = k0; k < k1; ++k) splitTime(stand ? double(k - k0) : tracks.times[k] - base, dst + 2 * (k - kb));
    }
    const std::size_t used = 2 * std::size_t(tracks.keyOffsets[c.j1] - kb);
    std::fill(dst + used, dst + floats, 0.0f);
}

/// The query times, track by track, on several threads where the chunk has many queries (each
/// query is written by one thread: the bytes do not depend on the thread count).
/// Where every time outside the range gives an end key (endKeys: clamp, extend with step; and a
/// one-key track), an infinite time is sent as one second outside the range: the kernel then gives
/// the end key, as the CPU reference does (inf - base split into hi and lo was NaN: refused).
/// The queries of a track the host samples are sent at its first (stand-in) key time.
void writeQueryTimes(const KeyframeTracks& tracks, const PreparedChunk& p, std::span<const double> qt, const TrackChunk& c,
                     float* dst, bool endKeys, HostTracks host) {
    const std::size_t nt = c.j1 - c.j0;
    detail::parallelFor(nt, c.g1 - c.g0 >= (std::size_t(1) << 16) ? 2 : nt + 1, [&](std::size_t i0, std::size_t i1) {
        for (std::size_t i = i0; i < i1; ++i) {
            const std::size_t k0 = tracks.keyOffsets[c.j0 + i], k1 = tracks.keyOffsets[c.j0 + i + 1];
            const double base = tracks.times[k0], last = tracks.times[k1 - 1];
            const bool mapInf = endKeys || k1 - k0 == 1;
            const double* src = qt.data() + c.g0;
            const bool stand = onHost(host, c.j0 + i);
            for (std::size_t g = p.qoff[i]; g < p.qoff[i + 1]; ++g) {
                double t = stand ? base : src[g];
                if (mapInf && std::isinf(t)) t = t > 0 ? last + 1.0 : base - 1.0;
                splitTime(t - base, dst + 2 * g);
            }
        }
    });
    const std::size_t used = 2 * (c.g1 - c.g0);
    std::fill(dst + used, dst + p.queryTimeFloats, 0.0f);
}

PreparedChunk prepareChunk(const KeyframeTracks& tracks, std::span<const std::uint32_t> qoff, const TrackChunk& c,
                           std::uint64_t keyBytes, bool trackGuess, HostTracks host) {
    PreparedChunk p;
    const std::size_t nt = c.j1 - c.j0, nq = c.g1 - c.g0;
    const std::uint32_t kb = tracks.keyOffsets[c.j0];
    p.koff.resize(nt + 1);
    p.qoff.resize(nt + 1);
    p.trackData.resize(4 * nt);
    for (std::size_t i = 0; i <= nt; ++i) {
        p.koff[i] = tracks.keyOffsets[c.j0 + i] - kb;
        p.qoff[i] = std::uint32_t(std::clamp<std::size_t>(qoff[c.j0 + i], c.g0, c.g1) - c.g0);
    }
    const std::size_t nk = p.koff[nt];
    p.keyTimeFloats = (nk + 1) / 2 * 4;
    p.queryTimeFloats = (nq + 3) / 4 * 8;
    std::vector<float> hi;  // one track's rebased high floats, as the kernel sees them
    for (std::size_t i = 0; i < nt; ++i) {
        const std::uint32_t k0 = tracks.keyOffsets[c.j0 + i], k1 = tracks.keyOffsets[c.j0 + i + 1];
        const std::size_t queries = p.qoff[i + 1] - p.qoff[i];
        if (k1 - k0 >= kBucketKeys)  // the flags share the count's word (chunks hold far fewer keys)
            throw Error("quatvk internal: track " + std::to_string(c.j0 + i) + " has 2^30 keys or more in one chunk");
        std::uint32_t* info = &p.trackData[4 * i];
        info[0] = k0 - kb;
        const bool guess = trackGuess && !onHost(host, c.j0 + i);  // stand-in times: the full search
        const bool even = guess && evenlySpaced(tracks.times.data() + k0, k1 - k0);
        float scale = 0.0f;
        if (guess && queries > 0 && k1 - k0 >= 3) {
            hi.resize(k1 - k0);
            const double base = tracks.times[k0];
            for (std::uint32_t k = k0; k < k1; ++k) hi[k - k0] = float(tracks.times[k] - base);
            info[2] = std::uint32_t(p.trackData.size());
            scale = bucketTable(hi.data(), 1, hi.size(), p.trackData);
            info = &p.trackData[4 * i];  // the table may have moved the vector
        }
        info[1] = (k1 - k0) | (even ? kEvenKeys : 0u) | (scale > 0.0f ? kBucketKeys : 0u);
        if (scale == 0.0f) info[2] = 0;
        std::memcpy(&info[3], &scale, 4);
        if (even) p.evenQueries += queries;
    }
    p.trackData.resize((p.trackData.size() + 3) / 4 * 4);  // whole 16-byte units
    const std::size_t groups = (nq + kPerGroup - 1) / kPerGroup;
    p.groupTracks.resize(groups + 1);
    std::size_t j = 0;
    for (std::size_t w = 0; w < groups; ++w) {
        const std::size_t g = w * kPerGroup;
        while (p.qoff[j + 1] <= g) ++j;
        p.groupTracks[w] = std::uint32_t(j);
    }
    p.groupTracks[groups] = std::uint32_t(nt - 1);
    p.bytes = nk * keyBytes + p.keyTimeFloats * 4 + p.queryTimeFloats * 4 + nq * 16 +
              (p.trackData.size() + 2 * nt + 1 + groups + 1) * 4 + 64;
    return p;
}

}  // namespace

namespace {

/// Writes the device layout of a rotation spline's coefficients, 24 floats per key, for keys
/// [k0, k1) at d (every float, padding included).
using SplineWriter = std::function<void(std::size_t k0, std::size_t k1, float* d)>;

/// The tracks kernel for a glTF mode (spline = nullptr) or a rotation spline (INTERP 4; spline
/// writes each chunk's segment cubics, 6 vec4 per key, into the device's buffer; tracks.keys the
/// normalised keys in float).
void runTracks(Context::Impl& ctx, SlerpPath path, const KeyframeTracks& tracks, std::span<const std::uint32_t> qoff,
               std::span<const double> qt, std::span<Quat> out, TrackOptions opt, gpu::SlerpWorkspace* ws,
               const SplineWriter* spline, std::span<Vec3> rates = {}, std::span<Vec3> accel = {}, HostTracks host = nullptr) {
    Context::Impl& m = ctx;
    m.beginCall();
    if (qt.empty()) return;
    std::unique_ptr<vk::Slots> own;
    vk::Slots& slots = slotsFor(ctx, ws, own);
    const bool fast = resolveSlerpPath(ctx, path) == SlerpPath::fast;
    const bool cubic = opt.interp == Interp::cubicspline && !spline;
    const vk::PlanLimits L = limitsFor(m, fast);
    const vk::TrackCaps caps = vk::trackCaps(L, spline ? 96 : 16, kPerGroup);
    const std::vector<TrackChunk> chunks = vk::planTracks(tracks.keyOffsets, qoff, caps.maxKeys, caps.maxQueries);
    const bool endKeys = opt.extrapolate == Extrapolate::clamp ||
                         (opt.extrapolate == Extrapolate::extend && opt.interp == Interp::step && !spline);
    if (opt.extrapolate == Extrapolate::extend && !spline && opt.interp != Interp::step) {
        // extend's reach, checked as the CPU reference does (before any work is submitted).
        for (std::size_t j = 0; j + 1 < tracks.keyOffsets.size(); ++j) {
            const std::size_t k0 = tracks.keyOffsets[j], k1 = tracks.keyOffsets[j + 1];
            if (k1 - k0 < 2) continue;
            for (std::size_t g = qoff[j]; g < qoff[j + 1]; ++g) {
                const double u = extendFraction(tracks.times, k0, k1, qt[g]);
                if (beyondExtend(u)) throw trackRangeError("sampleTracks", tracks, j, g, qt[g], u);
            }
        }
    }

    const bool withRates = spline && (!rates.empty() || !accel.empty());
    // EVEN (spec constant 4): 1 = the kernel with the evenly-spaced guess, for chunks with most of
    // their queries on tracks of evenly spaced keys; 2 = the bucket index, for the other chunks
    // (on the tracks that have a table); 0 = the full binary search (Context::Impl::trackGuess
    // off). All give the same bits.
    auto kernelFor = [&](int search) -> vk::Kernel& {
        const std::vector<std::int32_t> spec{spline ? 4 : int(opt.interp), opt.extrapolate == Extrapolate::extend ? 1 : 0,
                                             withRates ? 1 : 0, search};
        return m.kernel(fast ? vk::ShaderId::slerp_tracks : vk::ShaderId::slerp_tracks_plain, kWorkgroup, spec);
    };
    // Results in place unless they alias what the kernel reads in place (keys, tangents).
    const std::size_t outBytes = out.size() * 16, keyBytes = tracks.keys.size() * 16;
    const bool outAliases = overlaps(out.data(), outBytes, tracks.keys.data(), keyBytes) ||
                            overlaps(out.data(), outBytes, tracks.inTangents.data(), tracks.inTangents.size() * 16) ||
                            overlaps(out.data(), outBytes, tracks.outTangents.data(), tracks.outTangents.size() * 16);
    // Rates and accelerations come back as vec4 per query, converted to Vec3 from the batch's
    // host-visible results (no host copy of the vec4s).

    for (std::size_t c0 = 0; c0 < chunks.size();) {
        // One batch: as many chunks as the memory budget allows (at least one).
        std::vector<PreparedChunk> prep;
        std::uint64_t used = 0;
        std::size_t c1 = c0;
        while (c1 < chunks.size()) {
            PreparedChunk p = prepareChunk(tracks, qoff, chunks[c1], spline ? 112 : cubic ? 48 : 16, m.trackGuess, host);
            if (!prep.empty() && used + p.bytes > L.maxBatchBytes) break;
            used += p.bytes;
            prep.push_back(std::move(p));
            ++c1;
        }
        std::vector<std::uint32_t> flags(c1 - c0, 0);
        {
            vk::Batch batch(m, &slots);
            vk::Io& io = batch.io();
            struct Bound {
                vk::Io::Input keys, tanIn, tanOut;
                vk::Buffer *keyTimes, *times, *trackInfo, *qoff, *groupTracks;
                vk::Io::Input out, rate, acc;
            };
            std::vector<Bound> bound;
            for (std::size_t i = c0; i < c1; ++i) {
                const TrackChunk& c = chunks[i];
                const PreparedChunk& p = prep[i - c0];
                const std::size_t nq = c.g1 - c.g0, nk = p.koff.back(), kb = tracks.keyOffsets[c.j0];
                Bound b;
                // Keys (and tangents) are read in place where the device can import them.
                b.keys = io.caller(tracks.keys.data() + kb, nk * 16, fast, L.offsetAlignment);
                b.tanIn = spline ? vk::Io::Input{&io.in(nk * 96, fast, [&](void* d) { (*spline)(kb, kb + nk, static_cast<float*>(d)); }), 0}
                          : cubic ? io.caller(tracks.inTangents.data() + kb, nk * 16, fast, L.offsetAlignment) : b.keys;
                b.tanOut = cubic ? io.caller(tracks.outTangents.data() + kb, nk * 16, fast, L.offsetAlignment) : b.keys;
                // The times are split into (hi, lo) pairs straight into the device's buffers.
                b.keyTimes = &io.in(p.keyTimeFloats * 4, fast, [&](void* d) { writeKeyTimes(tracks, c, static_cast<float*>(d), p.keyTimeFloats, host); });
                b.times = &io.in(p.queryTimeFloats * 4, fast, [&](void* d) { writeQueryTimes(tracks, p, qt, c, static_cast<float*>(d), endKeys, host); });
                b.trackInfo = &io.in(p.trackData.data(), p.trackData.size() * 4, false);
                b.qoff = &io.in(p.qoff.data(), p.qoff.size() * 4, false);
                b.groupTracks = &io.in(p.groupTracks.data(), p.groupTracks.size() * 4, false);
                // Results straight into the caller's memory where the device can import it (no
                // readback copy, no fresh device pages to fault in), else read back.
                VkDeviceSize outOff = 0;
                const vk::Buffer* imported =
                    outAliases ? nullptr : io.importOutput(out.data() + c.g0, nq * 16, L.offsetAlignment, outOff);
                b.out = imported ? vk::Io::Input{imported, outOff} : vk::Io::Input{&io.out(nq * 16, out.data() + c.g0), 0};
                b.rate = withRates ? vk::Io::Input{&io.out(nq * 16), 0} : b.out;  // else never written
                b.acc = withRates ? vk::Io::Input{&io.out(nq * 16), 0} : b.out;
                bound.push_back(b);
            }
            vk::Buffer& flagBuf = io.out(flags.size() * 4, flags.data());
            auto dispatch = [&](std::size_t i, const TracksPush& pc, std::uint32_t groups) {
                const Bound& b = bound[i];
                const PreparedChunk& p = prep[i];
                const std::size_t chunkQueries = chunks[c0 + i].g1 - chunks[c0 + i].g0;
                // The evenly-spaced guess where most queries are on even tracks, else the bucket
                // index (tracks without a table get the full search in that kernel too; one kernel
                // for the rest, so that a warm-up call compiles the one later calls use).
                const int search = pc.mode != 0 || !m.trackGuess ? 0 : 2 * p.evenQueries > chunkQueries ? 1 : 2;
                if (search == 1) ++m.trackGuessDispatches;
                if (search == 2) ++m.trackBucketDispatches;
                vk::Kernel& k = kernelFor(search);
                const std::size_t nq = chunks[c0 + i].g1 - chunks[c0 + i].g0, nk = p.koff.back();
                std::vector<vk::Range> r;
                std::vector<VkBufferView> views;
                auto texel = [&](const vk::Io::Input& in, VkDeviceSize bytes) {
                    if (fast) views.push_back(batch.texelView(*in.buffer, in.offset, std::max<VkDeviceSize>(bytes, 16)));
                    else r.push_back({in.buffer, in.offset, std::max<VkDeviceSize>(bytes, 16)});
                };
                texel(b.keys, nk * 16);
                texel({b.keyTimes, 0}, p.keyTimeFloats * 4);
                texel({b.times, 0}, p.queryTimeFloats * 4);
                r.push_back({b.trackInfo, 0, p.trackData.size() * 4});
                r.push_back({b.qoff, 0, p.qoff.size() * 4});
                r.push_back({b.groupTracks, 0, p.groupTracks.size() * 4});
                r.push_back({b.out.buffer, b.out.offset, std::max<VkDeviceSize>(nq * 16, 16)});
                r.push_back({&flagBuf, 0, flags.size() * 4});
                texel(b.tanIn, nk * (spline ? 96 : 16));
                texel(b.tanOut, nk * 16);
                r.push_back({b.rate.buffer, b.rate.offset, std::max<VkDeviceSize>(nq * 16, 16)});
                r.push_back({b.acc.buffer, b.acc.offset, std::max<VkDeviceSize>(nq * 16, 16)});
                batch.dispatch(k, r, &pc, sizeof pc, groups, views);
            };
            // Initialise the error flags, then sample every chunk.
            TracksPush init{std::uint32_t(flags.size()), 0, 0, 0, 1, {0, 0, 0}};
            dispatch(0, init, 1);
            batch.barrier();
            for (std::size_t i = c0; i < c1; ++i) {
                const TrackChunk& c = chunks[i];
                const std::size_t nq = c.g1 - c.g0;
                TracksPush pc{std::uint32_t(nq), std::uint32_t(c.j1 - c.j0),
                              opt.extrapolate == Extrapolate::clamp ? 1u : 0u, std::uint32_t(i - c0), 0, {0, 0, 0}};
                dispatch(i - c0, pc, std::uint32_t((nq + kPerGroup - 1) / kPerGroup));
            }
            batch.finish();
            if (withRates)
                for (std::size_t i = c0; i < c1; ++i) {
                    const float* r4 = static_cast<const float*>(io.result(*bound[i - c0].rate.buffer));
                    const float* a4 = static_cast<const float*>(io.result(*bound[i - c0].acc.buffer));
                    for (std::size_t g = chunks[i].g0, at = 0; g < chunks[i].g1; ++g, at += 4) {
                        if (!rates.empty()) rates[g] = {r4[at], r4[at + 1], r4[at + 2]};
                        if (!accel.empty()) accel[g] = {a4[at], a4[at + 1], a4[at + 2]};
                    }
                }
        }
        for (std::size_t i = c0; i < c1; ++i) {
            const std::uint32_t f = flags[i - c0];
            if (f == 0xffffffffu) continue;
            const std::size_t g = chunks[i].g0 + f;
            // The track of query g: the last j with qoff[j] <= g (tracks without queries skipped).
            const std::size_t j = std::size_t(std::upper_bound(qoff.begin(), qoff.end(), std::uint32_t(g)) - qoff.begin()) - 1;
            throw trackRangeError(spline ? "sampleRotationSplines" : "sampleTracks", tracks, j, g, qt[g]);
        }
        c0 = c1;
    }
}

}  // namespace

void sampleTracksWith(Context::Impl& ctx, SlerpPath path, const KeyframeTracks& tracks, std::span<const std::uint32_t> qoff,
                      std::span<const double> qt, std::span<Quat> out, TrackOptions opt, gpu::SlerpWorkspace* ws) {
    checkTracks("sampleTracks", tracks, qoff, qt.size(), out.size(), opt.interp);
    // Tracks beyond the device's float32 range: sampled in double on the host after the device's run.
    const std::vector<char> host = hostTracks(tracks, opt.interp);
    runTracks(ctx, path, tracks, qoff, qt, out, opt, ws, nullptr, {}, {}, &host);
    if (!host.empty()) sampleTracksOnHost(tracks, qoff, qt, out, opt, host);
}

void sampleSplinesWith(Context::Impl& ctx, SlerpPath path, const RotationSplines& s, std::span<const std::uint32_t> qoff,
                       std::span<const double> qt, std::span<Quat> out, std::span<Vec3> rates, std::span<Vec3> accel,
                       Extrapolate extrapolate, gpu::SlerpWorkspace* ws) {
    const std::size_t nt = s.tracks(), nk = s.keys.size();
    if (s.keyOffsets.empty() || s.times.size() != nk || s.coeffs.size() != 3 * (nk - nt))
        throw InvalidArgument("quatvk::sampleRotationSplines: the RotationSplines are not as fitRotationSplines makes them");
    // Keys as float32, not zero-filled first (every element is written).
    std::unique_ptr<Quat[]> keys(new Quat[nk]);
    for (std::size_t k = 0; k < nk; ++k) keys[k] = {float(s.keys[k].x), float(s.keys[k].y), float(s.keys[k].z), float(s.keys[k].w)};
    // Per key (the segment starting there), 6 texels: the cubic about tau = 0 (c3, c2, c1) and about
    // tau = dt (e2, e1, R: r(dt + s) = ((c3 s + e2) s + e1) s + R), so that the device evaluates
    // the expansion about the nearer end (smaller terms, less float32 cancellation). The last key
    // of a track starts no segment: zeros. Written chunk by chunk straight into the device's
    // buffers (no host array of 96 bytes per key).
    std::vector<char> host;  // tracks sampled on the host (hostSplineTracks, after the checks below)
    const SplineWriter writeCoeffs = [&s, &host](std::size_t k0, std::size_t k1, float* dst) {
        std::size_t j = std::size_t(std::upper_bound(s.keyOffsets.begin(), s.keyOffsets.end(), std::uint32_t(k0)) - s.keyOffsets.begin()) - 1;
        for (std::size_t k = k0; k < k1; ++k) {
            while (k >= s.keyOffsets[j + 1]) ++j;
            float* d = dst + 24 * (k - k0);
            if (k + 1 >= s.keyOffsets[j + 1] || (!host.empty() && host[j])) {  // no segment, or sampled on the host
                std::fill(d, d + 24, 0.0f);
                continue;
            }
            Vec3d all[6];
            splineSegment(s, j, k, all);
            for (int i = 0; i < 6; ++i) {
                d[4 * i] = float(all[i].x);
                d[4 * i + 1] = float(all[i].y);
                d[4 * i + 2] = float(all[i].z);
                d[4 * i + 3] = 0.0f;
            }
        }
    };
    const KeyframeTracks view{s.keyOffsets, s.times, std::span<const Quat>(keys.get(), nk)};
    checkTracks("sampleRotationSplines", view, qoff, qt.size(), out.size());
    for (std::size_t j = 0; j < nt; ++j)
        if (s.keyOffsets[j + 1] - s.keyOffsets[j] < 2)
            throw InvalidArgument("quatvk::sampleRotationSplines: track " + std::to_string(j) + " has one key");
    if ((!rates.empty() && rates.size() != qt.size()) || (!accel.empty() && accel.size() != qt.size()))
        throw InvalidArgument("quatvk::sampleRotationSplines: rates and accelerations, where given, need one element per query");
    host = hostSplineTracks(s, !rates.empty() || !accel.empty());
    // Queries the host evaluates in double (after the device's run, which samples them at stand-in
    // times or as it can): every query of a track beyond the device's range, and with extend every
    // query outside its track's key range (the end cubic, continued, grows like u^3: float32 cannot
    // follow it). Refused before any work: what the CPU reference refuses (extend's reach included).
    std::vector<std::size_t> hostQueries;
    for (std::size_t j = 0; j < nt; ++j) {
        const bool all = !host.empty() && host[j];
        if (!all && extrapolate != Extrapolate::extend) continue;
        const double ta = s.times[s.keyOffsets[j]], tb = s.times[s.keyOffsets[j + 1] - 1];
        for (std::size_t g = qoff[j]; g < qoff[j + 1]; ++g) {
            const bool outside = !(qt[g] >= ta && qt[g] <= tb);
            if (all || outside) checkSplineQuery("sampleRotationSplines", s, j, g, qt[g], extrapolate);
            if (all || outside) hostQueries.push_back(g);
        }
    }
    runTracks(ctx, path, view, qoff, qt, out, {Interp::slerp, extrapolate}, ws, &writeCoeffs, rates, accel, &host);
    std::size_t j = 0;
    for (std::size_t g : hostQueries) {
        while (qoff[j + 1] <= g) ++j;
        sampleSplineOnHost(s, j, g, qt[g], extrapolate, out[g], rates.empty() ? nullptr : &rates[g],
                           accel.empty() ? nullptr : &accel[g]);
    }
}

}  // namespace quatvk::detail

namespace quatvk::gpu {

void slerp(Context& ctx, std::span<const Quat> q0, std::span<const Quat> q1, std::span<const float> t, std::span<Quat> out) {
    detail::slerpPairs(ctx, detail::SlerpPath::automatic, false, q0, q1, t, out);
}

void nlerp(Context& ctx, std::span<const Quat> q0, std::span<const Quat> q1, std::span<const float> t, std::span<Quat> out) {
    detail::slerpPairs(ctx, detail::SlerpPath::automatic, true, q0, q1, t, out);
}

void sampleTracks(Context& ctx, const KeyframeTracks& tracks, std::span<const std::uint32_t> queryOffsets,
                  std::span<const double> queryTimes, std::span<Quat> out, TrackOptions options) {
    detail::sampleTracksWith(ctx, detail::SlerpPath::automatic, tracks, queryOffsets, queryTimes, out, options);
}

void sampleTracks(Context& ctx, const KeyframeTracks& tracks, std::span<const std::uint32_t> queryOffsets,
                  std::span<const double> queryTimes, std::span<Quat> out, bool clamp) {
    detail::sampleTracksWith(ctx, detail::SlerpPath::automatic, tracks, queryOffsets, queryTimes, out,
                             {Interp::slerp, clamp ? Extrapolate::clamp : Extrapolate::error});
}

SlerpWorkspace::SlerpWorkspace(Context& ctx) : impl_(std::make_unique<Impl>(detail::implOf(ctx))) {}
// The buffers go back to the Context (paged in already): the next call, one-shot or not, reuses them.
SlerpWorkspace::~SlerpWorkspace() = default;
SlerpWorkspace::SlerpWorkspace(SlerpWorkspace&&) noexcept = default;
SlerpWorkspace& SlerpWorkspace::operator=(SlerpWorkspace&&) noexcept = default;

void SlerpWorkspace::slerp(std::span<const Quat> q0, std::span<const Quat> q1, std::span<const float> t, std::span<Quat> out) {
    detail::slerpPairs(impl_->slots.owner(), detail::SlerpPath::automatic, false, q0, q1, t, out, this);
}

void SlerpWorkspace::nlerp(std::span<const Quat> q0, std::span<const Quat> q1, std::span<const float> t, std::span<Quat> out) {
    detail::slerpPairs(impl_->slots.owner(), detail::SlerpPath::automatic, true, q0, q1, t, out, this);
}

void SlerpWorkspace::sampleTracks(const KeyframeTracks& tracks, std::span<const std::uint32_t> queryOffsets,
                                  std::span<const double> queryTimes, std::span<Quat> out, TrackOptions options) {
    detail::sampleTracksWith(impl_->slots.owner(), detail::SlerpPath::automatic, tracks, queryOffsets, queryTimes, out, options, this);
}

void sampleRotationSplines(Context& ctx, const RotationSplines& splines, std::span<const std::uint32_t> queryOffsets,
                           std::span<const double> queryTimes, std::span<Quat> out, std::span<Vec3> rates,
                           std::span<Vec3> accelerations, Extrapolate extrapolate) {
    detail::sampleSplinesWith(ctx, detail::SlerpPath::automatic, splines, queryOffsets, queryTimes, out, rates,
                              accelerations, extrapolate);
}

void SlerpWorkspace::sampleTracks(const KeyframeTracks& tracks, std::span<const std::uint32_t> queryOffsets,
                                  std::span<const double> queryTimes, std::span<Quat> out, bool clamp) {
    sampleTracks(tracks, queryOffsets, queryTimes, out, TrackOptions{Interp::slerp, clamp ? Extrapolate::clamp : Extrapolate::error});
}

std::size_t SlerpWorkspace::bytes() const { return impl_->slots.bytes(); }

}  // namespace quatvk::gpu
