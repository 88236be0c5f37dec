// Internal parts of SLERP shared by the GPU path (ops/slerp.cpp), the CPU reference
// (cpu/slerp.cpp), the tests and the benchmark: the shader-variant switch and the track checks.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "quatvk/slerp.hpp"

namespace quatvk::detail {

/// Which GPU kernels run: fast = RGBA32F texel-buffer loads + u64vec2 stores (needs shaderInt64),
/// plain = storage buffers only. automatic = fast where the device has shaderInt64.
enum class SlerpPath { automatic, fast, plain };

/// The path `automatic` resolves to on this context.
SlerpPath resolveSlerpPath(const Context::Impl& ctx, SlerpPath path);
inline SlerpPath resolveSlerpPath(Context& ctx, SlerpPath path) { return resolveSlerpPath(ctx.impl(), path); }

/// The GPU operations behind quatvk::gpu; ws = nullptr: fresh buffers per call. They take the
/// Context::Impl (what a workspace holds: a move of the Context does not change it).
void slerpPairs(Context::Impl& ctx, SlerpPath path, bool nlerp, std::span<const Quat> q0, std::span<const Quat> q1,
                std::span<const float> t, std::span<Quat> out, gpu::SlerpWorkspace* ws = nullptr);
void sampleTracksWith(Context::Impl& ctx, SlerpPath path, const KeyframeTracks& tracks,
                      std::span<const std::uint32_t> queryOffsets, std::span<const double> queryTimes,
                      std::span<Quat> out, TrackOptions options, gpu::SlerpWorkspace* ws = nullptr);

void sampleSplinesWith(Context::Impl& ctx, SlerpPath path, const RotationSplines& splines,
                       std::span<const std::uint32_t> queryOffsets, std::span<const double> queryTimes,
                       std::span<Quat> out, std::span<Vec3> rates, std::span<Vec3> accelerations,
                       Extrapolate extrapolate, gpu::SlerpWorkspace* ws = nullptr);

inline void slerpPairs(Context& ctx, SlerpPath path, bool nlerp, std::span<const Quat> q0, std::span<const Quat> q1,
                       std::span<const float> t, std::span<Quat> out, gpu::SlerpWorkspace* ws = nullptr) {
    slerpPairs(ctx.impl(), path, nlerp, q0, q1, t, out, ws);
}
inline void sampleTracksWith(Context& ctx, SlerpPath path, const KeyframeTracks& tracks,
                             std::span<const std::uint32_t> queryOffsets, std::span<const double> queryTimes,
                             std::span<Quat> out, TrackOptions options, gpu::SlerpWorkspace* ws = nullptr) {
    sampleTracksWith(ctx.impl(), path, tracks, queryOffsets, queryTimes, out, options, ws);
}
inline void sampleSplinesWith(Context& ctx, SlerpPath path, const RotationSplines& splines,
                              std::span<const std::uint32_t> queryOffsets, std::span<const double> queryTimes,
                              std::span<Quat> out, std::span<Vec3> rates, std::span<Vec3> accelerations,
                              Extrapolate extrapolate, gpu::SlerpWorkspace* ws = nullptr) {
    sampleSplinesWith(ctx.impl(), path, splines, queryOffsets, queryTimes, out, rates, accelerations, extrapolate, ws);
}

/// slerp / nlerp times (both paths): throws InvalidArgument naming the first t that is not
/// finite or has |t| > kSlerpMaxT.
template <class T> void checkSlerpTimes(const char* op, std::span<const T> t) {
    for (std::size_t i = 0; i < t.size(); ++i)
        if (!(t[i] >= T(-kSlerpMaxT) && t[i] <= T(kSlerpMaxT)))
            throw InvalidArgument(std::string("quatvk::") + op + ": t[" + std::to_string(i) + "] = " + std::to_string(double(t[i])) +
                                  " is not a finite time within +-" + std::to_string(long(kSlerpMaxT)) +
                                  " (kSlerpMaxT: extrapolation beyond it has no float32 accuracy left)");
}

/// Structural checks of sampleTracks (both paths): offsets sizes, first and last values, order;
/// every track has a key; key times finite and strictly increasing; out size; tangents present
/// (cubicspline). Throws InvalidArgument naming the track and key. (Host code: cpu/tracks.cpp.)
template <class T>
void checkTracks(const char* op, const KeyframeTracksT<T>& tracks, std::span<const std::uint32_t> queryOffsets,
                 std::size_t queries, std::size_t outSize, Interp interp = Interp::slerp);

/// The TrackRangeError of query `query` (time `time`) of track `track`.
template <class T>
TrackRangeError trackRangeError(const char* op, const KeyframeTracksT<T>& tracks, std::size_t track, std::size_t query,
                                double time);

}  // namespace quatvk::detail
