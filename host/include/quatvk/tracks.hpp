// Keyframe tracks, batched: T rotation tracks in CSR layout sampled at many query times in one call,
// by SLERP, NLERP, STEP or glTF 2.0's CUBICSPLINE, with a choice of extrapolation. The GPU path
// (quatvk::gpu, float32 rotations, Context first) and the double CPU reference (quatvk::cpu) have
// the same semantics. Included by quatvk/slerp.hpp. Guide: docs/guide/tracks.md.
//
// Times are double everywhere (a float32 time is only good to 61 us at t = 600 s). The GPU path
// rebases every track's times on its first key in double on the host and uploads them as
// double-float (hi, lo) pairs; the device's binary search compares pairs and forms the fraction
// (t - t_k) / (t_{k+1} - t_k) from pair differences, so the fraction keeps float32 accuracy for
// tracks up to 10^5 s long with keys 1 ms apart. A track whose times those pairs cannot hold (two
// keys less than 1e-30 s apart, or a span over 1e30 s; for cubicspline also a Hermite term, a key
// component or interval x tangent component, over 1e37) is sampled in double on the host instead,
// as the CPU reference does, in the same call: any finite key times give the reference's answer.
//
// Layout: track j has the keys keyOffsets[j] .. keyOffsets[j + 1] - 1 (at least one) at strictly
// increasing finite times, and the queries queryOffsets[j] .. queryOffsets[j + 1] - 1 (any order,
// any number). out[g] is the sample of query g.
//
// Modes (TrackOptions::interp), for a query at t in [times[k], times[k + 1]], u = (t - t_k) / (t_{k+1} - t_k):
//   slerp        slerp(keys[k], keys[k + 1], u), shortest arc between consecutive keys (glTF LINEAR,
//                scipy's Slerp). Exactly on an interior key: that key (normalised).
//   nlerp        normalize((1 - u) a + u b) of the normalised keys, shortest arc (cheap, not
//                constant speed; equals slerp at u = 0, 1/2, 1).
//   step         keys[k] for t in [t_k, t_{k+1}), the last key at the last key time (glTF STEP).
//   cubicspline  glTF CUBICSPLINE: with d = t_{k+1} - t_k, the Hermite cubic on the components
//                  p = (2u^3 - 3u^2 + 1) v_k + d (u^3 - 2u^2 + u) b_k + (-2u^3 + 3u^2) v_{k+1} + d (u^3 - u^2) a_{k+1}
//                then normalised; v = keys, a = inTangents, b = outTangents (each keys.size()
//                elements; required in this mode, ignored otherwise). No sign flips: keys and
//                tangents are used as given (glTF's exporters make them consistent).
// Every mode normalises the result (keys need not be unit). A track with ONE key is constant in
// every mode and for every time (a NaN time is still an error).
//
// Extrapolation (TrackOptions::extrapolate), for a query outside [first key time, last key time]:
//   error   (default; scipy's) TrackRangeError naming the first such query (track, index, time).
//   clamp   the time is clamped to the range first (the end key's value).
//   extend  the first (last) interval's motion continues at constant angular velocity: SLERP
//           extrapolation of that interval's two keys, slerp(k_0, k_1, u) with u < 0 (u > 1); for
//           nlerp and cubicspline the same SLERP extrapolation of the end interval's two keys (their
//           average motion); for step, the end key (a step track does not move).
// extend reaches |u| <= kSlerpMaxT (65536, slerp's bound on t); a query beyond, or at an infinite
// time, is a TrackRangeError with its fraction (TrackRangeError::fraction). clamp takes infinite
// times (the end keys). A NaN query time is an error in every mode. On error the contents of
// `out` are unspecified (the GPU writes NaNs for the bad queries).
//
// Accuracy of the GPU path against the double reference (every component, unit keys):
//   slerp, nlerp, step: <= kSlerpTol = 1e-6 inside the range (step: exact for unit keys);
//   cubicspline: <= 2e-6 where the Hermite sum p has |p| >= 0.5 (sign-consistent keys, moderate
//                tangents, as exporters write them); the error grows like 1e-7 / |p| (normalising
//                a short p amplifies the float32 rounding of the sum);
//   extend: <= kSlerpTol * max(1, |u|) with u the extrapolated fraction (result renormalised);
//   rotation splines (gpu::sampleRotationSplines): <= 2e-6 inside the range; outside it (extend)
//                the queries are evaluated in double on the host: the CPU reference's (scipy's)
//                value rounded to float32.
// Measured numbers: docs/guide/tracks.md.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "quatvk/context.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/types.hpp"

