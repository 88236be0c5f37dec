// Internal parts of SLERP shared by the GPU path (ops/slerp.cpp), the CPU reference
// (cpu/slerp.cpp), the tests and the benchmark: the shader-variant switch and the track checks.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "common/impl_access.hpp"
#include "quatvk/slerp.hpp"

namespace quatvk::detail {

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
                std::span<const float> t, std::span<Quat> out, gpu::SlerpWorkspace* ws = nullptr, bool checkTimes = true);
void sampleTracksWith(Context::Impl& ctx, SlerpPath path, const KeyframeTracks& tracks,
                      std::span<const std::uint32_t> queryOffsets, std::span<const double> queryTimes,
                      std::span<Quat> out, TrackOptions options, gpu::SlerpWorkspace* ws = nullptr);

void sampleSplinesWith(Context::Impl& ctx, SlerpPath path, const RotationSplines& splines,
                       std::span<const std::uint32_t> queryOffsets, std::span<const double> queryTimes,
                       std::span<Quat> out, std::span<Vec3> rates, std::span<Vec3> accelerations,
                       Extrapolate extrapolate, gpu::SlerpWorkspace* ws = nullptr);

inline void slerpPairs(Context& ctx, SlerpPath path, bool nlerp, std::span<const Quat> q0, std::span<const Quat> q1,
                       std::span<const float> t, std::span<Quat> out, gpu::SlerpWorkspace* ws = nullptr, bool checkTimes = true) {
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
    sampleSplinesWith(detail::implOf(ctx), path, splines, queryOffsets, queryTimes, out, rates, accelerations, extrapolate, ws);
}

}  // namespace quatvk::detail
