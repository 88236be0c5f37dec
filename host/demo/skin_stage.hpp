// The demo's skinning stage: a body mesh built around the take's skeleton (a capsule around every
// segment, deterministic), weighted to the segments by distance, skinned with the stage-1 poses
// (flagged frames filled as stage 2 fills them) by linear blending (LBS) and dual quaternions (DQS)
// on the GPU (gpu::skin, many characters per call) and on the double CPU reference (cpu::skin).
//
//  - Bind pose: every segment frame aligned with the skeleton's axes, the joints where the offsets
//    put them (restJoint). A segment's skinning transform in a frame is its pose composed with the
//    inverse bind: q = the pose's rotation, t = t_pose - R restJoint.
//  - A character is one (performer, frame). The stage skins every frameStride1-th frame of
//    performer 1 and every frameStride-th of the others, each stride the smallest that keeps its
//    characters x vertices within its share of the budget (a third, two thirds) and at most
//    SkinOptions::maxRate frames a second; and a twist sweep: the rest pose with the measured
//    joint's child segment turned about its own bone by 0..180 degrees.
//  - Checks: every skinned point within kSkinRelTol x max(1, |p|) of the CPU reference; at the
//    measured joint (a joint between two collinear bones whose parent has no other child, the one
//    that twists most in performer 1's take), the radius of the mesh ring on the joint relative
//    to its rest radius: DQS 1 (each ring vertex moves rigidly by the same blend), LBS between
//    sqrt(w^2 + (1-w)^2 + 2 w (1-w) cos phi) (phi: the angle between the two bones' rotations, w:
//    the ring's weights; at the sweep, where phi is pure twist, exactly that) and 1, both within
//    the GPU tolerance carried to the radius.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "quatvk/context.hpp"
#include "quatvk/types.hpp"
#include "stage.hpp"
#include "take.hpp"

namespace quatvk::demo {

struct PipelineResult;

/// The rest (bind-pose) mesh: one closed capsule per segment.
struct SkinMesh {
    std::vector<Vec3> vertices;
    std::vector<std::uint32_t> boneIndex;  ///< V x influences, the largest weight first
    std::vector<float> boneWeight;         ///< V x influences, each row sums to 1
    std::size_t influences = 4, bones = 0;
    std::vector<std::array<std::uint32_t, 3>> triangles;  ///< outward-facing, segment after segment
    std::vector<std::uint32_t> segmentTriangles;          ///< CSR per segment into triangles (bones + 1)
    std::vector<Vec3d> restJoint;                         ///< per segment, the joint in the bind pose
    std::size_t ringSize = 0;                             ///< vertices around a ring
    std::vector<std::uint32_t> jointRing;  ///< per segment: first vertex of the ring on its joint (or UINT32_MAX)
    std::vector<double> radius;            ///< per segment: the capsule's radius
};

/// The mesh of a skeleton: `around` vertices per ring, rings about `spacing` x the radius apart
/// along each bone (at least 3), hemispherical caps. Weights: for each vertex, its own segment,
/// the parent and the children, w ~ max(0, (d_min / d)^2 - 1/9)^3 of the distance d to each
/// segment (so 0 beyond 3 d_min), the 4 largest kept, normalised to sum 1.
SkinMesh buildSkinMesh(const Skeleton& skeleton, std::size_t around = 12, double spacing = 1.2);

/// Joints whose ring can show the candy wrapper exactly: child c of a parent with no other child,
/// both bones collinear (same direction) and non-zero, every vertex of c's joint ring with the
/// same two influences (c and its parent). Segment indices c.
std::vector<int> candyJoints(const SkinMesh& mesh, const Skeleton& skeleton);

/// Signed volume enclosed by the triangles [t0, t1) of the mesh, at the points p.
double meshVolume(const SkinMesh& mesh, std::size_t t0, std::size_t t1, const Vec3* p);

/// The ring radius measure: the mean distance of ring points from their centroid.
double ringRadius(const Vec3* ring, std::size_t n);

/// LBS's ring radius (relative to rest) at a joint whose two bones' rotations are `angle` apart,
/// the ring weighted w and 1 - w on them: the least over the ring's directions, which all take it
/// where the rotation between the bones is a pure twist about the ring's axis.
double lbsLow(double w, double angle);

/// What a ring radius (relative to rest) may be off by: the GPU's tolerance carried to it (a
/// centroid and a distance, each point within sqrt(3) kSkinRelTol max(1, |p|); pmax: the largest
/// |p| on the ring), and 1e-5 for the float32 rounding of the rest ring.
double ringAllowance(double pmax, double restRadius);

struct SkinOptions {
    bool enabled = true;
    /// characters x vertices at most for the take (the sweep comes on top); sets the frame strides.
    double budget = 2.5e6;
    double maxRate = 30;      ///< frames per second at most (0: every frame)
    bool keepInputs = false;  ///< keep the rig and the transforms in the result (for --export)
    std::size_t around = 12;
    double spacing = 1.2;
};

struct SkinResult {
    bool ran = false;
    std::size_t vertices = 0, influences = 0, bones = 0, characters = 0;
    std::size_t frameStride1 = 1, framesSkinned1 = 0;  ///< performer 1
    std::size_t frameStride = 1, framesSkinned = 0;    ///< each other performer
    int joint = -1;                                    ///< the measured joint's child segment (-1: none qualifies)
    double ringRest = 0;                               ///< its ring's rest radius (as measured on the rest mesh)
    double ringWeight = 0.5;                           ///< the ring's weight on the child segment
    double maxTwist = 0;  ///< largest |twist| at the joint over all skinned characters (rad)
    // performer 1 at each skinned frame
    std::vector<double> time, twist, lbsRing, dqsRing, lbsLow;
    // every skinned character of the take (for the scatter): |twist|, LBS ring
    std::vector<double> allTwist, allLbs;
    // the sweep
    std::vector<double> sweepAngle, sweepLbs, sweepDqs;
    double lbsRingMin = 1, dqsRingDev = 0;  ///< over the take's characters
    std::size_t ringFailures = 0;
    // with SkinOptions::keepInputs: the rig (V x 3, V x K, V x K) and the transforms (C x B x 7)
    std::vector<float> rigVertices, rigIndices, rigWeights, transforms;
};

/// Runs the stage on R's stage-1 poses and stage-2 fills; appends its rows to R.rows, fills R.skin.
void stageSkin(Context& ctx, const Take& take, const SkinOptions& options, PipelineResult& R);

}  // namespace quatvk::demo
