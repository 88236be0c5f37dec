// The tracks kernel's run (ops/tracks.cpp), shared by the keyframe sampler (ops/tracks.cpp) and the
// rotation splines (ops/splines.cpp).
#pragma once

#include <cstddef>
#include <functional>
#include <span>

#include "ops/slerp_internal.hpp"
#include "ops/track_tables.hpp"
#include "quatvk/slerp.hpp"
#include "quatvk/tracks.hpp"

namespace quatvk::ops {

/// Writes the device layout of a rotation spline's coefficients, 24 floats per key, for keys
/// [k0, k1) at d (every float, padding included).
using SplineWriter = std::function<void(std::size_t k0, std::size_t k1, float* d)>;

/// The tracks kernel for a glTF mode (spline = nullptr) or a rotation spline (INTERP 4; spline
/// writes each chunk's segment cubics, 6 vec4 per key, into the device's buffer; tracks.keys the
/// normalised keys in float). vector: a translation channel (keys (x, y, z, 0), interp slerp = linear,
/// step, cubicspline; results not normalised: shaders/slerp_tracks.comp, VECTOR 1).
void runTracks(Context::Impl& ctx, SlerpPath path, const KeyframeTracks& tracks, std::span<const std::uint32_t> qoff,
               std::span<const double> qt, std::span<Quat> out, TrackOptions opt, gpu::SlerpWorkspace* ws,
               const SplineWriter* spline, std::span<Vec3> rates = {}, std::span<Vec3> accel = {},
               HostTracks host = nullptr, bool vector = false);

}  // namespace quatvk::ops
