// Internal parts of SLERP shared by the GPU path (ops/slerp_pairs.cpp, tracks.cpp, splines.cpp), the CPU reference
// (cpu/slerp.cpp), the tests and the benchmark: the shader-variant switch and the track checks.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "common/impl_access.hpp"
#include "quatvk/slerp.hpp"
#include "quatvk/tracks.hpp"

namespace quatvk::detail {

/// fitRotationSplines' range of key spacings (s): the cubic's coefficients (per s^3) stay finite and
/// non-zero in double.
inline constexpr double kSplineMinSpacing = 1e-99, kSplineMaxSpacing = 1e99;

/// One rotation-spline query of the CPU reference (cpu::sampleRotationSplines), shared with the GPU
/// path's host evaluation: checkSplineQuery throws the TrackRangeError of query g (track j, time t)
/// where `ex` refuses it (NaN; outside the range with error; beyond extend's reach, |u| > kSlerpMaxT
/// end intervals); sampleSplineAt evaluates a query that passed it, in double (rate, acc: where not
/// null).
void checkSplineQuery(const char* op, const RotationSplines& s, std::size_t j, std::size_t g, double t, Extrapolate ex);
void sampleSplineAt(const RotationSplines& s, std::size_t j, double t, Extrapolate ex, Quatd& q, Vec3d* rate,
                    Vec3d* acc);

}  // namespace quatvk::detail

namespace quatvk::ops {

/// The device's double-float times (ops/tracks.cpp): a track of two or more keys is sampled on the
/// device where every key spacing is at least kDeviceMinSpacing and its span at most kDeviceMaxSpan
/// (seconds); other tracks are sampled in double on the host (ops/track_range.cpp).
inline constexpr double kDeviceMinSpacing = 1e-30, kDeviceMaxSpan = 1e30;

/// Per track, 1 where the GPU sampler evaluates it on the host instead (times beyond the device's
/// range; cubicspline: Hermite terms beyond float32); empty where every track is on the device.
std::vector<char> hostTracks(const KeyframeTracks& tracks, Interp interp);
/// The tracks marked in `host` sampled by the CPU reference (double, rounded to float32) into out;
/// its TrackRangeError named as in the whole call.
void sampleTracksOnHost(const KeyframeTracks& tracks, std::span<const std::uint32_t> queryOffsets,
                        std::span<const double> queryTimes, std::span<Quat> out, TrackOptions options,
                        const std::vector<char>& host);
/// The 6 device vectors of segment k (track j) of a rotation spline: the cubic about tau = 0 (c3, c2,
/// c1) and about tau = dt (e2, e1, R: r(dt + s) = ((c3 s + e2) s + e1) s + R).
void splineSegment(const RotationSplines& s, std::size_t j, std::size_t k, Vec3d all[6]);
/// As hostTracks for rotation splines: also where a segment's device vectors (or, withRates, its
/// rate and acceleration terms) do not fit float32.
std::vector<char> hostSplineTracks(const RotationSplines& s, bool withRates);
/// One query evaluated on the host (sampleSplineAt, rounded to float32); InvalidArgument naming the
/// query where the result (rotation, rate or acceleration) does not fit float32.
void sampleSplineOnHost(const RotationSplines& s, std::size_t j, std::size_t g, double t, Extrapolate ex, Quat& q,
                        Vec3* rate, Vec3* acc);

/// Which GPU kernels run: fast = RGBA32F texel-buffer loads + u64vec2 stores (needs shaderInt64),
/// plain = storage buffers only. automatic = fast where the device has shaderInt64.
enum class SlerpPath { automatic, fast, plain };

/// The path `automatic` resolves to on this context.
SlerpPath resolveSlerpPath(const Context::Impl& ctx, SlerpPath path);
inline SlerpPath resolveSlerpPath(Context& ctx, SlerpPath path) { return resolveSlerpPath(detail::implOf(ctx), path); }

/// The GPU operations behind quatvk::gpu; ws = nullptr: fresh buffers per call. They take the
/// Context::Impl (what a workspace holds: a move of the Context does not change it).
/// checkTimes = false (tests only): skip the host's check of t (checkSlerpTimes), so that a
/// non-finite t reaches the kernel and its input flag (Context::lastInputFlag).
void slerpPairs(Context::Impl& ctx, SlerpPath path, bool nlerp, std::span<const Quat> q0, std::span<const Quat> q1,
                std::span<const float> t, std::span<Quat> out, gpu::SlerpWorkspace* ws = nullptr,
                bool checkTimes = true);
void sampleTracksWith(Context::Impl& ctx, SlerpPath path, const KeyframeTracks& tracks,
                      std::span<const std::uint32_t> queryOffsets, std::span<const double> queryTimes,
                      std::span<Quat> out, TrackOptions options, gpu::SlerpWorkspace* ws = nullptr);

void sampleSplinesWith(Context::Impl& ctx, SlerpPath path, const RotationSplines& splines,
                       std::span<const std::uint32_t> queryOffsets, std::span<const double> queryTimes,
                       std::span<Quat> out, std::span<Vec3> rates, std::span<Vec3> accelerations,
                       Extrapolate extrapolate, gpu::SlerpWorkspace* ws = nullptr);

inline void slerpPairs(Context& ctx, SlerpPath path, bool nlerp, std::span<const Quat> q0, std::span<const Quat> q1,
                       std::span<const float> t, std::span<Quat> out, gpu::SlerpWorkspace* ws = nullptr,
                       bool checkTimes = true) {
    slerpPairs(detail::implOf(ctx), path, nlerp, q0, q1, t, out, ws, checkTimes);
}
inline void sampleTracksWith(Context& ctx, SlerpPath path, const KeyframeTracks& tracks,
                             std::span<const std::uint32_t> queryOffsets, std::span<const double> queryTimes,
                             std::span<Quat> out, TrackOptions options, gpu::SlerpWorkspace* ws = nullptr) {
    sampleTracksWith(detail::implOf(ctx), path, tracks, queryOffsets, queryTimes, out, options, ws);
}
inline void sampleSplinesWith(Context& ctx, SlerpPath path, const RotationSplines& splines,
                              std::span<const std::uint32_t> queryOffsets, std::span<const double> queryTimes,
                              std::span<Quat> out, std::span<Vec3> rates, std::span<Vec3> accelerations,
                              Extrapolate extrapolate, gpu::SlerpWorkspace* ws = nullptr) {
    sampleSplinesWith(detail::implOf(ctx), path, splines, queryOffsets, queryTimes, out, rates, accelerations,
                      extrapolate, ws);
}

}  // namespace quatvk::ops
