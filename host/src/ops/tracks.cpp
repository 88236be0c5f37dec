// GPU keyframe tracks (shaders/slerp_tracks.comp: ShaderIds slerp_tracks, slerp_tracks_plain).
// Semantics: quatvk/tracks.hpp. The kernels' variants: ops/slerp_pairs.cpp. The host-side tables:
// ops/track_tables.hpp; the host checks and evaluation of track ranges: ops/track_range.cpp.
#include "ops/tracks.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <memory>
#include <vector>

#include "common/checks.hpp"
#include "common/parallel.hpp"
#include "ops/slerp_common.hpp"
#include "ops/slerp_internal.hpp"
#include "ops/track_tables.hpp"
#include "quatvk/tracks.hpp"
#include "vk/vk.hpp"

namespace quatvk::ops {
namespace {

struct TracksPush {
    std::uint32_t n, nTracks, clampMode, flagIndex, mode, pad[3];
};
static_assert(sizeof(TracksPush) == 32);

}  // namespace

using vk::TrackChunk;

void runTracks(Context::Impl& ctx, SlerpPath path, const KeyframeTracks& tracks, std::span<const std::uint32_t> qoff,
               std::span<const double> qt, std::span<Quat> out, TrackOptions opt, gpu::SlerpWorkspace* ws,
               const SplineWriter* spline, std::span<Vec3> rates, std::span<Vec3> accel, HostTracks host, bool vector) {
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
                const double u = detail::extendFraction(tracks.times, k0, k1, qt[g]);
                if (detail::beyondExtend(u)) throw detail::trackRangeError("sampleTracks", tracks, j, g, qt[g], u);
            }
        }
    }

    const bool withRates = spline && (!rates.empty() || !accel.empty());
    // EVEN (spec constant 4): 1 = the kernel with the evenly-spaced guess, for chunks with most of
    // their queries on tracks of evenly spaced keys; 2 = the bucket index, for the other chunks
    // (on the tracks that have a table); 0 = the full binary search (Context::Impl::trackGuess
    // off). All give the same bits.
    auto kernelFor = [&](int search) -> vk::Kernel& {
        std::vector<std::int32_t> spec{spline ? 4 : int(opt.interp), opt.extrapolate == Extrapolate::extend ? 1 : 0,
                                       withRates ? 1 : 0, search};
        if (vector) spec.push_back(1);  // VECTOR (the rotation kernels keep their four constants)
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
            PreparedChunk p = prepareChunk(tracks, qoff, chunks[c1],
                                           spline  ? 112
                                           : cubic ? 48
                                                   : 16,
                                           m.tuning.trackGuess, host);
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
                b.tanIn = spline
                              ? vk::Io::Input{&io.in(nk * 96, fast,
                                                     [&](void* d) { (*spline)(kb, kb + nk, static_cast<float*>(d)); }),
                                              0}
                          : cubic ? io.caller(tracks.inTangents.data() + kb, nk * 16, fast, L.offsetAlignment)
                                  : b.keys;
                b.tanOut = cubic ? io.caller(tracks.outTangents.data() + kb, nk * 16, fast, L.offsetAlignment) : b.keys;
                // The times are split into (hi, lo) pairs straight into the device's buffers.
                b.keyTimes = &io.in(p.keyTimeFloats * 4, fast, [&](void* d) {
                    writeKeyTimes(tracks, c, static_cast<float*>(d), p.keyTimeFloats, host);
                });
                b.times = &io.in(p.queryTimeFloats * 4, fast, [&](void* d) {
                    writeQueryTimes(tracks, p, qt, c, static_cast<float*>(d), endKeys, host);
                });
                // The track table; the bucket tables after it are the kernel's to fill (mode 2).
                b.trackInfo = &io.in(p.trackWords * 4, false, [&](void* d) {
                    std::memcpy(d, p.trackData.data(), p.trackData.size() * 4);
                    if (!m.tuning.trackTablesOnDevice) writeBucketTables(tracks, c, p, static_cast<std::uint32_t*>(d));
                });
                b.qoff = &io.in(p.qoff.data(), p.qoff.size() * 4, false);
                b.groupTracks = &io.in(p.groupTracks.data(), p.groupTracks.size() * 4, false);
                // Results straight into the caller's memory where the device can import it (no
                // readback copy, no fresh device pages to fault in), else read back.
                VkDeviceSize outOff = 0;
                const vk::Buffer* imported =
                    outAliases ? nullptr : io.importOutput(out.data() + c.g0, nq * 16, L.offsetAlignment, outOff);
                b.out =
                    imported ? vk::Io::Input{imported, outOff} : vk::Io::Input{&io.out(nq * 16, out.data() + c.g0), 0};
                b.rate = withRates ? vk::Io::Input{&io.out(nq * 16), 0} : b.out;  // else never written
                b.acc = withRates ? vk::Io::Input{&io.out(nq * 16), 0} : b.out;
                bound.push_back(b);
            }
            vk::Buffer& flagBuf = io.out(flags.size() * 4, flags.data());
            // The evenly-spaced guess where most queries are on even tracks, else the bucket index
            // (tracks without a table get the full search in that kernel too; one kernel for the
            // rest, so that a warm-up call compiles the one later calls use).
            auto searchOf = [&](std::size_t i) {
                const std::size_t chunkQueries = chunks[c0 + i].g1 - chunks[c0 + i].g0;
                return !m.tuning.trackGuess ? 0 : 2 * prep[i].evenQueries > chunkQueries ? 1 : 2;
            };
            auto dispatch = [&](std::size_t i, const TracksPush& pc, std::uint32_t groups, int search) {
                const Bound& b = bound[i];
                const PreparedChunk& p = prep[i];
                if (pc.mode == 0 && search == 1) ++m.counters.trackGuessDispatches;
                if (pc.mode == 0 && search == 2) ++m.counters.trackBucketDispatches;
                if (pc.mode == 2) ++m.counters.trackTableDispatches;
                vk::Kernel& k = kernelFor(search);
                const std::size_t nq = chunks[c0 + i].g1 - chunks[c0 + i].g0, nk = p.koff.back();
                std::vector<vk::Range> r;
                std::vector<VkBufferView> views;
                auto texel = [&](const vk::Io::Input& in, VkDeviceSize bytes) {
                    if (fast)
                        views.push_back(batch.texelView(*in.buffer, in.offset, std::max<VkDeviceSize>(bytes, 16)));
                    else r.push_back({in.buffer, in.offset, std::max<VkDeviceSize>(bytes, 16)});
                };
                texel(b.keys, nk * 16);
                texel({b.keyTimes, 0}, p.keyTimeFloats * 4);
                texel({b.times, 0}, p.queryTimeFloats * 4);
                r.push_back({b.trackInfo, 0, p.trackWords * 4});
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
            // Initialise the error flags and build the bucket tables of the chunks that use them,
            // then sample every chunk.
            TracksPush init{std::uint32_t(flags.size()), 0, 0, 0, 1, {0, 0, 0}};
            dispatch(0, init, 1, 0);
            for (std::size_t i = c0; i < c1; ++i) {
                const PreparedChunk& p = prep[i - c0];
                const bool hasTables = p.trackWords > p.trackData.size();
                if (!m.tuning.trackTablesOnDevice || searchOf(i - c0) != 2 || !hasTables) continue;
                const std::size_t nk = p.koff.back();
                const std::uint64_t perGroup = kWorkgroup * 32;  // QVK_TABLE_KEYS keys per invocation
                const std::uint64_t groups = std::min<std::uint64_t>((nk + perGroup - 1) / perGroup, L.maxGroupsX);
                TracksPush tables{std::uint32_t(nk), std::uint32_t(chunks[i].j1 - chunks[i].j0), 0, 0, 2, {0, 0, 0}};
                dispatch(i - c0, tables, std::uint32_t(groups), 2);
            }
            batch.barrier();
            for (std::size_t i = c0; i < c1; ++i) {
                const TrackChunk& c = chunks[i];
                const std::size_t nq = c.g1 - c.g0;
                TracksPush pc{std::uint32_t(nq),
                              std::uint32_t(c.j1 - c.j0),
                              opt.extrapolate == Extrapolate::clamp ? 1u : 0u,
                              std::uint32_t(i - c0),
                              0,
                              {0, 0, 0}};
                dispatch(i - c0, pc, std::uint32_t((nq + kPerGroup - 1) / kPerGroup), searchOf(i - c0));
            }
            batch.finish();
            if (withRates)
                for (std::size_t i = c0; i < c1; ++i) {
                    const float* r4 = static_cast<const float*>(io.result(*bound[i - c0].rate.buffer));
                    const float* a4 = static_cast<const float*>(io.result(*bound[i - c0].acc.buffer));
                    const std::size_t g0 = chunks[i].g0, nq = chunks[i].g1 - g0;
                    detail::parallelFor(nq, std::size_t(1) << 16, [&](std::size_t q0, std::size_t q1) {
                        for (std::size_t q = q0; q < q1; ++q) {
                            const std::size_t at = 4 * q;
                            if (!rates.empty()) rates[g0 + q] = {r4[at], r4[at + 1], r4[at + 2]};
                            if (!accel.empty()) accel[g0 + q] = {a4[at], a4[at + 1], a4[at + 2]};
                        }
                    });
                }
        }
        for (std::size_t i = c0; i < c1; ++i) {
            const std::uint32_t f = flags[i - c0];
            if (f == 0xffffffffu) continue;
            const std::size_t g = chunks[i].g0 + f;
            // The track of query g: the last j with qoff[j] <= g (tracks without queries skipped).
            const std::size_t j =
                std::size_t(std::upper_bound(qoff.begin(), qoff.end(), std::uint32_t(g)) - qoff.begin()) - 1;
            throw detail::trackRangeError(spline ? "sampleRotationSplines" : "sampleTracks", tracks, j, g, qt[g]);
        }
        c0 = c1;
    }
}

