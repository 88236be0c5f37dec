// GPU rigid-motion tracks (quatvk/rigid_tracks.hpp): the rotation channel through the keyframe
// sampler (ops/tracks.cpp), the translation channel through the same kernel with VECTOR 1
// (shaders/slerp_tracks.comp) on keys padded to (x, y, z, 0), then interleaved into poses. A
// translation track whose times do not fit the device's double-float pairs (or whose cubic terms
// overflow float32) is sampled in double on the host, as rotation tracks are (ops/track_range.cpp).
#include <cmath>
#include <vector>

#include "common/checks.hpp"
#include "common/impl_access.hpp"
#include "common/vector_tracks.hpp"
#include "ops/rigid_tracks.hpp"
#include "ops/slerp_internal.hpp"
#include "ops/tracks.hpp"
#include "quatvk/rigid_tracks.hpp"

namespace quatvk::ops {
namespace {

/// The translation channel on the device (padded view p; checked by the caller), into out.
void runTranslations(Context::Impl& ctx, const KeyframeTracks& p, std::span<const std::uint32_t> qoff,
                     std::span<const double> qt, std::span<Vec3> out, Interp interp, Extrapolate ex, const char* op,
                     SlerpPath path = SlerpPath::automatic) {
    const std::vector<char> host = hostTracks(p, interp);
    std::vector<Quat> q4(qt.size());
    try {
        runTracks(ctx, path, p, qoff, qt, q4, TrackOptions{interp, ex}, nullptr, nullptr, {}, {}, &host, true);
    } catch (const TrackRangeError& e) {  // named as the translation channel
        throw detail::trackRangeError(op, p, e.track, e.query, e.time, e.fraction);
    }
    for (std::size_t g = 0; g < qt.size(); ++g) out[g] = {q4[g].x, q4[g].y, q4[g].z};
    for (std::size_t j = 0; j < host.size(); ++j) {
        if (!host[j] || qoff[j + 1] == qoff[j]) continue;
        const std::size_t k0 = p.keyOffsets[j], nk = p.keyOffsets[j + 1] - k0;
        const std::size_t g0 = qoff[j], nq = qoff[j + 1] - g0;
        const std::uint32_t ko[2] = {0, std::uint32_t(nk)}, qo[2] = {0, std::uint32_t(nq)};
        KeyframeTracks one{ko, p.times.subspan(k0, nk), p.keys.subspan(k0, nk)};
        if (interp == Interp::cubicspline) {
            one.inTangents = p.inTangents.subspan(k0, nk);
            one.outTangents = p.outTangents.subspan(k0, nk);
        }
        try {
            detail::sampleVectorTracks<float>(op, one, qo, qt.subspan(g0, nq), out.subspan(g0, nq), interp, ex);
        } catch (const TrackRangeError& e) {
            throw detail::trackRangeError(op, p, j, g0 + e.query, e.time, e.fraction);
        }
    }
}

}  // namespace

void sampleTranslationTracksWith(Context& ctx, SlerpPath path, const TranslationTracks& tracks,
                                 std::span<const std::uint32_t> queryOffsets, std::span<const double> queryTimes,
                                 std::span<Vec3> out, TranslationInterp interp, Extrapolate extrapolate) {
    const char* op = "sampleTranslationTracks";
    const detail::PaddedTranslations<float> p(tracks, interp == TranslationInterp::cubicspline);
    const Interp mode = detail::asInterp(interp);
    detail::checkTracks(op, p.view, queryOffsets, queryTimes.size(), out.size(), mode);
    runTranslations(detail::implOf(ctx), p.view, queryOffsets, queryTimes, out, mode, extrapolate, op, path);
}

}  // namespace quatvk::ops

namespace quatvk::gpu {

void sampleTranslationTracks(Context& ctx, const TranslationTracks& tracks, std::span<const std::uint32_t> queryOffsets,
                             std::span<const double> queryTimes, std::span<Vec3> out, TranslationInterp interp,
                             Extrapolate extrapolate) {
    ops::sampleTranslationTracksWith(ctx, ops::SlerpPath::automatic, tracks, queryOffsets, queryTimes, out, interp,
                                     extrapolate);
}

void sampleRigidTracks(Context& ctx, const RigidTracks& tracks, std::span<const std::uint32_t> queryOffsets,
                       std::span<const double> queryTimes, std::span<Pose> out, RigidTrackOptions options) {
    detail::checkRigidTracks("sampleRigidTracks", tracks);
    const detail::PaddedTranslations<float> p(tracks.translation,
                                              options.translation == TranslationInterp::cubicspline);
    const Interp mode = detail::asInterp(options.translation);
    // Both channels' structure checked before any work (the rotation's first).
    detail::checkTracks("sampleRigidTracks", tracks.rotation, queryOffsets, queryTimes.size(), out.size(),
                        options.rotation);
    detail::checkTracks(detail::kTranslationOp, p.view, queryOffsets, queryTimes.size(), out.size(), mode);
    std::vector<Quat> q(out.size());
    std::vector<Vec3> t(out.size());
    Context::Impl& impl = detail::implOf(ctx);
    try {
        ops::sampleTracksWith(impl, ops::SlerpPath::automatic, tracks.rotation, queryOffsets, queryTimes, q,
                              TrackOptions{options.rotation, options.extrapolate});
    } catch (const TrackRangeError& e) {
        throw detail::trackRangeError(detail::kRotationOp, tracks.rotation, e.track, e.query, e.time, e.fraction);
    }
    ops::runTranslations(impl, p.view, queryOffsets, queryTimes, t, mode, options.extrapolate, detail::kTranslationOp);
    for (std::size_t g = 0; g < out.size(); ++g) out[g] = {q[g], t[g]};
}

}  // namespace quatvk::gpu
