// The alignment and rotation-mean bench cases (one set, groups, ragged groups).
#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>
#include <random>

#include <Eigen/Geometry>
#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "lib/cases.hpp"
#include "quatvk/align.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/slerp.hpp"
#include "quatvk/tolerances.hpp"

namespace quatvk::bench {
namespace {

// ---- align data ---------------------------------------------------------------------------------
struct AlignData {
    std::vector<Vec3> a, b;
    std::vector<std::uint32_t> off;
    std::vector<AlignResult> g, c;
    std::vector<Eigen::Matrix4d> eig;
};
/// n points, anisotropic cloud, moved by a random rotation and translation, with noise.
void makePoints(AlignData& d, std::size_t n, std::uint64_t seed, double noise) {
    Rng r{seed};
    Quatd q = unitd(r);
    Mat3d R;
    cpu::toMatrix<double>(std::span<const Quatd>(&q, 1), std::span<Mat3d>(&R, 1));
    d.a.resize(n);
    d.b.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
        Vec3 a{float(5 + 2 * r.s()), float(-3 + 1.4 * r.s()), float(2 + 0.8 * r.s())};
        double v[3];
        for (int k = 0; k < 3; ++k) v[k] = R(k, 0) * a.x + R(k, 1) * a.y + R(k, 2) * a.z;
        d.a[i] = a;
        d.b[i] = {float(v[0] + 0.5 + noise * r.s()), float(v[1] + 1 + noise * r.s()), float(v[2] - 2 + noise * r.s())};
    }
}

struct Sums {
    double w, sa[3], sb[3], sab[9], saa, sbb;
};
/// The plain one-thread baseline of a reduction: the same sums as the GPU pass, in double.
Sums plainSums(const Vec3* a, const Vec3* b, std::size_t n) {
    Sums s{};
    for (std::size_t i = 0; i < n; ++i) {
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
double plainMeanSums(const Quat* q, std::size_t n) {
    double m[10] = {};
    for (std::size_t i = 0; i < n; ++i) {
        const double v[4] = {q[i].x, q[i].y, q[i].z, q[i].w};
        const double inv = 1 / (v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
        int k = 0;
        for (int a = 0; a < 4; ++a)
            for (int b = a; b < 4; ++b) m[k++] += v[a] * v[b] * inv;
    }
    return m[0] + m[9];
}
/// Quaternions clustered around one rotation (random signs), for the means.
std::vector<Quat> clustered(std::size_t n, std::uint64_t seed) {
    Rng r{seed};
    Quatd c = unitd(r);
    std::vector<Quat> q(n);
    for (auto& e : q) {
        Quatd d{c.x + 0.2 * r.s(), c.y + 0.2 * r.s(), c.z + 0.2 * r.s(), c.w + 0.2 * r.s()};
        double k = ((r.next() & 1) ? -1 : 1) / std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z + d.w * d.w);
        e = {float(d.x * k), float(d.y * k), float(d.z * k), float(d.w * k)};
    }
    return q;
}

const AlignOptions kSumsOnly{false, false};  // rmsd from the sums: one pass over the data (bench_align's headline row)

std::optional<Case> build(const std::string& op, Context& ctx, std::size_t n) {
    const double bpi = bytesPerItem(op);
    if (op == "align") {
        struct Dt : AlignData {
            std::unique_ptr<gpu::AlignWorkspace> ws;
        };
        auto d = std::make_shared<Dt>();
        Dt* p = d.get();
        makePoints(*d, n, 21, 0.01);
        d->ws = std::make_unique<gpu::AlignWorkspace>(ctx);
        Case c;
        c.keep = d;
        c.items = double(n);
        c.bytes = bpi * double(n);
        c.gpu = [p] { gSink = gSink + p->ws->align(p->a, p->b, {}, kSumsOnly).q.w; };
        c.gpuE2e = [p, &ctx] { gSink = gSink + gpu::align(ctx, p->a, p->b, {}, kSumsOnly).q.w; };
        c.check = [p, &ctx] {
            AlignResult c0 = cpu::align<float>(p->a, p->b, {}, kSumsOnly);
            CheckResult w{0, kAlignRotationTol, "rotation angle vs the CPU reference (rad)"};
            for (const AlignResult& g :
                 {p->ws->align(p->a, p->b, {}, kSumsOnly), gpu::align(ctx, p->a, p->b, {}, kSumsOnly)}) {
                if (g.flags != c0.flags) w.worst = INFINITY;  // the same verdict on the problem
                else if (c0.flags == 0) w.worst = std::max(w.worst, angle(g.q, c0.q));
            }
            return w;
        };
        c.baselines.push_back({"cpu_ref", [p] { gSink = gSink + cpu::align<float>(p->a, p->b, {}, kSumsOnly).q.w; }});
        c.baselines.push_back(
            {"plain_loop", [p] { gSink = gSink + plainSums(p->a.data(), p->b.data(), p->a.size()).sab[1]; }});
        return c;
    }
    if (op == "align_groups" || op == "align_groups_ragged") {
        struct Dt : AlignData {
            std::unique_ptr<gpu::AlignWorkspace> ws;
            std::vector<std::uint32_t> sizes;
        };
        auto d = std::make_shared<Dt>();
        Dt* p = d.get();
        Rng r{22};
        d->off = {0};
        for (std::size_t k = 0; k < n; ++k) {
            std::uint32_t s = op == "align_groups" ? 16u : std::uint32_t(3 + r.next() % 998);
            d->sizes.push_back(s);
            d->off.push_back(d->off.back() + s);
        }
        makePoints(*d, d->off.back(), 23, 0.001);
        d->g.resize(n), d->c.resize(n), d->eig.resize(n);
        d->ws = std::make_unique<gpu::AlignWorkspace>(ctx);
        Case c;
        c.keep = d;
        c.items = double(n);
        c.bytes = 24.0 * double(d->off.back());
        c.gpu = [p] { p->ws->alignGroups(p->a, p->b, p->off, p->g, {}, kSumsOnly); };
        c.gpuE2e = [p, &ctx] { gpu::alignGroups(ctx, p->a, p->b, p->off, p->g, {}, kSumsOnly); };
        c.check = [p, g = c.gpu, g2 = c.gpuE2e] {
            cpu::alignGroups<float>(p->a, p->b, p->off, p->c, {}, kSumsOnly);
            CheckResult w{0, kAlignRotationTol,
                          "rotation angle vs the CPU reference, groups with eigenvalue gap >= 1/4 (rad)"};
            for (auto* f : {&g, &g2}) {
                (*f)();
                for (std::size_t k = 0; k < p->c.size(); ++k) {
                    const AlignResult& cr = p->c[k];
                    if (cr.flags || (cr.eigenvalues[0] - cr.eigenvalues[1]) < 0.25 * cr.eigenvalues[0]) continue;
                    double e = angle(p->g[k].q, cr.q);
                    if (std::isnan(e) || e > w.worst) w.worst = std::isnan(e) ? INFINITY : e;
                }
            }
            return w;
        };
        c.baselines.push_back({"cpu_ref", [p] { cpu::alignGroups<float>(p->a, p->b, p->off, p->c, {}, kSumsOnly); }});
        c.baselines.push_back({"eigen", [p] {
                                   for (std::size_t k = 0; k < p->sizes.size(); ++k) {
                                       const auto cols = Eigen::Index(p->sizes[k]);
                                       Eigen::Map<const Eigen::Matrix<float, 3, Eigen::Dynamic>> A(&p->a[p->off[k]].x,
                                                                                                   3, cols),
                                           B(&p->b[p->off[k]].x, 3, cols);
                                       p->eig[k] = Eigen::umeyama(A.cast<double>(), B.cast<double>(), false);
                                   }
                               }});
        return c;
    }
    if (op == "mean" || op == "mean_groups") {
        const bool groups = op == "mean_groups";
        struct Dt {
            std::vector<Quat> q;
            std::vector<std::uint32_t> off;
            std::vector<MeanResult> g, c;
            std::unique_ptr<gpu::AlignWorkspace> ws;
        };
        auto d = std::make_shared<Dt>();
        Dt* p = d.get();
        d->q = clustered(groups ? 16 * n : n, 24);
        if (groups) {
            for (std::size_t k = 0; k <= n; ++k) d->off.push_back(std::uint32_t(16 * k));
            d->g.resize(n), d->c.resize(n);
        }
        d->ws = std::make_unique<gpu::AlignWorkspace>(ctx);
        Case c;
        c.keep = d;
        c.items = double(n);
        c.bytes = bpi * double(n);
        auto okGap = [](const MeanResult& m) {
            return m.flags == 0 && (m.eigenvalues[0] - m.eigenvalues[1]) >= 0.25 * m.eigenvalues[0];
        };
        if (!groups) {
            c.gpu = [p] { gSink = gSink + p->ws->mean(p->q).q.w; };
            c.gpuE2e = [p, &ctx] { gSink = gSink + gpu::mean(ctx, p->q).q.w; };
            c.check = [p, &ctx, okGap] {
                MeanResult cr = cpu::mean<float>(p->q);
                CheckResult w{0, kAlignRotationTol, "mean rotation angle vs the CPU reference (rad)"};
                for (const MeanResult& g : {p->ws->mean(p->q), gpu::mean(ctx, p->q)})
                    if (okGap(cr))
                        w.worst = std::max(w.worst, std::isnan(angle(g.q, cr.q)) ? INFINITY : angle(g.q, cr.q));
                return w;
            };
            c.baselines.push_back({"cpu_ref", [p] { gSink = gSink + cpu::mean<float>(p->q).q.w; }});
            c.baselines.push_back({"plain_loop", [p] { gSink = gSink + plainMeanSums(p->q.data(), p->q.size()); }});
        } else {
            c.gpu = [p] { p->ws->meanGroups(p->q, p->off, p->g); };
            c.gpuE2e = [p, &ctx] { gpu::meanGroups(ctx, p->q, p->off, p->g); };
            c.check = [p, okGap, g = c.gpu, g2 = c.gpuE2e] {
                cpu::meanGroups<float>(p->q, p->off, p->c);
                CheckResult w{0, kAlignRotationTol, "group mean rotation angles vs the CPU reference (rad)"};
                for (auto* f : {&g, &g2}) {
                    (*f)();
                    for (std::size_t k = 0; k < p->c.size(); ++k)
                        if (okGap(p->c[k])) {
                            double e = angle(p->g[k].q, p->c[k].q);
                            if (std::isnan(e) || e > w.worst) w.worst = std::isnan(e) ? INFINITY : e;
                        }
                }
                return w;
            };
            c.baselines.push_back({"cpu_ref", [p] { cpu::meanGroups<float>(p->q, p->off, p->c); }});
            c.baselines.push_back({"plain_loop", [p] {  // the per-group sums only (no eigen solve)
                                       for (std::size_t k = 0; k + 1 < p->off.size(); ++k)
                                           gSink = gSink +
                                                   plainMeanSums(p->q.data() + p->off[k], p->off[k + 1] - p->off[k]);
                                   }});
        }
        return c;
    }
    return std::nullopt;
}

}  // namespace

const std::vector<std::string>& alignOps() {
    static const std::vector<std::string> ops = {"align", "align_groups", "align_groups_ragged", "mean", "mean_groups"};
    return ops;
}

bool alignCase(const std::string& op, Context& ctx, std::size_t n, Case& out) {
    std::optional<Case> c = build(op, ctx, n);
    if (!c) return false;
    out = std::move(*c);
    return true;
}

}  // namespace quatvk::bench
