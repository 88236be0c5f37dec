// What `quatvk align` and `quatvk align --ransac` share (align_common.hpp).
#include "align_common.hpp"

#include <cmath>
#include <cstdio>
#include <map>

namespace quatvk::cli {

std::string jsonNum(double v) {
    if (!std::isfinite(v)) return "null";
    char b[40];
    std::snprintf(b, sizeof b, "%.10g", v);
    return b;
}

std::string jsonList(const double* v, int n) {
    std::string s = "[";
    for (int k = 0; k < n; ++k) s += (k ? ", " : "") + jsonNum(v[k]);
    return s + "]";
}

std::string jsonCovariance(const double* c) {
    std::string s = "[";
    for (int k = 0; k < 6; ++k) s += (k ? ", " : "") + jsonList(c + 6 * k, 6);
    return s + "]";
}

Groups readGroups(const Table& t) {
    Groups g;
    std::map<long long, std::size_t> seen;  // id -> first row
    for (std::size_t r = 0; r < t.rows; ++r) {
        const long long id = integerId(t, r, "group id");
        if (r == 0 || id != g.ids.back()) {
            auto [it, fresh] = seen.emplace(id, r);
            if (!fresh)
                throw InputError(t.where(r, 0) + ": group " + std::to_string(id) +
                                 " appears again after other groups (it began at " + t.where(it->second) +
                                 "); the rows of a group must be contiguous");
            if (r) g.offsets.push_back(std::uint32_t(r));
            g.ids.push_back(id);
        }
    }
    g.offsets.push_back(std::uint32_t(t.rows));
    if (t.rows == 0) g.offsets.assign(1, 0);
    return g;
}

}  // namespace quatvk::cli
