// The report of `quatvk bench`: the JSON document (toJson; the field names are read by
// tests/cli_bench_test.cpp and scripts/perf_table.py) and the atomic file writer. The SVG: svg.cpp.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <stdexcept>

#include <unistd.h>

#include "bench_lib.hpp"

namespace quatvk::bench {

nlohmann::json toJson(const Report& rep) {
    auto opt = [](const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); };
    nlohmann::json res = nlohmann::json::array();
    // host_ms: the part of a GPU call's wall time outside the device's own timestamps (checks,
    // preparation, submission, fence wait, copies out): wall - device, where both were measured.
    auto hostMs = [](const Record& r) -> std::optional<double> {
        if (!r.device_ms || !r.wall_ms) return std::nullopt;
        return std::max(0.0, *r.wall_ms - *r.device_ms);
    };
    for (const auto& r : rep.results)
        res.push_back({{"op", r.op},
                       {"backend", r.backend},
                       {"n", r.n ? nlohmann::json(std::llround(*r.n)) : nlohmann::json(nullptr)},
                       {"device_ms", opt(r.device_ms)},
                       {"wall_ms", opt(r.wall_ms)},
                       {"host_ms", opt(hostMs(r))},
                       {"e2e_ms", opt(r.e2e_ms)},
                       {"items_per_s", opt(r.items_per_s)},
                       {"gb_per_s", opt(r.gb_per_s)},
                       {"roofline_fraction", opt(r.roofline_fraction)}});
    nlohmann::json ratios = nlohmann::json::array();
    for (const auto& p : rep.ratios)
        ratios.push_back({{"op", p.op},
                          {"n", std::llround(p.n)},
                          {"baseline", p.baseline},
                          {"baseline_over_gpu_wall", p.vs_wall},
                          {"baseline_over_gpu_device", opt(p.vs_device)},
                          {"baseline_over_gpu_e2e", opt(p.vs_e2e)},
                          {"passes", p.passes}});
    nlohmann::json bpi = nlohmann::json::object();
    for (const auto& [op, b] : rep.bytesPerItem) bpi[op] = b;
    // Crossovers: per op, the smallest n of the sweep from which on the GPU call (end to end) beat
    // the CPU reference in the paired passes at every larger n measured; null = the host won somewhere
    // at the top (or at every size).
    nlohmann::json cross = nlohmann::json::object();
    std::map<std::string, std::vector<std::pair<double, double>>> byOp;
    for (const auto& p : rep.ratios)
        if (p.baseline == "cpu_ref" && p.vs_e2e) byOp[p.op].push_back({p.n, *p.vs_e2e});
    for (auto& [op, v] : byOp) {
        std::sort(v.begin(), v.end());
        std::optional<double> from;
        for (auto it = v.rbegin(); it != v.rend() && it->second > 1; ++it) from = it->first;
        cross[op] = from ? nlohmann::json(std::llround(*from)) : nlohmann::json(nullptr);
    }
    return {{"header", rep.header},
            {"results", res},
            {"paired_ratios", ratios},
            {"crossover_vs_cpu_ref", cross},
            {"bytes_per_item", bpi}};
}

}  // namespace quatvk::bench
