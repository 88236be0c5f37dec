// SLERP throughput: pairwise SLERP at N = 4,194,304 and keyframe tracks (10,000 tracks x 64 keys x
// 256 queries; slerp, then step, cubicspline and rotation splines: tracks_* records) on the GPU, against single-threaded CPU loops (glm::slerp, quatvk::cpu) in the
// same run. Results are checked against the double reference before anything is timed; every
// measurement is the median of several interleaved passes (GPU and CPU runs alternate, so a
// slow phase of the machine hits both).
//
//   bench_slerp [out.json] [N] [passes]      (defaults: ./bench_slerp.json, 4194304, 7)
//
// GPU rows: "workspace" = gpu::SlerpWorkspace (buffers kept between calls: the kernel's steady
// state), "one-shot" = gpu::slerp (fresh buffers per call: on lavapipe the page faults of fresh
// memory dominate). Device time is the timestamp-query time of the dispatches; wall time is the
// whole call (copies in and out included).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "common.hpp"
#include "ops/slerp_internal.hpp"
#include "quatvk/context.hpp"
#include "quatvk/slerp.hpp"

using namespace quatvk;

namespace {

struct Sample {
    std::vector<double> device, wall;
};

double maxError(const std::vector<Quat>& got, const std::vector<Quatd>& ref) {
    double e = 0;
    for (std::size_t i = 0; i < got.size(); ++i)
        e = std::max({e, std::fabs(got[i].x - ref[i].x), std::fabs(got[i].y - ref[i].y), std::fabs(got[i].z - ref[i].z),
                      std::fabs(got[i].w - ref[i].w)});
    return e;
}

Quat randomUnit(std::mt19937_64& rng) {
    std::normal_distribution<double> g(0, 1);
    double x = g(rng), y = g(rng), z = g(rng), w = g(rng), s = 1 / std::sqrt(x * x + y * y + z * z + w * w);
    return {float(x * s), float(y * s), float(z * s), float(w * s)};
}

}  // namespace

