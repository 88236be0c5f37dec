// Stage 1's robust fit (pipeline.cpp runs it after the plain one): the groups whose plain fit leaves a
// visible marker beyond the threshold are fitted again by RANSAC and alignGroupsRobust (truncated least
// squares from the RANSAC fit), checked against cpu::alignGroupsRobust and against the truth.
#pragma once

#include <string>
#include <vector>

#include "pipeline.hpp"

namespace quatvk::demo {

/// The loss and threshold of the robust fit: TLS, c = kRobustSigmas * sigma (sigma: the marker noise
/// plus float32 rounding, per coordinate). A clean marker's residual norm is about sigma * chi(3):
/// beyond 5 sigma with probability 1.5e-5; a fault moves a marker by centimetres or more.
inline constexpr double kRobustSigmas = 5.0;

/// "median a / p99 b / max c deg" of angles in radians ("none" when empty).
std::string describeAngles(std::vector<double> rad);
/// "median a / max b m" of distances in metres ("none" when empty).
std::string describeMetres(std::vector<double> m);

/// Fits take's groups robustly, checks them, and replaces R's poses (poseQ, poseT, flagged, poseErr,
/// poseBound) with the robust ones. R.poseQ / poseT / poseFlags must hold the plain fit. Appends its row.
void stagePosesRobust(Context& ctx, const Take& take, const AlignOptions& ao, double sigmaEff, PipelineResult& R);

}  // namespace quatvk::demo
