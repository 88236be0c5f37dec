// The validation suite: every GPU operation against the double CPU reference on random and
// edge-case inputs, with the tolerances of tolerances.hpp. Used by the tests and `quatvk validate`.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "quatvk/context.hpp"

namespace quatvk {

struct ValidationRow {
    std::string op;
    std::size_t n = 0;    ///< items compared
    double maxError = 0;  ///< worst error (units of the tolerance's quantity)
    double tolerance = 0;
    bool pass = false;
    std::string worst;  ///< the worst element: index, input and both results
};

struct ValidationOptions {
    std::size_t n = 4096;  ///< random items per operation (edge cases are added on top)
    std::uint64_t seed = 1;
};

std::vector<ValidationRow> validate(Context& ctx, const ValidationOptions& options = {});

}  // namespace quatvk
