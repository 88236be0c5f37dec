// The validation rows of the rigid transforms (quatvk/pose.hpp), and the item helpers that the
// generic rows of validate.cpp use for their unary rows. Internal.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "quatvk/context.hpp"
#include "quatvk/pose.hpp"
#include "quatvk/validate.hpp"

namespace quatvk {

/// Poses of the suite's quaternions with translations of every size from 0 to about 30
/// (deterministic: the i-th translation depends on i only).
std::vector<Pose> validationPoses(std::span<const Quat> q);

// Double copies and descriptions of the items (found by validate.cpp's generic rows).
Posed toD(const Pose& p);
Mat4d toD(const Mat4& m);
ExpCoordsd toD(const ExpCoords& e);
DualQuatd toD(const DualQuat& d);
std::string fmt(const Pose& p);
std::string fmt(const Mat4& m);
std::string fmt(const ExpCoords& e);
std::string fmt(const DualQuat& d);
std::string fmt(const Posed& p);
std::string fmt(const Mat4d& m);
std::string fmt(const ExpCoordsd& e);
std::string fmt(const DualQuatd& d);

/// The rows of poseApply, poseApplyInverse and poseCompose (each also with one pose broadcast),
/// and poseFromExpCoords of long rotation vectors (the host's large angles).
void appendPoseRows(Context& ctx, std::span<const Quat> q, std::vector<ValidationRow>& rows);
/// The rows of poseSclerp (t in [0, 1]; outside) and posePow (validate_pose_motion.cpp).
void appendSclerpRows(Context& ctx, std::span<const Quat> q, std::vector<ValidationRow>& rows);

}  // namespace quatvk
