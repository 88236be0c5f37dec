// Rigid-motion keyframe tracks, batched: T tracks, each a rotation channel (quatvk/tracks.hpp, every
// mode as there) and a translation channel (glTF's TRS translation sampler: LINEAR, STEP or
// CUBICSPLINE on 3-vectors), sampled at the same query times in one call into poses (x, y, z, w,
// tx, ty, tz: quatvk/pose.hpp). The GPU path (quatvk::gpu, float32) and the double CPU reference
// (quatvk::cpu) have the same semantics.
//
// Layout: the two channels are CSR track sets of the same number of tracks, each with its own key
// offsets and key times (glTF's channels have their own samplers); track j's queries are
// queryOffsets[j] .. queryOffsets[j + 1] - 1 for both. Key times of each channel follow the rules
// of quatvk/tracks.hpp (at least one key per track, strictly increasing, finite), and so do the query
// times (double, any order; a NaN time is an error; long clock times keep their precision: the GPU
// rebases on each track's first key in double).
//
// Translation modes (TranslationInterp), for a query at t in [t_k, t_{k+1}], u = (t - t_k) / (t_{k+1} - t_k):
//   linear       (1 - u) v_k + u v_{k+1} (glTF LINEAR; exact on the keys).
//   step         v_k for t in [t_k, t_{k+1}), the last key at the last key time (glTF STEP).
//   cubicspline  glTF CUBICSPLINE, d = t_{k+1} - t_k:
//                  p = (2u^3 - 3u^2 + 1) v_k + d (u^3 - 2u^2 + u) b_k + (-2u^3 + 3u^2) v_{k+1} + d (u^3 - u^2) a_{k+1}
//                with a = inTangents, b = outTangents (required in this mode only). Not normalised.
// A translation track of one key is constant. Outside a track's range, the extrapolation of the
// call (RigidTrackOptions::extrapolate) applies to both channels: error (TrackRangeError), clamp
// (the end key), extend (rotation: as quatvk/tracks.hpp; translation: the end interval's line,
// (1 - u) v_k + u v_{k+1} with u < 0 or u > 1, for linear and cubicspline; step holds the end key).
// extend reaches |u| <= kSlerpMaxT (65536) end intervals on both channels, as for rotations.
// Errors: the rotation channel's first, then the translation channel's; a translation error's
// message names "translation". On error `out` is unspecified.
//
// Accuracy of the GPU translation against the double reference, per component: <= 2e-6 x
// max(1, the largest |component| of the track's keys, and for cubicspline of d x its tangents);
// extend: times max(1, |u|) (as `quatvk sample --check` measures it). Rotations: quatvk/tracks.hpp.
// The GPU path runs the tracks kernel once per channel (shaders/slerp_tracks.comp, VECTOR 1 for
// translations); the rotation half of each pose is bit for bit gpu::sampleTracks' result.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "quatvk/context.hpp"
#include "quatvk/pose.hpp"
#include "quatvk/tracks.hpp"
#include "quatvk/types.hpp"

namespace quatvk {

/// The translation channel's modes (glTF's sampler interpolations).
enum class TranslationInterp { linear, step, cubicspline };

/// "linear", "step", "cubicspline".
const char* name(TranslationInterp i);

/// Translation keyframes of T tracks in CSR layout: keyOffsets (T + 1 entries, 0 .. values.size()),
/// one time per value.
template <class T> struct TranslationTracksT {
    std::span<const std::uint32_t> keyOffsets;
    std::span<const double> times;
    std::span<const Vec3T<T>> values;
    std::span<const Vec3T<T>> inTangents = {};   ///< cubicspline only: a_k (glTF in-tangent)
    std::span<const Vec3T<T>> outTangents = {};  ///< cubicspline only: b_k (glTF out-tangent)
    std::size_t tracks() const { return keyOffsets.empty() ? 0 : keyOffsets.size() - 1; }
};
using TranslationTracks = TranslationTracksT<float>;
using TranslationTracksd = TranslationTracksT<double>;

/// A rigid-motion track set: both channels, the same number of tracks.
template <class T> struct RigidTracksT {
    KeyframeTracksT<T> rotation;
    TranslationTracksT<T> translation;
};
using RigidTracks = RigidTracksT<float>;
using RigidTracksd = RigidTracksT<double>;

struct RigidTrackOptions {
    Interp rotation = Interp::slerp;
    TranslationInterp translation = TranslationInterp::linear;
    Extrapolate extrapolate = Extrapolate::error;
};

}  // namespace quatvk

namespace quatvk::cpu {

/// The translation channel alone (double arithmetic). out.size() == queryTimes.size().
template <class T>
void sampleTranslationTracks(const TranslationTracksT<T>& tracks, std::span<const std::uint32_t> queryOffsets,
                             std::span<const double> queryTimes, std::span<Vec3T<T>> out,
                             TranslationInterp interp = TranslationInterp::linear,
                             Extrapolate extrapolate = Extrapolate::error);

/// Both channels: out[g] = {rotation sample, translation sample} of query g.
template <class T>
void sampleRigidTracks(const RigidTracksT<T>& tracks, std::span<const std::uint32_t> queryOffsets,
                       std::span<const double> queryTimes, std::span<PoseT<T>> out, RigidTrackOptions options = {});

}  // namespace quatvk::cpu

namespace quatvk::gpu {

void sampleTranslationTracks(Context& ctx, const TranslationTracks& tracks, std::span<const std::uint32_t> queryOffsets,
                             std::span<const double> queryTimes, std::span<Vec3> out,
                             TranslationInterp interp = TranslationInterp::linear,
                             Extrapolate extrapolate = Extrapolate::error);

/// Both channels in one call (the tracks kernel runs once per channel; the results are interleaved
/// into poses on the host).
void sampleRigidTracks(Context& ctx, const RigidTracks& tracks, std::span<const std::uint32_t> queryOffsets,
                       std::span<const double> queryTimes, std::span<Pose> out, RigidTrackOptions options = {});

}  // namespace quatvk::gpu
