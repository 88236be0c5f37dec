// A take from a BVH file: Euler channels -> quaternions (one batched fromEuler per channel order),
// global orientations by forward kinematics (batched multiply, level by level down the
// hierarchy), joint positions (batched rotate of the offsets), each checked against the double
// CPU reference; then virtual markers with noise and occlusion on every segment.
#pragma once

#include <cstdint>

#include "bvh.hpp"
#include "quatvk/context.hpp"
#include "take.hpp"

namespace quatvk::demo {

struct BvhTakeOptions {
    std::size_t performers = 1;  ///< copies of the take, each with its own marker noise and occlusion
    double seconds = 0;          ///< 0 = the whole take, else its first `seconds`
    double noise = 0.001;        ///< metres
    std::uint64_t seed = 1;
    /// Metres per file unit; 0 = guess from the rest pose (its height taken as 1.75 m).
    double metresPerUnit = 0;
};

/// Builds the take; its prepRows holds the row of the work done here ("0 BVH -> poses").
/// BVH is Y-up: the take is turned to the demo's Z-up world (x, y, z) -> (x, -z, y).
Take takeFromBvh(Context& ctx, const Bvh& bvh, const BvhTakeOptions& options);

}  // namespace quatvk::demo
