// The timing machinery shared by the run (runner.cpp) and the fixed-cost records (fixed_costs.cpp):
// Runner prints and stores records, measures one case in interleaved passes. Internal.
#pragma once

#include <cstdarg>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "bench_lib.hpp"
#include "lib/common.hpp"

namespace quatvk::bench {

struct Runner {
    Context& ctx;
    const Options& opt;
    Report& rep;
    double memcpyGBs = 0, deviceCopyGBs = 0;

    void log(const char* fmt, ...) __attribute__((format(printf, 2, 3))) {
        if (!opt.log) return;
        va_list ap;
        va_start(ap, fmt);
        std::vfprintf(opt.log, fmt, ap);
        va_end(ap);
        std::fflush(opt.log);
    }

    /// A fixed-cost record: wall (and device) seconds of one measured call or step.
    void fixed(const std::string& op, std::optional<double> n, double wallS, std::optional<double> devS = {},
               const std::string& backend = "gpu", bool throughput = false) {
        Record r{op, backend};
        r.n = n;
        r.wall_ms = wallS * 1e3;
        if (devS && *devS > 0) r.device_ms = *devS * 1e3;
        if (throughput && n && wallS > 0) r.items_per_s = *n / wallS;
        add(r);
    }

    static std::optional<double> pos(double v) {
        return v > 0 && std::isfinite(v) ? std::optional<double>(v) : std::nullopt;
    }

    void add(Record r) {
        auto f = [](const std::optional<double>& v, const char* fmt) {
            char b[32];
            if (v) std::snprintf(b, sizeof b, fmt, *v);
            else std::snprintf(b, sizeof b, "-");
            return std::string(b);
        };
        log("%-30s %9s %-10s %10s %10s %10s %11s %8s %7s\n", r.op.c_str(), f(r.n, "%.0f").c_str(), r.backend.c_str(),
            f(r.device_ms, "%.4g").c_str(), f(r.wall_ms, "%.4g").c_str(), f(r.e2e_ms, "%.4g").c_str(),
            f(r.items_per_s ? std::optional<double>(*r.items_per_s / 1e6) : std::nullopt, "%.4g").c_str(),
            f(r.gb_per_s, "%.3g").c_str(), f(r.roofline_fraction, "%.3f").c_str());
        rep.results.push_back(std::move(r));
    }

    /// Wall seconds per call of f over `reps` calls; dev gets the mean device seconds per call.
    double timeReps(const std::function<void()>& f, int reps, double* dev = nullptr) {
        double devSum = 0;
        const double t0 = now();
        for (int i = 0; i < reps; ++i) {
            f();
            if (dev) devSum += ctx.lastDeviceTimeNs() * 1e-9;
        }
        const double t = (now() - t0) / reps;
        if (dev) *dev = devSum / reps;
        return t;
    }

