// quatvk::bench::run (see bench_lib.hpp and docs/performance.md): the header, the ceilings, every case at
// every size, the fixed-cost records.
#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <stdexcept>
#include <thread>

#include "bench_lib.hpp"
#include "lib/cases.hpp"
#include "lib/runner.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/version.hpp"

namespace quatvk::bench {

const char* gitCommit();  // git_commit.cpp (embedded at configure time)

namespace {

std::string cpuModel() {
    std::ifstream f("/proc/cpuinfo");
    std::string line;
    while (std::getline(f, line))
        if (line.rfind("model name", 0) == 0) {
            auto p = line.find(':');
            if (p != std::string::npos) return line.substr(line.find_first_not_of(" \t", p + 1));
        }
    return "unknown";
}

std::string utcNow() {
    std::time_t t = std::time(nullptr);
    std::tm tm{};
    gmtime_r(&t, &tm);
    char b[32];
    std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
    return b;
}

double memcpyBandwidthGBs(std::size_t bytes, int reps) {
    std::vector<char> a(bytes, 1), b(bytes, 0);
    std::memcpy(b.data(), a.data(), bytes);
    std::vector<double> t;
    for (int i = 0; i < reps; ++i) {
        double t0 = now();
        std::memcpy(b.data(), a.data(), bytes);
        t.push_back(now() - t0);
        gSink = gSink + b[std::size_t(i) * 4096 % bytes];
    }
    return 2.0 * double(bytes) / median(t) / 1e9;  // bytes read + written
}

}  // namespace

std::vector<std::size_t> defaultSizes(bool quick) {
    if (quick) return {1, 64, 1024, 16384, std::size_t(1) << 18, std::size_t(1) << 20};
    std::vector<std::size_t> s = {1, 64};
    for (int e = 10; e <= 24; e += 2) s.push_back(std::size_t(1) << e);
    return s;
}

Report run(const Options& opt) {
    std::vector<std::string> ops = opt.ops.empty() ? allOps() : opt.ops;
    for (auto& o : ops)
        if (std::find(allOps().begin(), allOps().end(), o) == allOps().end()) {
            std::string all;
            for (auto& a : allOps()) all += (all.empty() ? "" : ", ") + a;
            throw std::invalid_argument("unknown op '" + o + "' (ops: " + all + ")");
        }
    std::vector<std::size_t> sizes = opt.sizes.empty() ? defaultSizes(opt.quick) : opt.sizes;
    for (auto s : sizes)
        if (s == 0) throw std::invalid_argument("sizes must be at least 1");
    const std::size_t groups = opt.quick ? 10000 : 100000;

    Report rep;
    ContextOptions co;
    co.device = opt.device;
    double t0 = now();
    (void)Context::enumerate();
    const double tEnum = now() - t0;
    t0 = now();
    Context ctx(co);
    const double tCtx = now() - t0;
    Runner R{ctx, opt, rep};

    R.memcpyGBs = memcpyBandwidthGBs(opt.quick ? std::size_t(64) << 20 : std::size_t(256) << 20, opt.quick ? 3 : 5);
    {  // the device copy kernel: gpu::conjugate reads and writes 16 bytes per item and flips three signs
        const std::size_t n = opt.quick ? std::size_t(1) << 20 : std::size_t(1) << 22;
        std::vector<Quat> q = quats(n, 1), o(n);
        gpu::conjugate(ctx, q, o);
        std::vector<double> dev;
        for (int i = 0; i < 5; ++i) {
            gpu::conjugate(ctx, q, o);
            dev.push_back(ctx.lastDeviceTimeNs() * 1e-9);
        }
        const double d = median(dev);
        R.deviceCopyGBs = d > 0 ? 32.0 * double(n) / d / 1e9 : 0;
    }
    const DeviceInfo& dv = ctx.device();
    const char* lp = std::getenv("LP_NUM_THREADS");
    const char* val = std::getenv("QUATVK_VALIDATION");
    rep.header = {
        {"tool", "quatvk bench"},
        {"schema", 1},
        {"device", dv.name},
        {"device_type", dv.type},
        {"driver", dv.driver},
        {"cpu_model", cpuModel()},
        {"threads", std::thread::hardware_concurrency()},
        {"lp_num_threads", lp ? nlohmann::json(lp) : nlohmann::json(nullptr)},
        {"validation", val && std::string(val) == "1"},
        {"memcpy_gb_per_s", R.memcpyGBs},
        {"device_copy_gb_per_s", R.deviceCopyGBs > 0 ? nlohmann::json(R.deviceCopyGBs) : nlohmann::json(nullptr)},
        {"device_copy_kernel", "gpu::conjugate (16 B read + 16 B written per item), device time"},
        {"date", utcNow()},
        {"git_commit", gitCommit()},
        {"version", kVersion},
        {"quick", opt.quick},
        {"sizes", sizes},
        {"ops", ops},
        {"group_count", groups},
        {"direct_mapping", ctx.directMapping()}};
    R.log("quatvk bench on %s (%s, %s); CPU %s, %u threads; memcpy %.3g GB/s; device copy kernel %.3g GB/s%s\n",
          dv.name.c_str(), dv.type.c_str(), dv.driver.c_str(), cpuModel().c_str(), std::thread::hardware_concurrency(),
          R.memcpyGBs, R.deviceCopyGBs,
          val && std::string(val) == "1" ? "  [validation layer ON: timings are not representative]" : "");
    R.log("%-30s %9s %-10s %10s %10s %10s %11s %8s %7s\n", "op", "n", "backend", "device ms", "wall ms", "e2e ms",
          "M items/s", "GB/s", "roofline");

    if (opt.fixedCosts) fixedCostsBefore(R, tEnum, tCtx);

    for (const auto& op : ops) {
        rep.bytesPerItem.push_back({op, bytesPerItem(op)});
        std::vector<std::size_t> ns = isGroupOp(op) ? std::vector<std::size_t>{groups} : sizes;
        for (auto n : ns) {
            Case c = makeCase(op, ctx, n);
            if (op == "align_groups_ragged") rep.bytesPerItem.back().second = c.bytes / c.items;
            R.measure(op, c);
        }
    }

    if (opt.fixedCosts) fixedCostsAfter(R, co, ops);
    if (opt.fixedCosts && !opt.cliExe.empty()) startupCosts(R);
    return rep;
}

}  // namespace quatvk::bench
