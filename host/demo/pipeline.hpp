// The demo's pipeline: a motion-capture take processed by batched quatvk calls, stage by stage,
// each stage re-run on the CPU reference and compared with it and with the ground truth.
//
//  1 poses     alignGroups: every segment of every frame of every performer (weights = visibility),
//              and, where a marker lies beyond 5 sigma of the plain fit, alignRansac + alignGroupsRobust
//              (TLS, threshold 5 sigma, from the RANSAC fit): these robust poses feed stages 2-4
//  2 resample  per-segment keyframe tracks (keys at ~30 Hz from stage 1, flagged frames dropped)
//              sampled at 240 Hz with sampleTracks (SLERP) and, with the same key intervals,
//              nlerp (NLERP); flagged stage-1 frames are filled from the SLERP track
//  3 joints    parent^-1 * child for every joint (inverse, multiply), then toEuler for three
//              joints with gimbal-lock flags
//  4 means     meanGroups: every segment over the session and one segment over the performers
//              per frame (one call)
//  5 skin      a capsule mesh per performer skinned by LBS and DQS (skin), every few frames (skin_stage.hpp)
//  6 validate  (part of every stage above) the CPU reference on the same inputs, compared with
//              the library's tolerances; the recovery error against the ground truth, compared
//              with the bound the marker noise explains (see truthBound in each row)
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include <span>

#include "quatvk/align.hpp"
#include "quatvk/context.hpp"
#include "quatvk/types.hpp"
#include "skin_stage.hpp"
#include "stage.hpp"
#include "take.hpp"

namespace quatvk::demo {

struct PipelineOptions {
    double keyRate = 30;     ///< key frames per second (every round(rate / keyRate)-th frame)
    double queryRate = 240;  ///< resampling rate
    std::string eulerSeq;    ///< "" = the take's hint, else "YXZ" (flexion, abduction, twist of the built-in skeleton)
    /// Up to three segments whose joint (relative to the parent) gets Euler angles; empty = the
    /// take's hint, else the built-in knee, hip and shoulder where present, else the first three joints.
    std::vector<int> eulerJoints;
    /// Keep the inputs of stages 2-4 (NLERP pairs, joint factors, Euler and mean inputs) in the result (for --export).
    bool keepInputs = false;
    /// Called at the start of every stage (name) and at its end (fraction of all stages done).
    std::function<void(std::string_view stage, double fraction)> progress;
    SkinOptions skin;  ///< stage 5 (skin_stage.hpp)
};

struct PipelineResult {
    std::vector<StageRow> rows;  ///< stages 1-5 (several rows per stage) and "6 validation"
    bool ok = true;

    // stage 1: the plain fit (alignGroups) and the robust one (alignGroupsRobust); later stages use the robust one
    std::vector<Quat> poseQ;  ///< per group (stage-1 robust result, unfilled)
    std::vector<Vec3> poseT;
    std::vector<std::uint32_t> poseFlags;  ///< AlignFlags of the plain fit
    std::vector<std::uint8_t> flagged;     ///< per group: not trusted (plain or robust flags, < 3 inliers, unfittable)
    std::vector<double> poseErr, poseBound;  ///< per group: truth angle error and bound (rad); flagged: of the fill
    std::size_t flaggedCount = 0, fewMarkerCount = 0;
    bool flaggedMatchesVisibility = true;       ///< plain fit flagged <=> fewer than 3 visible markers
    std::vector<Quat> plainQ;                   ///< per group: the plain fit
    std::vector<double> plainErr;               ///< per group: the plain fit's truth angle error (rad; NaN: flagged)
    std::vector<std::uint32_t> robustFlags;     ///< AlignFlags of the robust fit
    std::vector<std::uint8_t> faultyGroup;      ///< per group: a visible marker carries a fault (Take::fault)
    std::vector<std::uint8_t> unfittable;       ///< per group: faults leave < 3 clean visible markers
    std::vector<std::uint8_t> robustRefit;      ///< per group: refitted (a visible marker beyond the threshold)
    std::vector<std::uint8_t> robustAmbiguous;  ///< per group: another rigid fit explains as many markers (flagged)
    std::size_t ambiguousCount = 0;
    std::size_t faultyCount = 0, unfittableCount = 0, robustFlaggedCount = 0, robustRefitCount = 0;
    double robustThreshold = 0;  ///< the robust loss's threshold c (m)
    // stage 2 (tracks = performer * segments + segment)
    std::vector<std::uint32_t> keyOffsets, queryOffsets;
    std::vector<double> keyTimes, queryTimes;
    std::vector<Quat> keys, slerpOut, nlerpOut;
    std::vector<Quatd> truthAtQuery;
    std::size_t gridQueries = 0;  ///< the first gridQueries of every track are the 240 Hz grid
    std::vector<Quat> filled;     ///< per group: stage 1, flagged frames from the SLERP track
    // stage 3
    std::vector<int> jointSeg;     ///< joint j -> segment (its parent is the skeleton's)
    std::vector<Quat> relative;    ///< [(p * frames + f) * joints + j]
    std::vector<int> eulerJoints;  ///< joint indices (into jointSeg)
    std::string eulerSeq;
    std::vector<Vec3> euler, eulerTruth;  ///< [(k * performers + p) * frames + f]
    std::vector<std::uint8_t> gimbal;
    std::size_t gimbalCount = 0, nearLockCount = 0;
    // stage 4
    std::vector<MeanResult> means;  ///< performers * segments session means, then frames crowd means
    // stage inputs, with PipelineOptions::keepInputs
    std::vector<Quat> nlerpQ0, nlerpQ1, jointA, jointB, eulerIn, meanIn;
    std::vector<float> nlerpT;
    std::vector<std::uint32_t> meanOffsets;
    int crowdSegment = 0;
    double keyRateActual = 0;
    SkinResult skin;  ///< stage 5
};

/// Stage 2's resampling grid: queries per track (duration x queryRate + 1) times the tracks
/// (performers x segments), in double (a take's header can claim any duration). At most
/// kMaxGridQueries (about 150 bytes each over the stage); the built-in take stays under it
/// (10^7 pose problems at 120 Hz are 2 x 10^7 grid points).
inline constexpr double kMaxGridQueries = 2e7;
double gridQueries(double tracks, double seconds, const PipelineOptions& options = {});

/// Runs the pipeline on the GPU context and on the CPU reference. Throws InvalidArgument, before
/// any work, where the resampling grid would exceed kMaxGridQueries.
PipelineResult runPipeline(Context& ctx, const Take& take, const PipelineOptions& options = {});

/// The stage-1 bound on the rotation error that the marker noise explains for one problem:
/// 7 sigma / sqrt(lambda_min) of the visible markers' centred inertia sum (|a|^2 I - a a^T);
/// translation bound 7 sigma (1/sqrt(n) + |abar| / sqrt(lambda_min)). sigma includes the float32
/// rounding of the positions. Infinite with fewer than 3 visible markers.
struct PoseBound {
    double rotation, translation;
};
PoseBound poseBound(const Vec3* src, const float* weight, std::size_t n, double sigma);

/// The one place where the demo calls gpu::sampleTracks (times in double, as the library takes them).
void sampleTracksGpu(Context& ctx, std::span<const std::uint32_t> keyOffsets, std::span<const double> keyTimes,
                     std::span<const Quat> keys, std::span<const std::uint32_t> queryOffsets,
                     std::span<const double> queryTimes, std::span<Quat> out, bool clamp);

}  // namespace quatvk::demo