namespace quatvk {

/// How a track is interpolated between keys (glTF 2.0 sampler modes plus NLERP).
enum class Interp { slerp, nlerp, step, cubicspline };
/// What a query outside its track's key range gives.
enum class Extrapolate { error, clamp, extend };

struct TrackOptions {
    Interp interp = Interp::slerp;
    Extrapolate extrapolate = Extrapolate::error;
};

/// Keyframes of T tracks in CSR layout (see above). keyOffsets has T + 1 entries, starting at 0
/// and ending at times.size() == keys.size(). Times are double; T is the rotations' scalar type.
template <class T> struct KeyframeTracksT {
    std::span<const std::uint32_t> keyOffsets;
    std::span<const double> times;
    std::span<const QuatT<T>> keys;
    std::span<const QuatT<T>> inTangents = {};   ///< cubicspline only: a_k (glTF in-tangent)
    std::span<const QuatT<T>> outTangents = {};  ///< cubicspline only: b_k (glTF out-tangent)
    std::size_t tracks() const { return keyOffsets.empty() ? 0 : keyOffsets.size() - 1; }
};
using KeyframeTracks = KeyframeTracksT<float>;
using KeyframeTracksd = KeyframeTracksT<double>;

/// A query outside its track's key range (or with a NaN time) with Extrapolate::error; with
/// Extrapolate::extend, a query farther out than kSlerpMaxT (65536) end intervals (|u| > kSlerpMaxT,
/// infinite times included: the rule of slerp's t; beyond it float32 keeps no accuracy) or a
/// NaN time. Extrapolate::clamp takes every time but NaN, infinities included.
class TrackRangeError : public InvalidArgument {
public:
    TrackRangeError(const std::string& what, std::size_t trackIndex, std::size_t queryIndex, double queryTime,
                    double u = 0)
        : InvalidArgument(what), track(trackIndex), query(queryIndex), time(queryTime), fraction(u) {}
    std::size_t track;  ///< track index (0-based)
    std::size_t query;  ///< index into queryTimes
    double time;        ///< the query's time
    double fraction;    ///< extend: the extrapolated fraction u of the end interval (|u| > kSlerpMaxT); else 0
};

/// The names used by the CLI and messages ("slerp", "nlerp", "step", "cubicspline"; "error",
/// "clamp", "extend").
const char* name(Interp i);
const char* name(Extrapolate e);

}  // namespace quatvk

namespace quatvk::cpu {

/// queryOffsets: T + 1 entries (0 .. queryTimes.size()); out.size() == queryTimes.size().
/// Structural errors (offsets, empty tracks, key times not strictly increasing or not finite,
/// missing tangents for cubicspline) throw InvalidArgument naming the track and key; range errors
/// throw TrackRangeError. Arithmetic in double.
template <class T>
void sampleTracks(const KeyframeTracksT<T>& tracks, std::span<const std::uint32_t> queryOffsets,
                  std::span<const double> queryTimes, std::span<QuatT<T>> out, TrackOptions options = {});
/// The same, slerp with clamp = Extrapolate::clamp (true) or Extrapolate::error (false).
template <class T>
void sampleTracks(const KeyframeTracksT<T>& tracks, std::span<const std::uint32_t> queryOffsets,
                  std::span<const double> queryTimes, std::span<QuatT<T>> out, bool clamp);

}  // namespace quatvk::cpu

