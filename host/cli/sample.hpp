// The keyframe-track sampling behind `quatvk sample` and `quatvk slerp --keys` (cmd_sample.cpp).
#pragma once

#include "commands.hpp"
#include "quatvk/tracks.hpp"

namespace quatvk::cli {

/// What `sample` does with K and T: a glTF sampler mode, or scipy's RotationSpline ("spline").
struct SampleMode {
    bool spline = false;
    TrackOptions options;  ///< interp and extrapolate (spline: extrapolate error/extend only)
    bool rates = false;    ///< spline only: also the angular rate and acceleration
};

/// The quaternion in columns c0 .. c0 + 3 of row r of t (float32); `name` for messages. Zero or
/// non-finite norm is an InputError naming the cell (zeroOk: only non-finite, for tangents).
Quat quatAt(const Table& t, std::size_t r, std::size_t c0, const char* name, bool zeroOk = false);

/// Reads --keys/--times (with --tracks ids), samples, writes -o. `clampHint` names the option
/// that accepts out-of-range queries in messages ("--clamp" for slerp, else "--extrapolate").
int runSample(const Args& args, Backend& be, const SampleMode& mode, const char* clampHint);

}  // namespace quatvk::cli
