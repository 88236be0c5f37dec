// The SLERP rows of `quatvk validate` (host/src/validate_slerp.cpp), appended by validate(), and
// the input sets they use (also used by the tests).
#pragma once

#include <cstdint>
#include <vector>

#include "quatvk/context.hpp"
#include "quatvk/types.hpp"
#include "quatvk/validate.hpp"

namespace quatvk {

struct SlerpInputs {
    std::vector<Quat> q0, q1;
    std::vector<float> t;
};

/// Unit pairs: the edge cases (identical, q and -q, tiny angles, near and exactly 180 degrees
/// apart, both signs of the dot product) with t in {0, tiny, 0.25, 0.5, 1 - tiny, 1} and random
/// t, then n random pairs at random angles with random t in [0, 1].
SlerpInputs slerpValidationPairs(std::size_t n, std::uint64_t seed);

void appendSlerpRows(Context& ctx, const ValidationOptions& options, std::vector<ValidationRow>& rows);

}  // namespace quatvk
