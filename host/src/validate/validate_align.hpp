// The rows of `quatvk validate` for Horn's absolute orientation and the rotation mean
// (host/src/validate_align.cpp), appended by validate().
#pragma once

#include <vector>

#include "quatvk/context.hpp"
#include "quatvk/validate.hpp"

namespace quatvk {

void appendAlignRows(Context& ctx, const ValidationOptions& options, std::vector<ValidationRow>& rows);

}  // namespace quatvk
