// The bench cases by family: one (op, size) case = the GPU call, its check against the double
// reference, the CPU baselines. Internal to quatvk_bench_lib.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "lib/common.hpp"

namespace quatvk::bench {

/// The element-wise operations benched (the catalog rows with bench = 1), in catalog order.
std::vector<std::string> elementwiseOps();
/// n items of an element-wise operation of the catalog (false: op is no catalog row).
bool elementwiseCase(const std::string& op, Context& ctx, std::size_t n, Case& out);
/// The benched pose rows: pose_apply, pose_compose, pose_to_exp_coords, pose_from_exp_coords
/// (cases_pose.cpp; false: op is none of them).
bool poseCase(const std::string& op, Context& ctx, std::size_t n, Case& out);

/// slerp, nlerp, tracks, tracks_step, tracks_cubicspline, tracks_spline.
const std::vector<std::string>& slerpOps();
bool slerpCase(const std::string& op, Context& ctx, std::size_t n, Case& out);

/// align, align_groups, align_groups_ragged, mean, mean_groups.
const std::vector<std::string>& alignOps();
bool alignCase(const std::string& op, Context& ctx, std::size_t n, Case& out);
/// align_ransac: n / 10 problems of 64 points, 256 hypotheses (cases_ransac.cpp).
bool ransacCase(const std::string& op, Context& ctx, std::size_t n, Case& out);
const std::vector<std::string>& alignIrlsOps();  ///< align_irls (cases_align_irls.cpp)
bool alignIrlsCase(const std::string& op, Context& ctx, std::size_t n, Case& out);

/// skin_lbs, skin_dqs (cases_skin.cpp).
const std::vector<std::string>& skinOps();
bool skinCase(const std::string& op, Context& ctx, std::size_t n, Case& out);

/// The operations timed on one count of groups rather than on the sweep of sizes.
bool isGroupOp(const std::string& op);
/// Bytes read + written per item (for the ceiling lines of the SVG); 0 where unknown.
double bytesPerItem(const std::string& op);
/// n = elements (points, queries) for element ops, groups for the group ops.
Case makeCase(const std::string& op, Context& ctx, std::size_t n);

}  // namespace quatvk::bench