namespace quatvk::gpu {

/// The GPU path (one dispatch per chunk of tracks; many tracks and queries per dispatch). See
/// also SlerpWorkspace::sampleTracks (quatvk/slerp.hpp) for repeated calls.
void sampleTracks(Context& ctx, const KeyframeTracks& tracks, std::span<const std::uint32_t> queryOffsets,
                  std::span<const double> queryTimes, std::span<Quat> out, TrackOptions options = {});
void sampleTracks(Context& ctx, const KeyframeTracks& tracks, std::span<const std::uint32_t> queryOffsets,
                  std::span<const double> queryTimes, std::span<Quat> out, bool clamp);

}  // namespace quatvk::gpu

// ---- Smooth rotation splines (scipy.spatial.transform.RotationSpline semantics, batched) ---------
//
// Per track (at least two keys, strictly increasing times): the rotation between consecutive keys
// k, k + 1 is key_k * exp(r(tau)), tau = t - t_k, with r a cubic in tau (r(0) = 0, r(t_{k+1} - t_k)
// = the rotation vector of key_k^-1 key_{k+1}); the angular rates at the interior keys are solved so
// that rate and acceleration are continuous (a block-tridiagonal system with the nonlinear term
// iterated, at most 10 times, to 1e-9 relative, as scipy 1.10 does), the end rates are the end
// intervals' mean rates. Fitted on the host in double; sampled in double on the CPU or in float32
// on the GPU (rotations, and on request rates and accelerations).
// Outside a track's range: error (Extrapolate::error, the default), the end key's rotation with zero
// rate and acceleration (clamp), or scipy's behaviour (extend: the end segment's cubic continued,
// evaluated in double on both paths). extend reaches |u| <= kSlerpMaxT (65536) end intervals, as for
// keyframe tracks: a query farther out (or at an infinite time) is a TrackRangeError with its
// fraction (the cubic grows like u^3: beyond, double keeps no accuracy, and it overflows far out).
// The fit needs key spacings from 1e-99 to 1e99 s (the cubic's coefficients are per s^3). On the
// GPU, a track whose segment cubics do not fit float32 is sampled in double on the host.
// Rates are the angular velocity (rad/s) and acceleration (rad/s^2) as scipy's spline(t, 1) and
// spline(t, 2) return them.

namespace quatvk {

/// Fitted splines of T tracks: the keys (normalised, double) and, per segment, the cubic's
/// coefficients r(tau) = ((c3 tau + c2) tau + c1) tau (3 Vec3d per segment, segment k of track j at
/// index k - j, i.e. keys minus tracks segments in all).
struct RotationSplines {
    std::vector<std::uint32_t> keyOffsets;
    std::vector<double> times;
    std::vector<Quatd> keys;
    std::vector<Vec3d> coeffs;  ///< per segment: c3, c2, c1
    std::size_t tracks() const { return keyOffsets.empty() ? 0 : keyOffsets.size() - 1; }
};

}  // namespace quatvk

namespace quatvk::cpu {

/// Fits every track (InvalidArgument naming the track for fewer than two keys or bad times).
template <class T> RotationSplines fitRotationSplines(const KeyframeTracksT<T>& tracks);

/// Samples the splines: out[g] (and where not empty rates[g], accelerations[g], each of
/// queryTimes.size() elements) for query g of its track (queryOffsets as for sampleTracks).
/// Range errors throw TrackRangeError.
void sampleRotationSplines(const RotationSplines& splines, std::span<const std::uint32_t> queryOffsets,
                           std::span<const double> queryTimes, std::span<Quatd> out, std::span<Vec3d> rates = {},
                           std::span<Vec3d> accelerations = {}, Extrapolate extrapolate = Extrapolate::error);

}  // namespace quatvk::cpu

namespace quatvk::gpu {

/// Fitted splines sampled on the GPU (float32): the cubic in rotation vectors per query, then
/// key * exp(r); where rates / accelerations are not empty (queryTimes.size() elements each) also
/// the angular rate (rad/s) and acceleration (rad/s^2), as cpu::sampleRotationSplines.
void sampleRotationSplines(Context& ctx, const RotationSplines& splines, std::span<const std::uint32_t> queryOffsets,
                           std::span<const double> queryTimes, std::span<Quat> out, std::span<Vec3> rates = {},
                           std::span<Vec3> accelerations = {}, Extrapolate extrapolate = Extrapolate::error);

}  // namespace quatvk::gpu
