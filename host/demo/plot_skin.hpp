// The skinning stage's plot: the radius of the mesh ring on the measured joint under LBS and DQS,
// over performer 1's take and over a twist sweep to 180 degrees (LBS's candy wrapper).
#pragma once

#include <string>

#include "pipeline.hpp"
#include "take.hpp"

namespace quatvk::demo {

/// (f) The SVG (standalone: a .svg document; else an element for inline HTML) and its caption.
std::string plotSkin(const Take& take, const PipelineResult& r, bool standalone, std::string* caption);

}  // namespace quatvk::demo
