// What `quatvk align` and `quatvk align --ransac` share: group ids of a table, numbers and the
// 3x3 / 6x6 arrays of their JSON output.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "commands.hpp"

namespace quatvk::cli {

/// A double for JSON: %.10g, null where not finite.
std::string jsonNum(double v);
/// "[a, b, ...]" of n numbers.
std::string jsonList(const double* v, int n);
/// The 6x6 covariance, row-major, as 6 rows of 6 (null where not formed).
std::string jsonCovariance(const double* c);

/// Group structure of a table whose first column is an integer group id: offsets (CSR) and the
/// ids in order. Groups must be contiguous.
struct Groups {
    std::vector<std::uint32_t> offsets{0};
    std::vector<long long> ids;
};
Groups readGroups(const Table& t);

}  // namespace quatvk::cli
