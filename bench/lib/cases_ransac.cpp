// The RANSAC alignment bench case (align_ransac): n / 10 problems (10^4 at the default group
// count) of 64 points, half of them gross outliers, 256 hypotheses each.
#include <algorithm>
#include <cmath>
#include <memory>

#include "lib/cases.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/ransac.hpp"
#include "quatvk/tolerances.hpp"

namespace quatvk::bench {
namespace {

constexpr std::uint32_t kPoints = 64, kHypotheses = 256;
constexpr double kThreshold = 0.02;

struct RansacData {
    std::vector<Vec3> a, b;
    std::vector<std::uint32_t> off{0};
    std::vector<AlignResult> g, c;
    std::vector<std::uint8_t> gi, ci;
    RansacOptions o;
};

struct Frame {
    float e[3][3];  // rows e1, e2, e3
};

bool frame(const Vec3& p0, const Vec3& p1, const Vec3& p2, Frame& f) {
    const float u[3] = {p1.x - p0.x, p1.y - p0.y, p1.z - p0.z}, v[3] = {p2.x - p0.x, p2.y - p0.y, p2.z - p0.z};
    const float w[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    const float nu = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    const float nv = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    const float nw = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    if (!(nw > float(kRansacCollinear) * nu * nv)) return false;
    for (int k = 0; k < 3; ++k) f.e[0][k] = u[k] / nu, f.e[2][k] = w[k] / nw;
    f.e[1][0] = f.e[2][1] * f.e[0][2] - f.e[2][2] * f.e[0][1];
    f.e[1][1] = f.e[2][2] * f.e[0][0] - f.e[2][0] * f.e[0][2];
    f.e[1][2] = f.e[2][0] * f.e[0][1] - f.e[2][1] * f.e[0][0];
    return true;
}

/// The plain one-thread baseline: the same hypotheses (the same sample hash), triad fits and
/// inlier counts as the GPU dispatch, in float, keeping the best count per problem (no refinement).
std::uint64_t plainScores(const RansacData& d) {
    std::uint64_t total = 0;
    const float t2 = float(kThreshold * kThreshold);
    for (std::size_t g = 0; g + 1 < d.off.size(); ++g) {
        const Vec3* a = d.a.data() + d.off[g];
        const Vec3* b = d.b.data() + d.off[g];
        const std::uint32_t n = d.off[g + 1] - d.off[g];
        std::uint32_t best = 0;
        for (std::uint32_t h = 0; h < kHypotheses; ++h) {
            std::uint32_t i[3];
            ransacSample(d.o.seed, std::uint32_t(g), h, n, i);
            Frame fa, fb;
            if (!frame(a[i[0]], a[i[1]], a[i[2]], fa) || !frame(b[i[0]], b[i[1]], b[i[2]], fb)) continue;
            float R[3][3], ca[3], cb[3];
            for (int r = 0; r < 3; ++r)
                for (int c = 0; c < 3; ++c)
                    R[r][c] = fb.e[0][r] * fa.e[0][c] + fb.e[1][r] * fa.e[1][c] + fb.e[2][r] * fa.e[2][c];
            ca[0] = (a[i[0]].x + a[i[1]].x + a[i[2]].x) / 3, cb[0] = (b[i[0]].x + b[i[1]].x + b[i[2]].x) / 3;
            ca[1] = (a[i[0]].y + a[i[1]].y + a[i[2]].y) / 3, cb[1] = (b[i[0]].y + b[i[1]].y + b[i[2]].y) / 3;
            ca[2] = (a[i[0]].z + a[i[1]].z + a[i[2]].z) / 3, cb[2] = (b[i[0]].z + b[i[1]].z + b[i[2]].z) / 3;
            std::uint32_t count = 0;
            for (std::uint32_t k = 0; k < n; ++k) {
                const float x[3] = {a[k].x - ca[0], a[k].y - ca[1], a[k].z - ca[2]};
                const float y[3] = {b[k].x - cb[0], b[k].y - cb[1], b[k].z - cb[2]};
                float r2 = 0;
                for (int r = 0; r < 3; ++r) {
                    const float e = y[r] - (R[r][0] * x[0] + R[r][1] * x[1] + R[r][2] * x[2]);
                    r2 += e * e;
                }
                count += r2 <= t2;
            }
            best = std::max(best, count);
        }
        total += best;
    }
    return total;
}

}  // namespace

bool ransacCase(const std::string& op, Context& ctx, std::size_t n, Case& out) {
    if (op != "align_ransac") return false;
    const std::size_t problems = std::max<std::size_t>(1, n / 10);
    auto d = std::make_shared<RansacData>();
    RansacData* p = d.get();
    p->o.threshold = kThreshold;
    p->o.hypotheses = kHypotheses;
    Rng r{31};
    for (std::size_t g = 0; g < problems; ++g) {
        const Quatd q = unitd(r);
        Mat3d R;
        cpu::toMatrix<double>(std::span<const Quatd>(&q, 1), std::span<Mat3d>(&R, 1));
        const double t[3] = {3 * r.s(), 3 * r.s(), 3 * r.s()};
        for (std::uint32_t i = 0; i < kPoints; ++i) {
            const Vec3 a{float(r.s()), float(r.s()), float(r.s())};
            double v[3];
            for (int k = 0; k < 3; ++k)
                v[k] = (i % 2) ? t[k] + 2 * r.s()  // an outlier
                               : R(k, 0) * a.x + R(k, 1) * a.y + R(k, 2) * a.z + t[k] + 0.002 * r.s();
            p->a.push_back(a);
            p->b.push_back({float(v[0]), float(v[1]), float(v[2])});
        }
        p->off.push_back(std::uint32_t(p->a.size()));
    }
    p->g.resize(problems), p->c.resize(problems);
    p->gi.resize(p->a.size()), p->ci.resize(p->a.size());
    Case c;
    c.keep = d;
    c.items = double(problems);
    c.bytes = 24.0 * double(p->a.size());
    c.gpu = [p, &ctx] { gpu::alignRansac(ctx, p->a, p->b, p->off, p->g, p->gi, p->o); };
    c.check = [p, &ctx] {
        gpu::alignRansac(ctx, p->a, p->b, p->off, p->g, p->gi, p->o);
        cpu::alignRansac<float>(p->a, p->b, p->off, p->c, p->ci, p->o);
        CheckResult w{0, kAlignRotationTol,
                      "rotation vs the CPU reference where the inlier sets agree (rad per unit of conditioning)"};
        std::size_t same = 0;
        for (std::size_t g = 0; g + 1 < p->off.size(); ++g) {
            const auto b = p->off[g], e = p->off[g + 1];
            if (!std::equal(p->gi.begin() + b, p->gi.begin() + e, p->ci.begin() + b)) continue;
            ++same;
            if (p->g[g].flags != p->c[g].flags) w.worst = INFINITY;
            else if (!p->c[g].flags)
                w.worst = std::max(w.worst, compare::alignRotation(p->g[g].q, p->c[g].q, p->c[g].eigenvalues));
        }
        if (20 * same < 19 * p->g.size()) w.worst = INFINITY;  // the sets agree for at least 95 %
        return w;
    };
    c.baselines.push_back({"cpu_ref", [p] { cpu::alignRansac<float>(p->a, p->b, p->off, p->c, p->ci, p->o); }});
    c.baselines.push_back({"plain_loop", [p] { gSink = gSink + double(plainScores(*p)); }});
    out = std::move(c);
    return true;
}

}  // namespace quatvk::bench
