// The report's plot of stage 1's two fits (plain and robust) against the truth.
#pragma once

#include <string>

#include "pipeline.hpp"
#include "take.hpp"

namespace quatvk::demo {

/// (f) The distribution (CDF, log x-axis) of the rotation error against the truth of the plain and
/// the robust stage-1 fits, over every group each trusts and over the groups with marker faults.
std::string plotFitErrors(const Take& take, const PipelineResult& r, bool standalone, std::string* caption);

}  // namespace quatvk::demo
