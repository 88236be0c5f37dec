// The GPU translation channel with a choice of kernel variant (ops/rigid_tracks.cpp), for the tests.
#pragma once

#include <cstdint>
#include <span>

#include "ops/slerp_internal.hpp"
#include "quatvk/rigid_tracks.hpp"

namespace quatvk::ops {

/// gpu::sampleTranslationTracks on the kernel variant `path` (fast: texel loads; plain: storage buffers).
void sampleTranslationTracksWith(Context& ctx, SlerpPath path, const TranslationTracks& tracks,
                                 std::span<const std::uint32_t> queryOffsets, std::span<const double> queryTimes,
                                 std::span<Vec3> out, TranslationInterp interp, Extrapolate extrapolate);

}  // namespace quatvk::ops