int main(int argc, char** argv) {
    const std::string jsonPath = argc > 1 ? argv[1] : "bench_slerp.json";
    const std::size_t n = argc > 2 ? std::size_t(std::atoll(argv[2])) : 4194304;
    const int passes = argc > 3 ? std::atoi(argv[3]) : 7;

    Context ctx;
    std::printf("device: %s (%s), %s; direct mapping %s\n", ctx.device().name.c_str(), ctx.device().type.c_str(),
                ctx.device().driver.c_str(), ctx.directMapping() ? "yes" : "no");
    const double memcpyGBs = bench::memcpyBandwidthGBs();
    std::printf("memcpy bandwidth: %.1f GB/s (read + write)\n\n", memcpyGBs);
    std::vector<bench::Json> json;

    // ---- pairwise SLERP ---------------------------------------------------------------------------
    std::mt19937_64 rng(42);
    std::uniform_real_distribution<double> u01(0, 1);
    std::vector<Quat> q0(n), q1(n), out(n);
    std::vector<float> t(n);
    for (std::size_t i = 0; i < n; ++i) {
        q0[i] = randomUnit(rng);
        q1[i] = randomUnit(rng);
        t[i] = float(u01(rng));
    }
    std::vector<glm::quat> g0(n), g1(n), gout(n);
    for (std::size_t i = 0; i < n; ++i) {
        g0[i] = glm::quat(q0[i].w, q0[i].x, q0[i].y, q0[i].z);  // glm's constructor takes w first
        g1[i] = glm::quat(q1[i].w, q1[i].x, q1[i].y, q1[i].z);
    }

    gpu::SlerpWorkspace wsFast(ctx), wsPlain(ctx);
    using detail::SlerpPath;
    struct GpuRun {
        const char* name;
        std::function<void()> run;
    };
    const bool haveFast = detail::resolveSlerpPath(ctx, SlerpPath::automatic) == SlerpPath::fast;
    std::vector<GpuRun> runs;
    if (haveFast)
        runs.push_back({"slerp gpu workspace (texel + u64, fast)",
                        [&] { detail::slerpPairs(ctx, SlerpPath::fast, false, q0, q1, t, out, &wsFast); }});
    runs.push_back({"slerp gpu workspace (plain SSBO)",
                    [&] { detail::slerpPairs(ctx, SlerpPath::plain, false, q0, q1, t, out, &wsPlain); }});
    runs.push_back({"slerp gpu one-shot (gpu::slerp)", [&] { gpu::slerp(ctx, q0, q1, t, out); }});
    runs.push_back({"nlerp gpu workspace", [&] { detail::slerpPairs(ctx, SlerpPath::automatic, true, q0, q1, t, out, &wsFast); }});

    // Check every GPU variant (and glm) against the double reference before timing.
    std::vector<Quatd> ref(n), refN(n);
    {
        std::vector<Quatd> a(n), b(n);
        std::vector<double> td(t.begin(), t.end());
        for (std::size_t i = 0; i < n; ++i) {
            a[i] = {q0[i].x, q0[i].y, q0[i].z, q0[i].w};
            b[i] = {q1[i].x, q1[i].y, q1[i].z, q1[i].w};
        }
        cpu::slerp<double>(a, b, td, ref);
        cpu::nlerp<double>(a, b, td, refN);
    }
    std::vector<double> errors;
    for (auto& r : runs) {
        r.run();
        const bool isN = std::string(r.name).rfind("nlerp", 0) == 0;
        double e = maxError(out, isN ? refN : ref);
        errors.push_back(e);
        std::printf("check %-42s max error %.3g (bound %.0e)\n", r.name, e, kSlerpTol);
        if (!(e <= kSlerpTol)) {
            std::fprintf(stderr, "FAILED: %s is out of tolerance\n", r.name);
            return 1;
        }
    }
    auto glmLoop = [&] {
        for (std::size_t i = 0; i < n; ++i) gout[i] = glm::slerp(g0[i], g1[i], t[i]);
    };
    glmLoop();
    double glmErr = 0;
    for (std::size_t i = 0; i < n; ++i)
        glmErr = std::max({glmErr, std::fabs(gout[i].x - ref[i].x), std::fabs(gout[i].y - ref[i].y),
                           std::fabs(gout[i].z - ref[i].z), std::fabs(gout[i].w - ref[i].w)});
    std::printf("check %-42s max error %.3g (for comparison)\n\n", "glm::slerp (float, 1 thread)", glmErr);
    std::vector<Quat> cpuOut(n);
    auto cpuLoop = [&] { cpu::slerp<float>(q0, q1, t, cpuOut); };

    // Interleaved passes (the first ones above were the warm-up: pipelines compiled, buffers made).
    std::vector<Sample> gs(runs.size());
    std::vector<double> glmT, cpuT;
    for (int p = 0; p < passes; ++p) {
        for (std::size_t r = 0; r < runs.size(); ++r) {
            double t0 = bench::now();
            runs[r].run();
            gs[r].wall.push_back(bench::now() - t0);
            gs[r].device.push_back(ctx.lastDeviceTimeNs() * 1e-9);
        }
        double t0 = bench::now();
        glmLoop();
        glmT.push_back(bench::now() - t0);
        if (p < 3) {  // the double-precision reference loop is slow; three passes are enough
            t0 = bench::now();
            cpuLoop();
            cpuT.push_back(bench::now() - t0);
        }
    }
    const double glmS = bench::median(glmT), cpuS = bench::median(cpuT);
    const double bytesPerItem = 16 + 16 + 4 + 16;
    std::printf("pairwise SLERP, N = %zu, %d passes (medians)\n", n, passes);
    std::printf("%-42s %9s %9s %10s %8s %8s %9s %8s\n", "", "device ms", "wall ms", "M items/s", "GB/s", "x glm", "x glm wall", "/memcpy");
    for (std::size_t r = 0; r < runs.size(); ++r) {
        const double dev = bench::median(gs[r].device), wall = bench::median(gs[r].wall);
        const double mips = double(n) / dev / 1e6, gbs = double(n) * bytesPerItem / dev / 1e9;
        std::printf("%-42s %9.2f %9.2f %10.1f %8.2f %8.2f %9.2f %8.2f\n", runs[r].name, dev * 1e3, wall * 1e3, mips, gbs,
                    glmS / dev, glmS / wall, gbs / memcpyGBs);
        bench::Json j;
        j.str("bench", "slerp_pairs").str("variant", runs[r].name).num("n", double(n)).num("passes", passes)
            .num("device_ms", dev * 1e3).num("wall_ms", wall * 1e3).num("device_ms_min", *std::min_element(gs[r].device.begin(), gs[r].device.end()) * 1e3)
            .num("mitems_per_s", mips).num("gb_per_s", gbs).num("bytes_per_item", bytesPerItem)
            .num("ratio_vs_glm_device", glmS / dev).num("ratio_vs_glm_wall", glmS / wall).num("ratio_vs_memcpy", gbs / memcpyGBs)
            .num("max_error", errors[r]).num("memcpy_gb_per_s", memcpyGBs);
        json.push_back(j);
    }
    std::printf("%-42s %9s %9.2f %10.1f\n", "glm::slerp loop (1 thread)", "", glmS * 1e3, double(n) / glmS / 1e6);
    std::printf("%-42s %9s %9.2f %10.1f\n\n", "quatvk::cpu::slerp<float> (double math)", "", cpuS * 1e3, double(n) / cpuS / 1e6);
    {
        bench::Json j;
        j.str("bench", "slerp_pairs").str("variant", "glm::slerp loop (1 thread)").num("n", double(n)).num("wall_ms", glmS * 1e3)
            .num("mitems_per_s", double(n) / glmS / 1e6).num("max_error", glmErr);
        json.push_back(j);
        bench::Json c;
        c.str("bench", "slerp_pairs").str("variant", "quatvk::cpu::slerp<float> (1 thread)").num("n", double(n))
            .num("wall_ms", cpuS * 1e3).num("mitems_per_s", double(n) / cpuS / 1e6);
        json.push_back(c);
    }

    // ---- keyframe tracks ----------------------------------------------------------------------------
    const std::size_t nTracks = 10000, nKeys = 64, nQueries = 256;
    std::vector<std::uint32_t> koff{0}, qoff{0};
    std::vector<double> times, qt;
    std::vector<Quat> keys;
    times.reserve(nTracks * nKeys);
    keys.reserve(nTracks * nKeys);
    qt.reserve(nTracks * nQueries);
    std::uniform_real_distribution<double> gap(0.01, 0.1);
    for (std::size_t j = 0; j < nTracks; ++j) {
        double tk = u01(rng);
        for (std::size_t k = 0; k < nKeys; ++k) {
            times.push_back(tk);
            keys.push_back(randomUnit(rng));
            tk += gap(rng);  // non-uniform
        }
        koff.push_back(std::uint32_t(keys.size()));
        const double ta = times[koff[j]], tb = times.back();
        for (std::size_t q = 0; q < nQueries; ++q) qt.push_back(ta + (tb - ta) * u01(rng));
        qoff.push_back(std::uint32_t(qt.size()));
    }
    const std::size_t M = qt.size();
    KeyframeTracks tr{koff, times, keys};
    std::vector<Quat> tout(M);
    std::vector<GpuRun> truns;
    if (haveFast)
        truns.push_back({"tracks gpu workspace (fast)",
                         [&] { detail::sampleTracksWith(ctx, SlerpPath::fast, tr, qoff, qt, tout, {}, &wsFast); }});
    truns.push_back({"tracks gpu workspace (plain SSBO)",
                     [&] { detail::sampleTracksWith(ctx, SlerpPath::plain, tr, qoff, qt, tout, {}, &wsPlain); }});
    truns.push_back({"tracks gpu one-shot", [&] { gpu::sampleTracks(ctx, tr, qoff, qt, tout); }});
    std::vector<Quatd> tref(M);
    {
        std::vector<Quatd> kd(keys.size());
        for (std::size_t i = 0; i < keys.size(); ++i) kd[i] = {keys[i].x, keys[i].y, keys[i].z, keys[i].w};
        cpu::sampleTracks<double>(KeyframeTracksd{koff, times, kd}, qoff, qt, tref);
    }
    std::vector<double> terr;
    for (auto& r : truns) {
        r.run();
        terr.push_back(maxError(tout, tref));
        std::printf("check %-42s max error %.3g\n", r.name, terr.back());
        if (!(terr.back() <= kSlerpTol)) {
            std::fprintf(stderr, "FAILED: %s is out of tolerance\n", r.name);
            return 1;
        }
    }
    // CPU baseline: per track, std::upper_bound + glm::slerp, one thread.
    std::vector<glm::quat> gkeys(keys.size()), gtout(M);
    for (std::size_t i = 0; i < keys.size(); ++i) gkeys[i] = glm::quat(keys[i].w, keys[i].x, keys[i].y, keys[i].z);
    auto glmTracks = [&] {
        for (std::size_t j = 0; j < nTracks; ++j) {
            const double* b = times.data() + koff[j];
            const double* e = times.data() + koff[j + 1] - 1;
            for (std::size_t g = qoff[j]; g < qoff[j + 1]; ++g) {
                const double x = qt[g];
                std::size_t i = std::size_t(std::upper_bound(b, e, x) - times.data()) - 1;
                float u = float((x - times[i]) / (times[i + 1] - times[i]));
                gtout[g] = glm::slerp(gkeys[i], gkeys[i + 1], u);
            }
        }
    };
    glmTracks();
    std::vector<Sample> ts(truns.size());
    std::vector<double> glmTT;
    for (int p = 0; p < passes; ++p) {
        for (std::size_t r = 0; r < truns.size(); ++r) {
            double t0 = bench::now();
            truns[r].run();
            ts[r].wall.push_back(bench::now() - t0);
            ts[r].device.push_back(ctx.lastDeviceTimeNs() * 1e-9);
        }
        double t0 = bench::now();
        glmTracks();
        glmTT.push_back(bench::now() - t0);
    }
    const double glmTS = bench::median(glmTT);
    std::printf("\nkeyframe tracks: %zu tracks x %zu keys x %zu queries = %zu queries (medians)\n", nTracks, nKeys, nQueries, M);
    std::printf("%-42s %9s %9s %12s %8s %9s\n", "", "device ms", "wall ms", "M queries/s", "x glm", "x glm wall");
    for (std::size_t r = 0; r < truns.size(); ++r) {
        const double dev = bench::median(ts[r].device), wall = bench::median(ts[r].wall);
        std::printf("%-42s %9.2f %9.2f %12.1f %8.2f %9.2f\n", truns[r].name, dev * 1e3, wall * 1e3, double(M) / dev / 1e6,
                    glmTS / dev, glmTS / wall);
        bench::Json j;
        j.str("bench", "slerp_tracks").str("variant", truns[r].name).num("tracks", double(nTracks)).num("keys_per_track", double(nKeys))
            .num("queries", double(M)).num("device_ms", dev * 1e3).num("wall_ms", wall * 1e3)
            .num("mqueries_per_s", double(M) / dev / 1e6).num("mqueries_per_s_wall", double(M) / wall / 1e6)
            .num("ratio_vs_glm_device", glmTS / dev).num("ratio_vs_glm_wall", glmTS / wall).num("max_error", terr[r]);
        json.push_back(j);
    }
    std::printf("%-42s %9s %9.2f %12.1f\n", "upper_bound + glm::slerp loop (1 thread)", "", glmTS * 1e3, double(M) / glmTS / 1e6);
    {
        bench::Json j;
        j.str("bench", "slerp_tracks").str("variant", "upper_bound + glm::slerp loop (1 thread)").num("queries", double(M))
            .num("wall_ms", glmTS * 1e3).num("mqueries_per_s", double(M) / glmTS / 1e6);
        json.push_back(j);
    }
    // Issue 10's records: tracks_step, tracks_cubicspline, tracks_spline (rotations on the GPU; the
    // double CPU reference with rates and accelerations), each against the CPU reference (one
    // thread, double) on the same tracks. Every GPU result is checked before it is timed.
    {
        // cubicspline keys sign-consistent along each track (as glTF exporters write them): the
        // Hermite sum of keys on opposite hemispheres passes near zero, where normalising
        // amplifies rounding (quatvk/tracks.hpp).
        std::vector<Quat> ckeys = keys;
        for (std::size_t j = 0; j < nTracks; ++j)
            for (std::size_t k = koff[j] + 1; k < koff[j + 1]; ++k) {
                const Quat& a = ckeys[k - 1];
                Quat& b = ckeys[k];
                if (a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w < 0) b = {-b.x, -b.y, -b.z, -b.w};
            }
        std::vector<Quat> tin(keys.size()), toutT(keys.size());
        std::uniform_real_distribution<double> small(-0.1, 0.1);
        for (std::size_t i = 0; i < keys.size(); ++i) {
            tin[i] = {float(small(rng)), float(small(rng)), float(small(rng)), float(small(rng))};
            toutT[i] = {float(small(rng)), float(small(rng)), float(small(rng)), float(small(rng))};
        }
        std::vector<Quatd> kd(keys.size()), ind(keys.size()), outd(keys.size()), ref(M);
        for (std::size_t i = 0; i < keys.size(); ++i) {
            kd[i] = {ckeys[i].x, ckeys[i].y, ckeys[i].z, ckeys[i].w};
            ind[i] = {tin[i].x, tin[i].y, tin[i].z, tin[i].w};
            outd[i] = {toutT[i].x, toutT[i].y, toutT[i].z, toutT[i].w};
        }
        const KeyframeTracks trc{koff, times, ckeys, tin, toutT};
        const KeyframeTracksd trd{koff, times, kd, ind, outd};
        struct Mode {
            const char* bench;
            Interp interp;
            double tol;
        };
        gpu::SlerpWorkspace ws(ctx);
        for (const Mode& md : {Mode{"tracks_step", Interp::step, kSlerpTol}, Mode{"tracks_cubicspline", Interp::cubicspline, 2 * kSlerpTol}}) {
            const TrackOptions o{md.interp, Extrapolate::error};
            cpu::sampleTracks<double>(trd, qoff, qt, ref, o);
            ws.sampleTracks(trc, qoff, qt, tout, o);
            const double err = maxError(tout, ref);
            if (!(err <= md.tol)) {
                std::fprintf(stderr, "FAILED: %s is out of tolerance (%g)\n", md.bench, err);
                return 1;
            }
            std::vector<double> dev, wall, cpuT;
            for (int p = 0; p < passes; ++p) {
                double t0 = bench::now();
                ws.sampleTracks(trc, qoff, qt, tout, o);
                wall.push_back(bench::now() - t0);
                dev.push_back(ctx.lastDeviceTimeNs() * 1e-9);
                t0 = bench::now();
                cpu::sampleTracks<double>(trd, qoff, qt, ref, o);
                cpuT.push_back(bench::now() - t0);
            }
            const double d = bench::median(dev), w = bench::median(wall), c = bench::median(cpuT);
            std::printf("%-20s gpu workspace device %8.2f ms wall %8.2f ms; cpu reference (1 thread) %8.2f ms; x cpu %6.2f (wall %6.2f); max error %.3g\n",
                        md.bench, d * 1e3, w * 1e3, c * 1e3, c / d, c / w, err);
            bench::Json j;
            j.str("bench", md.bench).num("queries", double(M)).num("device_ms", d * 1e3).num("wall_ms", w * 1e3)
                .num("cpu_reference_ms", c * 1e3).num("ratio_vs_cpu_device", c / d).num("ratio_vs_cpu_wall", c / w).num("max_error", err);
            json.push_back(j);
        }
        // Rotation splines: fit (host, double), then rotations + rates + accelerations on the GPU
        // and with the CPU reference.
        double t0 = bench::now();
        const RotationSplines sp = cpu::fitRotationSplines(trc);
        const double fit = bench::now() - t0;
        std::vector<Vec3d> rates(M), acc(M);
        std::vector<Vec3> grates(M), gacc(M);
        cpu::sampleRotationSplines(sp, qoff, qt, ref, rates, acc);
        gpu::sampleRotationSplines(ctx, sp, qoff, qt, tout, grates, gacc);
        const double err = maxError(tout, ref);
        if (!(err <= 2 * kSlerpTol)) {
            std::fprintf(stderr, "FAILED: tracks_spline is out of tolerance (%g)\n", err);
            return 1;
        }
        std::vector<double> dev, wall, cpuT;
        for (int p = 0; p < passes; ++p) {
            t0 = bench::now();
            gpu::sampleRotationSplines(ctx, sp, qoff, qt, tout, grates, gacc);
            wall.push_back(bench::now() - t0);
            dev.push_back(ctx.lastDeviceTimeNs() * 1e-9);
            t0 = bench::now();
            cpu::sampleRotationSplines(sp, qoff, qt, ref, rates, acc);
            cpuT.push_back(bench::now() - t0);
        }
        const double d = bench::median(dev), w = bench::median(wall), c = bench::median(cpuT);
        std::printf("%-20s fit %8.2f ms (host); gpu with rates device %8.2f ms wall %8.2f ms; cpu with rates (1 thread) %8.2f ms; max error %.3g\n",
                    "tracks_spline", fit * 1e3, d * 1e3, w * 1e3, c * 1e3, err);
        bench::Json j;
        j.str("bench", "tracks_spline").num("queries", double(M)).num("fit_ms", fit * 1e3).num("device_ms", d * 1e3)
            .num("wall_ms", w * 1e3).num("cpu_reference_with_rates_ms", c * 1e3).num("ratio_vs_cpu_device", c / d)
            .num("ratio_vs_cpu_wall", c / w).num("max_error", err);
        json.push_back(j);
    }
    bench::writeJson(jsonPath, json);
    std::printf("\nwrote %s\n", jsonPath.c_str());
    return 0;
}
