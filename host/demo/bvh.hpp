// A small reader for BVH motion capture files (Biovision Hierarchy): the joint hierarchy with
// offsets and per-joint channel lists, then the frames (one line of numbers each) and the frame
// time. Errors throw quatvk::InputError naming the file and line.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "quatvk/types.hpp"

namespace quatvk::demo {

enum class BvhChannel { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };

struct BvhJoint {
    std::string name;
    int parent = -1;                   ///< index into Bvh::joints, -1 for a root
    Vec3d offset{0, 0, 0};             ///< in the parent's frame, file units
    std::vector<BvhChannel> channels;  ///< in file order
    std::size_t firstChannel = 0;      ///< column of its first channel in a frame
    bool hasEnd = false;               ///< an End Site follows the joint
    Vec3d endOffset{0, 0, 0};
    std::size_t line = 0;  ///< where the joint is declared
    /// The rotation channels' axes as an intrinsic Euler sequence name ("ZXY"); channels missing
    /// from a full sequence are appended (angle 0). "" if the joint has no rotation channel.
    std::string rotationOrder() const;
};

struct Bvh {
    std::string source;
    std::vector<BvhJoint> joints;  ///< parents before children (file order)
    std::size_t channels = 0;      ///< values per frame
    std::size_t frames = 0;
    double frameTime = 0;           ///< seconds
    std::size_t frameTimeLine = 0;  ///< the line of "Frame Time:" (for messages)
    std::vector<double> values;     ///< frames x channels, row-major
    std::size_t extraFrames = 0;    ///< frame lines after the declared count (ignored, as BVH readers do)
    double at(std::size_t frame, std::size_t channel) const { return values[frame * channels + channel]; }
};

/// Parses BVH text; `source` names it in messages ("file.bvh:LINE: ...").
Bvh parseBvh(std::string_view text, const std::string& source);
/// Reads and parses a file.
Bvh readBvh(const std::string& path);

}  // namespace quatvk::demo
