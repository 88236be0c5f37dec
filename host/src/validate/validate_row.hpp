// One row of the validation table being filled: the worst error seen and where (internal; shared
// by validate.cpp, validate_slerp.cpp and validate_align.cpp).
#pragma once

#include <cmath>
#include <cstddef>
#include <functional>
#include <string>
#include <utility>

#include "quatvk/validate.hpp"

namespace quatvk::detail {

class RowTracker {
public:
    RowTracker(std::string op, double tolerance) {
        row_.op = std::move(op);
        row_.tolerance = tolerance;
    }
    /// Records err at `where` if it is the worst so far (a NaN is the worst and stays).
    void add(double err, const std::string& where) {
        if (std::isnan(row_.maxError)) return;
        if (std::isnan(err) || err > row_.maxError || row_.worst.empty()) {
            row_.maxError = err;
            row_.worst = where;
        }
    }
    /// The same for element i; `describe` (inputs and both results) runs only for a new worst.
    void add(double err, std::size_t i, const std::function<std::string()>& describe) {
        if (std::isnan(row_.maxError)) return;
        if (std::isnan(err) || err > row_.maxError || row_.worst.empty())
            add(err, "index " + std::to_string(i) + ": " + describe());
    }
    ValidationRow done(std::size_t n) {
        row_.n = n;
        row_.pass = !std::isnan(row_.maxError) && row_.maxError <= row_.tolerance;
        return row_;
    }

private:
    ValidationRow row_;
};

}  // namespace quatvk::detail
