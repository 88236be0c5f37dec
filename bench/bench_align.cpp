// Horn's absolute orientation and the rotation mean on the GPU against single-threaded CPU loops
// in the same run (results checked before anything is timed; medians of interleaved passes):
//  1. one problem of N = 16,777,216 points: gpu::align (device time of the reduction, wall time
//     of the call) vs a plain one-thread C++ loop over the same float data accumulating the same
//     sums in double (and quatvk::cpu::align, the two-pass reference);
//  2. 100,000 groups of 16 points end to end (host eigen solves included): gpu::alignGroups vs a
//     loop of Eigen::umeyama (and cpu::alignGroups);
//  3. 100,000 groups of 3 to 1000 points (about 5e7 points): gpu::alignGroups vs cpu::alignGroups;
//  4. the mean of N quaternions: gpu::mean vs a plain loop accumulating sum q q^T in double.
// Accuracy: rotation error against the true motion and against the CPU reference, and the
// far-centroid case of the issue (10^6 points, centroid 1000x the spread away).
//
//   bench_align [out.json] [N] [passes]        (defaults: ./bench_align.json, 16777216, 5)
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "common.hpp"
#include "quatvk/align.hpp"
#include "quatvk/cpu.hpp"

using namespace quatvk;

namespace {

Vec3d rot(const Quatd& q, const Vec3d& p) {
    Quatd qq[1] = {q};
    Vec3d pp[1] = {p}, out[1];
    cpu::rotate<double>(qq, pp, out);
    return out[0];
}

double angle(const Quatd& a, const Quatd& b) {  // rotation angle of a^-1 b (sign-invariant)
    double d = std::fabs(a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w);
    double m = 0, p = 0;
    double s = a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z < 0 ? -1 : 1;
    for (int k = 0; k < 4; ++k) {
        double x = (&a.x)[k], y = s * (&b.x)[k];
        m += (x - y) * (x - y);
        p += (x + y) * (x + y);
    }
    (void)d;
    return 4 * std::atan2(std::sqrt(m), std::sqrt(p));
}

Quatd randomUnit(std::mt19937_64& rng) {
    std::normal_distribution<double> g(0, 1);
    double x = g(rng), y = g(rng), z = g(rng), w = g(rng), s = 1 / std::sqrt(x * x + y * y + z * z + w * w);
    return {x * s, y * s, z * s, w * s};
}

struct Data {
    std::vector<Vec3> a, b;
    Quatd q;
    Vec3d t;
};

/// n points (anisotropic cloud, spread ~1 around `centre`), moved by a random rotation and t, noise.
Data makeData(std::size_t n, std::uint64_t seed, Vec3d centre, double noise, Vec3d t) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0, 1);
    Data d;
    d.q = randomUnit(rng);
    d.t = t;
    d.a.resize(n);
    d.b.resize(n);
    Mat3d R;
    cpu::toMatrix<double>(std::span<const Quatd>(&d.q, 1), std::span<Mat3d>(&R, 1));
    for (std::size_t i = 0; i < n; ++i) {
        Vec3 a{float(centre.x + g(rng)), float(centre.y + 0.7 * g(rng)), float(centre.z + 0.4 * g(rng))};
        double r[3];
        for (int k = 0; k < 3; ++k) r[k] = R(k, 0) * a.x + R(k, 1) * a.y + R(k, 2) * a.z;
        d.a[i] = a;
        d.b[i] = {float(r[0] + t.x + noise * g(rng)), float(r[1] + t.y + noise * g(rng)), float(r[2] + t.z + noise * g(rng))};
    }
    return d;
}

/// The plain single-threaded baseline: the same sums as the GPU reduction, in double, one pass.
struct PlainSums {
    double w, sa[3], sb[3], sab[9], saa, sbb;
};
PlainSums plainLoop(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
    PlainSums s{};
    for (std::size_t i = 0; i < a.size(); ++i) {
        double ax = a[i].x, ay = a[i].y, az = a[i].z, bx = b[i].x, by = b[i].y, bz = b[i].z;
        s.w += 1;
        s.sa[0] += ax, s.sa[1] += ay, s.sa[2] += az;
        s.sb[0] += bx, s.sb[1] += by, s.sb[2] += bz;
        s.sab[0] += ax * bx, s.sab[1] += ax * by, s.sab[2] += ax * bz;
        s.sab[3] += ay * bx, s.sab[4] += ay * by, s.sab[5] += ay * bz;
        s.sab[6] += az * bx, s.sab[7] += az * by, s.sab[8] += az * bz;
        s.saa += ax * ax + ay * ay + az * az;
        s.sbb += bx * bx + by * by + bz * bz;
    }
    return s;
}

