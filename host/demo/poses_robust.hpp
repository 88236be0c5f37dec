// Stage 1's robust fit (pipeline.cpp runs it after the plain one): alignGroupsRobust with a
// truncated least squares loss, checked against cpu::alignGroupsRobust and against the truth.
#pragma once

#include "pipeline.hpp"

namespace quatvk::demo {

/// The loss and threshold of the robust fit: TLS, c = kRobustSigmas * sigma (sigma: the marker noise
/// plus float32 rounding, per coordinate). A clean marker's residual norm is about sigma * chi(3):
/// beyond 5 sigma with probability 1.5e-5; a fault moves a marker by centimetres or more.
inline constexpr double kRobustSigmas = 5.0;

/// Fits take's groups robustly, checks them, and replaces R's poses (poseQ, poseT, flagged, poseErr,
/// poseBound) with the robust ones. R.poseFlags (the plain fit's) must be set. Appends its row.
void stagePosesRobust(Context& ctx, const Take& take, const AlignOptions& ao, double sigmaEff, PipelineResult& R);

}  // namespace quatvk::demo
