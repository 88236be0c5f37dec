// The keyframe-track sampling behind `quatvk sample` and `quatvk slerp --keys` (cmd_sample.cpp).
#pragma once

#include <functional>
#include <span>
#include <string>
#include <vector>

#include "commands.hpp"
#include "quatvk/rigid_tracks.hpp"
#include "quatvk/tracks.hpp"

namespace quatvk::cli {

/// What `sample` does with K and T: a glTF sampler mode, or scipy's RotationSpline ("spline").
struct SampleMode {
    bool spline = false;
    TrackOptions options;  ///< interp and extrapolate (spline: extrapolate error/extend only)
    bool rates = false;    ///< spline only: also the angular rate and acceleration
    bool pose = false;     ///< --kind pose: translation columns after the rotation's, poses out
    TranslationInterp translation = TranslationInterp::linear;  ///< --translation-interp
};

/// --kind pose: the translation columns of the keys (sample_pose.cpp), one per key row.
struct PoseKeys {
    std::vector<Vec3> values, tin, tout;  ///< tangents: --translation-interp cubicspline only
};
/// ",tx,ty,tz" (cubic: ",in_tx,in_ty,in_tz,tx,ty,tz,out_tx,out_ty,out_tz"), for the keys' description.
std::string translationColumns(bool cubic);
/// The translation columns of key row r from column c0 into keys (each value finite in float32,
/// else an InputError naming the cell).
void readTranslationRow(const Table& t, std::size_t r, std::size_t c0, bool cubic, PoseKeys& keys);
/// Samples both channels (the rotation's keys, times and offsets in rot; sorted queries qt with
/// their rows order[s] of tq), checks (--check), writes -o with rows x,y,z,w,tx,ty,tz in T's order.
int samplePoses(const Args& args, Backend& be, const SampleMode& mode, const KeyframeTracks& rot, const PoseKeys& keys,
                std::span<const std::uint32_t> qoff, std::span<const double> qt, std::span<const std::size_t> order,
                const Table& tq, const std::function<InputError(const TrackRangeError&)>& rangeError);

/// The quaternion in columns c0 .. c0 + 3 of row r of t (float32); `name` for messages. Zero or
/// non-finite norm is an InputError naming the cell (zeroOk: only non-finite, for tangents).
Quat quatAt(const Table& t, std::size_t r, std::size_t c0, const char* name, bool zeroOk = false);

/// Reads --keys/--times (with --tracks ids), samples, writes -o. `clampHint` names the option
/// that accepts out-of-range queries in messages ("--clamp" for slerp, else "--extrapolate").
int runSample(const Args& args, Backend& be, const SampleMode& mode, const char* clampHint);

}  // namespace quatvk::cli
