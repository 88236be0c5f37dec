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
SlerpPath resolveSlerpPath(Context& ctx, SlerpPath path);

/// The GPU operations behind quatvk::gpu; ws = nullptr: fresh buffers per call.
void slerpPairs(Context& ctx, SlerpPath path, bool nlerp, std::span<const Quat> q0, std::span<const Quat> q1,
                std::span<const float> t, std::span<Quat> out, gpu::SlerpWorkspace* ws = nullptr);
void sampleTracksWith(Context& ctx, SlerpPath path, const KeyframeTracks& tracks,
                      std::span<const std::uint32_t> queryOffsets, std::span<const double> queryTimes,
                      std::span<Quat> out, TrackOptions options, gpu::SlerpWorkspace* ws = nullptr);

void sampleSplinesWith(Context& ctx, SlerpPath path, const RotationSplines& splines,
                       std::span<const std::uint32_t> queryOffsets, std::span<const double> queryTimes,
                       std::span<Quat> out, std::span<Vec3> rates, std::span<Vec3> accelerations,
                       Extrapolate extrapolate, gpu::SlerpWorkspace* ws = nullptr);

}  // namespace quatvk::detail