void sampleTracksWith(Context::Impl& ctx, SlerpPath path, const KeyframeTracks& tracks,
                      std::span<const std::uint32_t> qoff, std::span<const double> qt, std::span<Quat> out,
                      TrackOptions opt, gpu::SlerpWorkspace* ws) {
    detail::checkTracks("sampleTracks", tracks, qoff, qt.size(), out.size(), opt.interp);
    // Tracks beyond the device's float32 range: sampled in double on the host after the device's run.
    const std::vector<char> host = hostTracks(tracks, opt.interp);
    runTracks(ctx, path, tracks, qoff, qt, out, opt, ws, nullptr, {}, {}, &host);
    if (!host.empty()) sampleTracksOnHost(tracks, qoff, qt, out, opt, host);
}

}  // namespace quatvk::ops

namespace quatvk::gpu {

void sampleTracks(Context& ctx, const KeyframeTracks& tracks, std::span<const std::uint32_t> queryOffsets,
                  std::span<const double> queryTimes, std::span<Quat> out, TrackOptions options) {
    ops::sampleTracksWith(ctx, ops::SlerpPath::automatic, tracks, queryOffsets, queryTimes, out, options);
}

void sampleTracks(Context& ctx, const KeyframeTracks& tracks, std::span<const std::uint32_t> queryOffsets,
                  std::span<const double> queryTimes, std::span<Quat> out, bool clamp) {
    ops::sampleTracksWith(ctx, ops::SlerpPath::automatic, tracks, queryOffsets, queryTimes, out,
                          {Interp::slerp, clamp ? Extrapolate::clamp : Extrapolate::error});
}

void SlerpWorkspace::sampleTracks(const KeyframeTracks& tracks, std::span<const std::uint32_t> queryOffsets,
                                  std::span<const double> queryTimes, std::span<Quat> out, TrackOptions options) {
    ops::sampleTracksWith(impl_->slots.owner(), ops::SlerpPath::automatic, tracks, queryOffsets, queryTimes, out,
                          options, this);
}

void SlerpWorkspace::sampleTracks(const KeyframeTracks& tracks, std::span<const std::uint32_t> queryOffsets,
                                  std::span<const double> queryTimes, std::span<Quat> out, bool clamp) {
    sampleTracks(tracks, queryOffsets, queryTimes, out,
                 TrackOptions{Interp::slerp, clamp ? Extrapolate::clamp : Extrapolate::error});
}

}  // namespace quatvk::gpu