struct Timing {
    std::vector<double> dev, wall;
    void add(double w, double d) {
        wall.push_back(w);
        dev.push_back(d);
    }
};

double timed(const std::function<void()>& f) {
    double t0 = bench::now();
    f();
    return bench::now() - t0;
}

volatile double gSink = 0;

}  // namespace

int main(int argc, char** argv) {
    const std::string jsonPath = argc > 1 ? argv[1] : "bench_align.json";
    const std::size_t N = argc > 2 ? std::size_t(std::atoll(argv[2])) : 16777216;
    const int passes = argc > 3 ? std::atoi(argv[3]) : 5;
    Context ctx;
    gpu::AlignWorkspace ws(ctx);  // device buffers kept between calls (steady state)
    const double bw = bench::memcpyBandwidthGBs();
    std::printf("quatvk bench_align on %s; memcpy bandwidth %.1f GB/s (read + write); %d passes, medians\n\n",
                ctx.device().name.c_str(), bw, passes);
    std::vector<bench::Json> rows;
    bool ok = true;

    // ---- accuracy: the far-centroid case ---------------------------------------------
    {
        Data d = makeData(1000000, 7, {1000, -700, 400}, 0.0, {1200, 300, -900});
        AlignResult g = gpu::align(ctx, d.a, d.b);
        AlignResult c = cpu::align<float>(d.a, d.b);
        double tn = std::sqrt(d.t.x * d.t.x + d.t.y * d.t.y + d.t.z * d.t.z);
        double te = std::sqrt((g.translation.x - d.t.x) * (g.translation.x - d.t.x) + (g.translation.y - d.t.y) * (g.translation.y - d.t.y) +
                              (g.translation.z - d.t.z) * (g.translation.z - d.t.z)) / tn;
        std::printf("accuracy, 10^6 points, centroid 1000x the spread away, noise-free:\n"
                    "  GPU rotation error %.3g rad (limit 1e-5), translation error %.3g relative (limit 1e-5);"
                    " GPU vs CPU %.3g rad; CPU rotation error %.3g rad\n\n",
                    angle(g.q, d.q), te, angle(g.q, c.q), angle(c.q, d.q));
        ok = ok && angle(g.q, d.q) < 1e-5 && te < 1e-5;
        bench::Json j;
        j.str("case", "accuracy far centroid").num("n", 1e6).num("gpu_rotation_error_rad", angle(g.q, d.q))
            .num("gpu_translation_rel_error", te).num("gpu_vs_cpu_rad", angle(g.q, c.q)).num("cpu_rotation_error_rad", angle(c.q, d.q));
        rows.push_back(j);
    }

    // ---- 1. one problem of N points ----------------------------------------------------------
    {
        Data d = makeData(N, 1, {5, -3, 2}, 0.01, {0.5, 1, -2});
        AlignResult g = gpu::align(ctx, d.a, d.b, {}, {false, false});
        AlignResult g2 = gpu::align(ctx, d.a, d.b);
        AlignResult c = cpu::align<float>(d.a, d.b);
        PlainSums ps = plainLoop(d.a, d.b);
        std::printf("1. one problem, N = %zu points (%.0f MB of float data)\n", N, 24.0 * double(N) / 1e6);
        std::printf("   check: GPU vs CPU reference %.3g rad, GPU vs truth %.3g rad, rmsd GPU %.6g (second pass %.6g) CPU %.6g,"
                    " plain-loop weight %.0f\n", angle(g.q, c.q), angle(g.q, d.q), g.rmsd, g2.rmsd, c.rmsd, ps.w);
        if (!(angle(g.q, c.q) < 2e-6 && g.flags == 0 && std::fabs(g2.rmsd - c.rmsd) < 1e-4 * c.rmsd)) {
            std::printf("   results out of tolerance: not timing\n");
            return 1;
        }
        Timing tg, tg2, tc, tp, to;
        gSink = gSink + ws.align(d.a, d.b).q.w;  // warm-up: pipelines, workspace memory
        for (int p = 0; p < passes; ++p) {
            double w = timed([&] { gSink = gSink + ws.align(d.a, d.b, {}, {false, false}).q.w; });
            tg.add(w, ctx.lastDeviceTimeNs() * 1e-9);
            w = timed([&] { gSink = gSink + ws.align(d.a, d.b).q.w; });
            tg2.add(w, ctx.lastDeviceTimeNs() * 1e-9);
            if (p < 2) to.add(timed([&] { gSink = gSink + gpu::align(ctx, d.a, d.b, {}, {false, false}).q.w; }), 0);
            tp.add(timed([&] { gSink = gSink + plainLoop(d.a, d.b).sab[1]; }), 0);
            if (p < 2) tc.add(timed([&] { gSink = gSink + cpu::align<float>(d.a, d.b).q.w; }), 0);
        }
        double gd = bench::median(tg.dev), gw = bench::median(tg.wall), g2d = bench::median(tg2.dev), g2w = bench::median(tg2.wall);
        double pl = bench::median(tp.wall), cr = bench::median(tc.wall), ow = bench::median(to.wall);
        double bytes = 24.0 * double(N);
        std::printf("   %-34s %10s %10s %10s %9s %9s %9s\n", "", "device ms", "wall ms", "Mpts/s", "GB/s", "vs loop", "dev/memcpy");
        std::printf("   %-34s %10.2f %10.2f %10.1f %9.2f %8.2fx %8.0f%%\n", "GPU align (sums only)", gd * 1e3, gw * 1e3,
                    double(N) / gd / 1e6, bytes / gd / 1e9, pl / gd, 100 * bytes / gd / 1e9 / bw);
        std::printf("   %-34s %10s %10.2f %10s %9s %8.2fx\n", "  same, wall time end to end", "", gw * 1e3, "", "", pl / gw);
        std::printf("   %-34s %10s %10.2f %10s %9s %8.2fx\n", "  one-shot gpu::align (fresh memory)", "", ow * 1e3, "", "", pl / ow);
        std::printf("   %-34s %10.2f %10.2f %10.1f %9s %8.2fx\n", "GPU align (+ rmsd residual pass)", g2d * 1e3, g2w * 1e3,
                    double(N) / g2d / 1e6, "", pl / g2d);
        std::printf("   %-34s %10s %10.2f %10.1f %9.2f %8.2fx\n", "plain C++ loop, 1 thread (double)", "", pl * 1e3,
                    double(N) / pl / 1e6, bytes / pl / 1e9, 1.0);
        std::printf("   %-34s %10s %10.2f %10.1f %9s %8.2fx\n\n", "quatvk::cpu::align (3 passes)", "", cr * 1e3, double(N) / cr / 1e6,
                    "", pl / cr);
        bench::Json j;
        j.str("case", "one problem").num("n", double(N)).num("gpu_device_s", gd).num("gpu_wall_s", gw).num("gpu_rmsd_pass_device_s", g2d)
            .num("gpu_rmsd_pass_wall_s", g2w).num("plain_loop_s", pl).num("cpu_align_s", cr).num("speedup_device_vs_loop", pl / gd)
            .num("speedup_wall_vs_loop", pl / gw).num("gpu_oneshot_wall_s", ow).num("gpu_points_per_s", double(N) / gd).num("gpu_GBps", bytes / gd / 1e9)
            .num("memcpy_GBps", bw).num("gpu_vs_cpu_rad", angle(g.q, c.q)).str("device", ctx.device().name);
        rows.push_back(j);
    }

    // ---- 2. 100,000 groups of 16 points ------------------------------------------------------
    auto groupsCase = [&](const char* name, std::vector<std::uint32_t> sizes, bool withEigen) {
        std::vector<std::uint32_t> off{0};
        for (auto s : sizes) off.push_back(off.back() + s);
        const std::size_t G = sizes.size(), P = off.back();
        Data d = makeData(P, 3, {0, 0, 0}, 0.001, {1, 2, 3});
        std::vector<AlignResult> g(G), g2(G), c(G);
        gpu::alignGroups(ctx, d.a, d.b, off, g, {}, {false, false});
        gpu::alignGroups(ctx, d.a, d.b, off, g2);
        cpu::alignGroups<float>(d.a, d.b, off, c);
        std::vector<Eigen::Matrix4d> eig(withEigen ? G : 0);
        auto eigenLoop = [&] {
            for (std::size_t k = 0; k < G; ++k) {
                Eigen::Map<const Eigen::Matrix<float, 3, Eigen::Dynamic>> A(&d.a[off[k]].x, 3, sizes[k]), B(&d.b[off[k]].x, 3, sizes[k]);
                eig[k] = Eigen::umeyama(A.cast<double>(), B.cast<double>(), false);
            }
        };
        if (withEigen) eigenLoop();
        double worst = 0, worstEigen = 0, worstRmsd = 0;
        std::size_t flagged = 0;
        for (std::size_t k = 0; k < G; ++k) {
            if (c[k].flags) {
                ++flagged;
                continue;
            }
            double relgap = (c[k].eigenvalues[0] - c[k].eigenvalues[1]) / c[k].eigenvalues[0];
            if (relgap >= 0.25) worst = std::max(worst, angle(g[k].q, c[k].q));
            worstRmsd = std::max(worstRmsd, std::fabs(g2[k].rmsd - c[k].rmsd) / c[k].rmsd);
            if (withEigen)
                for (int i = 0; i < 3; ++i)
                    for (int jj = 0; jj < 3; ++jj) worstEigen = std::max(worstEigen, std::fabs(c[k].matrix(i, jj) - eig[k](i, jj)));
        }
        std::printf("%s: %zu groups, %zu points\n   check: GPU vs CPU %.3g rad (groups with gap >= 1/4), rmsd (second pass) %.3g"
                    " relative, CPU vs Eigen::umeyama %.3g, %zu flagged\n",
                    name, G, P, worst, worstRmsd, worstEigen, flagged);
        if (!(worst < 2e-6 && worstRmsd < 1e-3 && worstEigen < 1e-9)) {
            std::printf("   results out of tolerance: not timing\n");
            ok = false;
            return;
        }
        Timing tg, tg2, te, tc, to;
        ws.alignGroups(d.a, d.b, off, g2);  // warm-up
        for (int p = 0; p < passes; ++p) {
            // The call first, then its device time (not both as arguments: their order is unspecified).
            double w = timed([&] { ws.alignGroups(d.a, d.b, off, g, {}, {false, false}); });
            tg.add(w, ctx.lastDeviceTimeNs() * 1e-9);
            w = timed([&] { ws.alignGroups(d.a, d.b, off, g2); });
            tg2.add(w, ctx.lastDeviceTimeNs() * 1e-9);
            if (p < 2) to.add(timed([&] { gpu::alignGroups(ctx, d.a, d.b, off, g, {}, {false, false}); }), 0);
            if (withEigen) te.add(timed(eigenLoop), 0);
            if (p < 2) tc.add(timed([&] { cpu::alignGroups<float>(d.a, d.b, off, c); }), 0);
        }
        double gw = bench::median(tg.wall), gd = bench::median(tg.dev), g2w = bench::median(tg2.wall), g2d = bench::median(tg2.dev);
        double ew = withEigen ? bench::median(te.wall) : 0, cw = bench::median(tc.wall), ow = bench::median(to.wall);
        double base = withEigen ? ew : cw;
        // Paired ratios (the Eigen loop and the GPU call of the same pass): this VM's speed drifts
        // between phases, and a pair shares its phase.
        std::vector<double> paired;
        if (withEigen)
            for (std::size_t p = 0; p < te.wall.size(); ++p) paired.push_back(te.wall[p] / tg.wall[p]);
        ws.alignGroups(d.a, d.b, off, g, {}, {false, false});
        const auto submits = ctx.lastSubmits(), dispatches = ctx.lastDispatches();
        std::printf("   one call: %llu submit(s), %llu dispatch(es)\n", (unsigned long long)submits, (unsigned long long)dispatches);
        std::printf("   %-40s %10s %10s %12s %9s\n", "", "device ms", "wall ms", "groups/s", withEigen ? "vs Eigen" : "vs cpu::");
        std::printf("   %-40s %10.2f %10.2f %12.3g %8.2fx\n", "GPU alignGroups (rmsd from sums)", gd * 1e3, gw * 1e3, double(G) / gw, base / gw);
        std::printf("   %-40s %10.2f %10.2f %12.3g %8.2fx\n", "GPU alignGroups (+ rmsd residual pass)", g2d * 1e3, g2w * 1e3, double(G) / g2w,
                    base / g2w);
        std::printf("   %-40s %10s %10.2f %12.3g %8.2fx\n", "  one-shot gpu::alignGroups (fresh memory)", "", ow * 1e3, double(G) / ow, base / ow);
        if (withEigen) std::printf("   %-40s %10s %10.2f %12.3g %8.2fx\n", "loop of Eigen::umeyama (double)", "", ew * 1e3, double(G) / ew, 1.0);
        if (withEigen)
            std::printf("   paired per pass (Eigen loop / GPU call, same phase): median %.2fx, min %.2fx, max %.2fx\n",
                        bench::median(paired), *std::min_element(paired.begin(), paired.end()),
                        *std::max_element(paired.begin(), paired.end()));
        std::printf("   %-40s %10s %10.2f %12.3g %8.2fx\n\n", "quatvk::cpu::alignGroups (3 passes)", "", cw * 1e3, double(G) / cw, base / cw);
        bench::Json j;
        j.str("case", name).num("groups", double(G)).num("points", double(P)).num("gpu_wall_s", gw).num("gpu_device_s", gd)
            .num("gpu_rmsd_pass_wall_s", g2w).num("gpu_rmsd_pass_device_s", g2d).num("eigen_umeyama_loop_s", ew).num("cpu_groups_s", cw)
            .num("speedup_wall_vs_baseline", base / gw).num("gpu_oneshot_wall_s", ow).num("gpu_vs_cpu_rad", worst).str("baseline", withEigen ? "Eigen::umeyama loop" : "cpu::alignGroups")
            .num("submits", double(submits)).num("dispatches", double(dispatches)).num("paired_speedup_median", withEigen ? bench::median(paired) : 0);
        rows.push_back(j);
    };
    groupsCase("2. 100,000 groups of 16 points, end to end", std::vector<std::uint32_t>(100000, 16), true);
    {
        std::mt19937 rng(5);
        std::vector<std::uint32_t> sizes(100000);
        for (auto& s : sizes) s = 3 + rng() % 998;
        groupsCase("3. 100,000 groups of 3 to 1000 points", sizes, false);
    }

    // ---- 4. the mean of N quaternions --------------------------------------------------------
    {
        std::mt19937_64 rng(9);
        std::normal_distribution<double> g(0, 0.3);
        Quatd q0 = randomUnit(rng);
        std::vector<Quat> q(N);
        for (auto& e : q) {
            Quatd d{q0.x + g(rng) * 0.3, q0.y + g(rng) * 0.3, q0.z + g(rng) * 0.3, q0.w + g(rng) * 0.3};
            double s = (rng() & 1 ? -1 : 1) / std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z + d.w * d.w);
            e = {float(d.x * s), float(d.y * s), float(d.z * s), float(d.w * s)};
        }
        auto plainMean = [&] {
            double m[10] = {};
            for (const Quat& e : q) {
                double v[4] = {e.x, e.y, e.z, e.w}, inv = 1 / (v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
                int k = 0;
                for (int a = 0; a < 4; ++a)
                    for (int b = a; b < 4; ++b) m[k++] += v[a] * v[b] * inv;
            }
            return m[9];
        };
        MeanResult gm = ws.mean(q), cm = cpu::mean<float>(q);
        std::printf("4. mean of N = %zu quaternions\n   check: GPU vs CPU %.3g rad\n", N, angle(gm.q, cm.q));
        Timing tg, tp;
        for (int p = 0; p < passes; ++p) {
            double w = timed([&] { gSink = gSink + ws.mean(q).q.w; });
            tg.add(w, ctx.lastDeviceTimeNs() * 1e-9);
            tp.add(timed([&] { gSink = gSink + plainMean(); }), 0);
        }
        double gd = bench::median(tg.dev), gw = bench::median(tg.wall), pl = bench::median(tp.wall);
        std::printf("   GPU mean: device %.2f ms, wall %.2f ms, %.1f Mq/s; plain loop %.2f ms: %.2fx (device), %.2fx (wall)\n\n", gd * 1e3,
                    gw * 1e3, double(N) / gd / 1e6, pl * 1e3, pl / gd, pl / gw);
        bench::Json j;
        j.str("case", "mean").num("n", double(N)).num("gpu_device_s", gd).num("gpu_wall_s", gw).num("plain_loop_s", pl)
            .num("speedup_device_vs_loop", pl / gd).num("gpu_vs_cpu_rad", angle(gm.q, cm.q));
        rows.push_back(j);
    }
    bench::writeJson(jsonPath, rows);
    std::printf("device ms: timestamp queries around the dispatches of the call; wall ms: the whole call (copies into\n"
                "mapped memory, host finish included) with a gpu::AlignWorkspace (device memory kept between calls);\n"
                "one-shot: the free function, fresh device memory per call. JSON: %s\n", jsonPath.c_str());
    return ok ? 0 : 1;
}
