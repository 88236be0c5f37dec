// The measurement machinery behind `quatvk bench` (and the thin bench_* wrappers): every
// operation against its CPU baselines in one run, results checked before timing, medians of
// interleaved passes, one JSON shape. See docs/performance.md for the method and the fields.
#pragma once

#include <cstddef>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace quatvk::bench {

/// One result record; the JSON field names are exactly these (null where a field does not apply).
struct Record {
    std::string op;       ///< snake_case operation (or fixed-cost) name
    std::string backend;  ///< gpu, cpu_ref, glm, eigen, plain_loop
    std::optional<double> n, device_ms, wall_ms, e2e_ms, items_per_s, gb_per_s, roofline_fraction;
};

/// Per (op, n, baseline): the median over passes of baseline time / GPU time of the same pass.
struct PairedRatio {
    std::string op, baseline;
    double n = 0;
    double vs_wall = 0;               ///< baseline wall / GPU wall (the call), median of passes
    std::optional<double> vs_device;  ///< baseline wall / GPU device time, median of passes
    std::optional<double> vs_e2e;     ///< baseline wall / GPU end-to-end, median of passes
    int passes = 0;
};

struct Options {
    bool quick = false;
    std::vector<std::string> ops;    ///< empty = all (allOps())
    std::vector<std::size_t> sizes;  ///< empty = the default sizes of the mode
    std::string device;              ///< ContextOptions::device
    bool fixedCosts = true;          ///< context creation, first dispatch, small-call, batching records
    /// Path of the quatvk executable for the start-up records (a small `quatvk convert` with a
    /// cold and a warm driver cache); empty = no start-up records.
    std::string cliExe;
    std::FILE* log = stdout;  ///< the table is printed here as the run goes (nullptr: quiet)
};

struct Report {
    nlohmann::json header;
    std::vector<Record> results;
    std::vector<PairedRatio> ratios;
    /// Per op: bytes read + written per item (for the ceiling lines of the SVG).
    std::vector<std::pair<std::string, double>> bytesPerItem;
};

/// A GPU result out of tolerance against the CPU reference: no record, the run fails.
class CheckError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// Every operation name, in run order.
const std::vector<std::string>& allOps();
/// Default sizes: full 1, 64, 2^10, 2^12, ..., 2^24; quick 1, 64, 2^10, 2^14, 2^18, 2^20.
std::vector<std::size_t> defaultSizes(bool quick);

/// Runs the benchmark. Throws CheckError (a result out of tolerance), std::invalid_argument (an
/// unknown op name) or quatvk errors (no device).
Report run(const Options& options);

nlohmann::json toJson(const Report& report);
/// Throughput against size per op, baselines and ceilings (memcpy and the device copy kernel).
std::string svg(const Report& report);

}  // namespace quatvk::bench
