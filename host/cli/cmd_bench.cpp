// quatvk bench: every operation against its CPU baselines in one run (bench/bench_lib.hpp).
#include <unistd.h>
#include <algorithm>
#include <climits>
#include <cstdio>
#include <optional>
#include <sstream>

#include "bench_lib.hpp"
#include "commands.hpp"
#include "io/output.hpp"

namespace quatvk::cli {

namespace {

std::vector<std::string> splitList(const std::string& s) {
    std::vector<std::string> out;
    std::stringstream ss(s);
    for (std::string item; std::getline(ss, item, ',');)
        if (!item.empty()) out.push_back(item);
    return out;
}

/// "1024", "2^20", "1e6" -> a positive integer; UsageError naming the item otherwise.
std::size_t parseSize(const std::string& s) {
    auto bad = [&] { return UsageError("--sizes: '" + s + "' is not a positive integer (forms: 1024, 2^20, 1e6)"); };
    try {
        std::size_t pos = 0;
        if (auto c = s.find('^'); c != std::string::npos) {
            unsigned long long b = std::stoull(s.substr(0, c), &pos);
            if (pos != c) throw bad();
            unsigned long long e = std::stoull(s.substr(c + 1), &pos);
            if (pos != s.size() - c - 1 || e > 40) throw bad();
            unsigned long long v = 1;
            for (unsigned long long k = 0; k < e; ++k) v *= b;
            if (v == 0 || v > (1ull << 40)) throw bad();
            return std::size_t(v);
        }
        double v = std::stod(s, &pos);
        if (pos != s.size() || !(v >= 1) || v > double(1ull << 40) || v != double((unsigned long long)v)) throw bad();
        return std::size_t(v);
    } catch (const UsageError&) {
        throw;
    } catch (const std::exception&) {
        throw bad();
    }
}

std::string selfExe() {
    char buf[PATH_MAX];
    ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
    if (n <= 0) return "";
    buf[n] = 0;
    return buf;
}

}  // namespace

int cmdBench(const std::vector<std::string>& argv) {
    std::vector<OptionSpec> specs = {
        {"quick", 0, false, "small sizes, fewer passes, 10^4 groups (under 2 minutes on 2 cores)", ""},
        {"ops", 0, true, "comma-separated operations (default: all; see below)", "LIST"},
        {"sizes", 0, true,
         "comma-separated element counts, e.g. 1,64,2^10,2^20 (default: 1, 64,\n2^10 ... 2^24 by 4x; quick: 1, 64, "
         "2^10, 2^14, 2^18, 2^20)",
         "LIST"},
        {"json", 0, true, "write the header and the records as JSON (docs/performance.md)", "FILE"},
        {"svg", 0, true, "draw items/s against n per operation with baselines and ceilings", "FILE"},
        {"no-fixed", 0, false, "leave out the fixed-cost and start-up records", ""},
        {"device", 0, true, "Vulkan device: index or name substring (default: $QUATVK_DEVICE, else the best)",
         "NAME|INDEX"},
        {"help", 'h', false, "show this help", ""},
    };
    std::string opsList;
    for (const auto& o : bench::allOps()) opsList += (opsList.empty() ? "" : ", ") + o;
    if (handleHelp(argv, "quatvk bench [--quick] [--ops LIST] [--sizes LIST] [--json FILE] [--svg FILE]", specs,
                   "Times every GPU operation against the CPU reference and one-thread GLM / Eigen / plain loops in\n"
                   "the same run: results checked before timing (a failed check is exit 1, nothing written), warm-up,\n"
                   "medians of interleaved passes, device time (timestamps), wall time of the call, end to end from\n"
                   "and to the caller's memory; items/s, GB/s and the fraction of the memcpy / device copy ceiling.\n"
                   "Plus fixed costs: Context creation, first dispatch per kernel, a 1-element call, 1,000 calls of\n"
                   "1,000 vs one of 10^6, and a small `quatvk convert` process with a cold and a warm driver cache.\n"
                   "Group ops (align_groups: 16 points, align_groups_ragged: 3..1000, mean_groups: 16) run 10^5\n"
                   "groups (quick: 10^4) and ignore --sizes; align_ransac: a tenth as many problems of 64 points, 256\n"
                   "hypotheses each.\n"
                   "ops: " +
                       opsList))
        return kOk;
    Args args(argv, specs);
    bench::Options o;
    o.quick = args.flag("quick");
    o.device = args.value("device", "");
    o.fixedCosts = !args.flag("no-fixed");
    if (auto v = args.value("ops")) {
        o.ops = splitList(*v);
        if (o.ops.empty()) throw UsageError("--ops: empty list");
        for (const auto& op : o.ops)
            if (std::find(bench::allOps().begin(), bench::allOps().end(), op) == bench::allOps().end())
                throw UsageError("--ops: unknown operation '" + op + "' (ops: " + opsList + ")");
    }
    if (auto v = args.value("sizes")) {
        for (const auto& s : splitList(*v)) o.sizes.push_back(parseSize(s));
        if (o.sizes.empty()) throw UsageError("--sizes: empty list");
    }
    o.cliExe = selfExe();
    // The destinations are opened (checked) before the benchmark runs: a missing folder, a
    // read-only target or a full disk is exit 3 at once, not after minutes of timing. Written
    // by the one output writer (output.hpp): links written through, /dev/null and FIFOs in place.
    std::optional<OutputFile> json, svg;
    if (auto j = args.value("json")) json.emplace(*j);
    if (auto s = args.value("svg")) svg.emplace(*s);
    bench::Report rep;
    try {
        rep = bench::run(o);
    } catch (const bench::CheckError& e) {
        throw CheckFailure(std::string(e.what()) + "; no output written");
    }
    std::fflush(stdout);  // the run's table first where --json or --svg is stdout
    if (json) json->write(bench::toJson(rep).dump(2) + "\n");
    if (svg) svg->write(bench::svg(rep));
    if (json) json->commit();
    if (svg) svg->commit();
    std::printf(
        "\nwall ms: the call (GPU: with a workspace where the API has one); e2e ms: from and to the caller's memory\n"
        "with fresh buffers (the free function); M items/s, GB/s: GPU from device time, baselines from wall time;\n"
        "roofline: GB/s over the device copy kernel (GPU) or memcpy (CPU). See docs/performance.md.\n");
    return kOk;
}

}  // namespace quatvk::cli
