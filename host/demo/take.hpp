// A motion-capture take for the demo: a skeleton, markers fixed on its segments, what the cameras
// saw (noisy marker positions, visibility as weights) and the ground truth behind it.
//
// Layout of the stage-1 problems (one alignment per segment per frame per performer):
//   group g = (p * frames + f) * segments + s,  markers of group g = [offsets[g], offsets[g + 1])
//   src: the markers in the segment's own frame, dst: where they were seen (world, metres),
//   weight: 1 visible, 0 occluded.
// Truth: the world orientation and position (the segment frame's origin = its joint) per group,
// and, for any time, the orientation of every segment (for the resampled animation).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "quatvk/types.hpp"
#include "stage.hpp"

namespace quatvk::demo {

struct Skeleton {
    std::vector<std::string> names;
    std::vector<int> parent;     ///< -1 for the root; a parent always comes before its children
    std::vector<Vec3d> offset;   ///< the joint's position in the parent's frame (root: 0)
    std::vector<Vec3d> bone;     ///< the segment's long axis in its own frame (to its first child)
    std::vector<double> radius;  ///< marker distance from the bone axis
    std::size_t size() const { return names.size(); }
    /// Depth of each segment in the hierarchy (root 0).
    std::vector<int> depth() const;
    int find(const std::string& name) const;  ///< index or -1
};

/// The built-in skeleton of 21 segments (pelvis, abdomen, chest, neck, head, clavicles, upper
/// arms, forearms, hands, thighs, shanks, feet, toes), breadth first: any prefix of it is a tree.
Skeleton builtinSkeleton(std::size_t segments = 21);
inline constexpr std::size_t kBuiltinSegments = 21;

/// Truth for any time: orientations of every segment of performer p at time t (seconds).
using TruthFn = std::function<void(std::size_t performer, double t, Quatd* outSegments)>;

struct Take {
    std::string source;  ///< "built-in (seed 1)" or the BVH path
    Skeleton skeleton;
    std::size_t performers = 0, frames = 0;
    double rate = 120;                         ///< frames per second
    double noise = 0;                          ///< marker noise, standard deviation per coordinate (metres)
    std::vector<std::uint32_t> markerOffsets;  ///< CSR per segment into markerLocal
    std::vector<Vec3d> markerLocal;            ///< marker positions in their segment's frame

    std::vector<std::uint32_t> offsets;  ///< groups + 1
    std::vector<Vec3> src, dst;
    std::vector<float> weight;
    /// Marker faults per point (kFaultSwap, kFaultGhost; empty: none), the rates they were drawn at
    /// and how many there are (swapped groups, ghost markers). See injectFaults.
    std::vector<std::uint8_t> fault;
    double swapRate = 0, ghostRate = 0;
    std::size_t swapCount = 0, ghostCount = 0;
    std::vector<Quatd> trueQ;  ///< per group
    std::vector<Vec3d> trueT;  ///< per group
    TruthFn truthAt;

    /// Rows of the work that built the take (BVH: Euler -> quaternions, forward kinematics), shown first.
    std::vector<StageRow> prepRows;
    /// Hints for stage 3: Euler sequence and the segments whose joints get Euler angles ("" / empty: defaults).
    std::string eulerSeq;
    std::vector<int> eulerSegments;
    std::string note;        ///< e.g. the unit assumed for a BVH file
    Vec3d forward{1, 0, 0};  ///< the direction the performer faces, in the root segment's frame (for the plots)

    std::size_t segments() const { return skeleton.size(); }
    std::size_t groups() const { return performers * frames * segments(); }
    std::size_t group(std::size_t p, std::size_t f, std::size_t s) const { return (p * frames + f) * segments() + s; }
    double duration() const { return frames ? double(frames - 1) / rate : 0; }
    /// Visible markers of group g.
    std::size_t visible(std::size_t g) const;
    /// Visible markers of group g that carry a fault (swapped label or ghost).
    std::size_t faulty(std::size_t g) const;
};

inline constexpr std::uint8_t kFaultSwap = 1, kFaultGhost = 2;

struct TakeOptions {
    std::size_t performers = 32;
    double seconds = 20;
    std::size_t segments = kBuiltinSegments;
    double noise = 0.001;  ///< metres
    std::uint64_t seed = 1;
    double rate = 120;
    double occlusionRate = 0.4;  ///< per marker: occlusion spells (0.03..0.3 s) starting per second
    double dropoutRate = 0.04;   ///< per segment: spells (0.04..0.25 s) with only 0..2 markers visible, per second
    /// Marker faults (injectFaults): this fraction of the segment frames get a label swap, a
    /// quarter of it of the visible markers become ghosts; 0 = none.
    double faultRate = 0.02;
};

/// The built-in crowd: every performer walks, turns and reaches with its own smooth joint angle
/// curves (sums of sines within joint limits), markers occluded now and then (and whole segments
/// down to 0..2 visible markers for short spells).
Take generateTake(const TakeOptions& options);

/// Places 4..8 markers per segment around its bone (on a cylinder of the segment's radius, at
/// distinct angles, so any three visible markers are far from collinear) and fills src, dst,
/// weight, offsets of `take` from take.trueQ / take.trueT with noise and occlusion.
/// take.skeleton, performers, frames, rate, noise, trueQ and trueT must be set.
void placeMarkers(Take& take, std::uint64_t seed, double occlusionRate = 0.4, double dropoutRate = 0.04);

/// Marker faults, deterministic for the seed, on the visible markers of take.dst (take.fault records them):
///  label swap  in swapRate of the groups (segment frames) with at least 2 visible markers, a visible
///              marker and its neighbour (the next visible one around the segment) trade positions;
///  ghost       each visible marker, with probability ghostRate, is replaced by a far-off point
///              (0.3..1 m from where it is, in a random direction).
/// The truth (trueQ, trueT) is unchanged. Rates in [0, 1].
void injectFaults(Take& take, std::uint64_t seed, double swapRate, double ghostRate);

/// Deterministic random numbers (splitmix64), the same on every platform.
class Rng {
public:
    explicit Rng(std::uint64_t seed) : s_(seed * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull) {}
    std::uint64_t next();
    double uniform() { return double(next() >> 11) * 0x1.0p-53; }  ///< [0, 1)
    double uniform(double a, double b) { return a + (b - a) * uniform(); }
    double normal();

private:
    std::uint64_t s_;
    bool have_ = false;
    double spare_ = 0;
};

}  // namespace quatvk::demo