    void measure(const std::string& op, Case& c) {
        CheckResult cr = c.check();
        if (!(cr.worst <= cr.tol)) {
            char b[256];
            std::snprintf(b, sizeof b, "%s, n = %.0f: GPU %s max error %.3g > tolerance %.3g (nothing timed)",
                          op.c_str(), c.items, cr.what.c_str(), cr.worst, cr.tol);
            throw CheckError(b);
        }
        struct Fn {
            std::string name;
            std::function<void()> f;
            bool gpu;
            int reps = 1;
            std::vector<double> wall, dev;
        };
        std::vector<Fn> fns;
        fns.push_back({"gpu", c.gpu, true});
        if (c.gpuE2e) fns.push_back({"gpu_e2e", c.gpuE2e, true});
        for (auto& b : c.baselines) fns.push_back({b.first, b.second, false});
        const double minSample = opt.quick ? 1e-3 : 2e-3, budget = opt.quick ? 0.4 : 3.0;
        const int maxPasses = opt.quick ? 5 : 7;
        double passTime = 0;
        bool allSingle = true;
        std::vector<double> t0s, d0s;
        for (auto& f : fns) {  // warm-up, and the repetitions that make one sample >= minSample
            double dev = 0;
            double t = timeReps(f.f, 1, f.gpu ? &dev : nullptr);
            f.reps = int(std::clamp(std::ceil(minSample / std::max(t, 1e-9)), 1.0, 100000.0));
            passTime += t * f.reps;
            allSingle = allSingle && t >= 0.05;
            t0s.push_back(t);
            d0s.push_back(dev);
        }
        const int passes = int(std::clamp(std::floor(budget / std::max(passTime, 1e-9)), 3.0, double(maxPasses)));
        int p0 = 0;
        if (allSingle) {
            // Every call took >= 50 ms (large n; the GPU was warmed by the check, the baselines'
            // outputs are already touched): the warm-up round is an interleaved pass, kept.
            for (std::size_t k = 0; k < fns.size(); ++k) {
                fns[k].reps = 1;
                fns[k].wall.push_back(t0s[k]);
                fns[k].dev.push_back(d0s[k]);
            }
            p0 = 1;
        }
        for (int p = p0; p < passes; ++p)
            for (auto& f : fns) {
                double dev = 0;
                f.wall.push_back(timeReps(f.f, f.reps, f.gpu ? &dev : nullptr));
                f.dev.push_back(dev);
            }
        const double n = c.items;
        const Fn& g = fns[0];
        const Fn* e2e = c.gpuE2e ? &fns[1] : nullptr;
        const double gd = median(g.dev), gw = median(g.wall), ge = e2e ? median(e2e->wall) : gw;
        {
            Record r{op, "gpu"};
            r.n = n;
            r.device_ms = pos(gd * 1e3);
            r.wall_ms = gw * 1e3;
            r.e2e_ms = ge * 1e3;
            const double t = r.device_ms ? gd : gw;
            r.items_per_s = n / t;
            r.gb_per_s = pos(c.bytes / t / 1e9);
            const double ceil = deviceCopyGBs > 0 ? deviceCopyGBs : memcpyGBs;
            if (r.gb_per_s) r.roofline_fraction = *r.gb_per_s / ceil;
            add(r);
        }
        for (std::size_t k = e2e ? 2 : 1; k < fns.size(); ++k) {
            const Fn& b = fns[k];
            const double w = median(b.wall);
            Record r{op, b.name};
            r.n = n;
            r.wall_ms = w * 1e3;
            r.e2e_ms = w * 1e3;  // the CPU works in the caller's memory: the call is end to end
            r.items_per_s = n / w;
            r.gb_per_s = pos(c.bytes / w / 1e9);
            if (r.gb_per_s) r.roofline_fraction = *r.gb_per_s / memcpyGBs;
            add(r);
            PairedRatio pr{op, b.name, n};
            std::vector<double> rw, rd, re;
            for (int p = 0; p < passes; ++p) {
                rw.push_back(b.wall[p] / g.wall[p]);
                if (g.dev[p] > 0) rd.push_back(b.wall[p] / g.dev[p]);
                if (e2e) re.push_back(b.wall[p] / e2e->wall[p]);
            }
            pr.vs_wall = median(rw);
            if (!rd.empty()) pr.vs_device = median(rd);
            pr.vs_e2e = e2e ? median(re) : pr.vs_wall;
            pr.passes = passes;
            rep.ratios.push_back(pr);
        }
        log("%-30s %9s check: %s max error %.3g (tolerance %.3g); %d passes; %s / gpu (paired, wall):", "", "",
            cr.what.c_str(), cr.worst, cr.tol, passes, "baseline");
        for (auto& pr : rep.ratios)
            if (pr.op == op && pr.n == n) log(" %s %.3gx", pr.baseline.c_str(), pr.vs_wall);
        log("\n");
    }
};

/// Before the cases: Vulkan enumeration, Context creation (seconds measured by run()), empty dispatch.
void fixedCostsBefore(Runner& R, double enumerateS, double contextS);
/// After the cases: first dispatch of each op on a fresh Context, many small calls against one.
void fixedCostsAfter(Runner& R, const ContextOptions& co, const std::vector<std::string>& ops);
/// Start-up records: small `quatvk convert` processes (cold and warm driver cache), and file to file.
void startupCosts(Runner& R);

}  // namespace quatvk::bench
