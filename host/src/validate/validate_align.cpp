// Validation rows for align / alignGroups / mean / meanGroups: the GPU path against the double CPU
// reference on random problems (noise, weights, scale, a far centroid, ragged groups including
// sizes 0 to 3 and degenerate ones). Rotation errors are in radians divided by the conditioning
// allowance max(1, 0.25 / relative eigenvalue gap) (compare::alignRotation, kAlignRotationTol); a flag that differs
// counts as an infinite error.
#include "validate_align.hpp"
#include "validate_row.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>

#include "quatvk/align.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/tolerances.hpp"

namespace quatvk {
namespace {

using compare::rotationAngle;

double conditioned(const AlignResult& g, const AlignResult& c) {
    if (g.flags != c.flags) return std::numeric_limits<double>::infinity();
    if (c.flags) return 0;
    return compare::alignRotation(g.q, c.q, c.eigenvalues);
}

std::string describe(const AlignResult& g, const AlignResult& c) {
    char b[256];
    std::snprintf(b, sizeof b, "gpu q (%.9g, %.9g, %.9g, %.9g) flags %u, cpu q (%.9g, %.9g, %.9g, %.9g) flags %u",
                  g.q.x, g.q.y, g.q.z, g.q.w, g.flags, c.q.x, c.q.y, c.q.z, c.q.w, c.flags);
    return b;
}

using Row = detail::RowTracker;

/// Points around `centre` (anisotropic spread 1 : 0.6 : 0.3), moved rigidly (and scaled) with noise.
void makePoints(std::mt19937_64& rng, std::size_t n, Vec3d centre, double scale, double noise, std::vector<Vec3>& a,
                std::vector<Vec3>& b, const Quatd& q, Vec3d t) {
    std::normal_distribution<double> g(0, 1);
    for (std::size_t i = 0; i < n; ++i) {
        Vec3 p{float(centre.x + g(rng)), float(centre.y + 0.6 * g(rng)), float(centre.z + 0.3 * g(rng))};
        Quatd qq[1] = {q};
        Vec3d pp[1] = {{p.x, p.y, p.z}}, r[1];
        cpu::rotate<double>(qq, pp, r);
        a.push_back(p);
        b.push_back({float(scale * r[0].x + t.x + noise * g(rng)), float(scale * r[0].y + t.y + noise * g(rng)),
                     float(scale * r[0].z + t.z + noise * g(rng))});
    }
}

Quatd randomUnit(std::mt19937_64& rng) {
    std::normal_distribution<double> g(0, 1);
    double x = g(rng), y = g(rng), z = g(rng), w = g(rng), s = 1 / std::sqrt(x * x + y * y + z * z + w * w);
    return {x * s, y * s, z * s, w * s};
}

}  // namespace

void appendAlignRows(Context& ctx, const ValidationOptions& opt, std::vector<ValidationRow>& rows) {
    std::mt19937_64 rng(opt.seed + 404);
    // One problem: n * 25 points far from the origin, weights, scale; the rmsd of both passes.
    {
        std::vector<Vec3> a, b;
        Quatd q = randomUnit(rng);
        makePoints(rng, std::max<std::size_t>(opt.n * 25, 3), {300, -200, 100}, 1.5, 0.01, a, b, q, {10, 20, 30});
        std::vector<float> w(a.size());
        std::uniform_real_distribution<float> u(0.1f, 3.0f);
        for (auto& x : w) x = u(rng);
        Row rot("align (one problem)", kAlignRotationTol), rms("align rmsd (relative)", kAlignRmsdRelTol);
        std::size_t count = 0;
        for (int variant = 0; variant < 3; ++variant) {
            std::span<const float> wv = variant == 1 ? std::span<const float>(w) : std::span<const float>();
            AlignOptions o{variant == 2, true};
            AlignResult g = gpu::align(ctx, a, b, wv, o), c = cpu::align<float>(a, b, wv, o);
            const char* names[3] = {"unweighted", "weighted", "with scale"};
            rot.add(conditioned(g, c), std::string(names[variant]) + ": " + describe(g, c));
            rms.add(std::fabs(g.rmsd - c.rmsd) / c.rmsd, std::string(names[variant]) + ": gpu rmsd " +
                                                             std::to_string(g.rmsd) + " cpu " + std::to_string(c.rmsd));
            ++count;
        }
        rows.push_back(rot.done(count));
        rows.push_back(rms.done(count));
    }
    // Ragged groups of 0 .. 64 points, each its own motion, some degenerate (collinear, coincident).
    {
        std::vector<Vec3> a, b;
        std::vector<std::uint32_t> off{0};
        std::size_t groups = std::max<std::size_t>(opt.n, 8);
        for (std::size_t gi = 0; gi < groups; ++gi) {
            std::size_t n = gi < 8 ? gi : 3 + rng() % 62;
            Quatd q = randomUnit(rng);
            std::size_t before = a.size();
            makePoints(rng, n, {double(gi % 7), -3.0, 2.0}, 1.0, 0.001, a, b, q, {1, -1, 2});
            if (gi % 50 == 7)  // collinear
                for (std::size_t i = before; i < a.size(); ++i) a[i].y = a[i].z = 0, b[i] = {a[i].x, 1, 1};
            off.push_back(std::uint32_t(a.size()));
        }
        std::vector<AlignResult> g(groups), c(groups);
        gpu::alignGroups(ctx, a, b, off, g);
        cpu::alignGroups<float>(a, b, off, c);
        Row rot("alignGroups (0..64 pts)", kAlignRotationTol);
        for (std::size_t i = 0; i < groups; ++i)
            rot.add(conditioned(g[i], c[i]), "group " + std::to_string(i) + ": " + describe(g[i], c[i]));
        rows.push_back(rot.done(groups));
    }
    // Means: one set of quaternions (random signs) and ragged groups, plus the +-90 degree pair.
    {
        std::normal_distribution<double> g(0, 0.3);
        std::vector<Quat> q;
        std::vector<std::uint32_t> off{0};
        std::size_t groups = std::max<std::size_t>(opt.n / 4, 4);
        for (std::size_t gi = 0; gi < groups; ++gi) {
            Quatd c = randomUnit(rng);
            std::size_t n = gi < 4 ? gi : 1 + rng() % 40;
            for (std::size_t i = 0; i < n; ++i) {
                double x = c.x + g(rng) * 0.2, y = c.y + g(rng) * 0.2, z = c.z + g(rng) * 0.2, w = c.w + g(rng) * 0.2;
                double s = (rng() & 1 ? -1 : 1) / std::sqrt(x * x + y * y + z * z + w * w);
                q.push_back({float(x * s), float(y * s), float(z * s), float(w * s)});
            }
            off.push_back(std::uint32_t(q.size()));
        }
        // One large noisy cluster about the identity (rotation-vector noise 0.5 rad, random signs):
        // 262,144 rows, where one invocation's float32 sums were 4e-4 rad off.
        {
            std::normal_distribution<double> nz(0, 0.5);
            const std::size_t big = std::size_t(1) << 18;
            for (std::size_t i = 0; i < big; ++i) {
                double x = nz(rng), y = nz(rng), z = nz(rng), th = std::sqrt(x * x + y * y + z * z);
                double k = (rng() & 1 ? -1 : 1) * (th < 1e-9 ? 0.5 : std::sin(0.5 * th) / th);
                q.push_back({float(k * x), float(k * y), float(k * z), float((k < 0 ? -1 : 1) * std::cos(0.5 * th))});
            }
            off.push_back(std::uint32_t(q.size()));
            ++groups;
        }
        const float h = float(std::sqrt(0.5));
        q.push_back({0, h, 0, h});
        q.push_back({0, -h, 0, h});
        off.push_back(std::uint32_t(q.size()));
        ++groups;
        std::vector<MeanResult> gm(groups), cm(groups);
        gpu::meanGroups(ctx, q, off, gm);
        cpu::meanGroups<float>(q, off, cm);
        Row mg("meanGroups", kAlignRotationTol), m1("mean (one set)", kAlignRotationTol);
        for (std::size_t i = 0; i < groups; ++i) {
            double e =
                gm[i].flags != cm[i].flags ? std::numeric_limits<double>::infinity() : rotationAngle(gm[i].q, cm[i].q);
            mg.add(e, "group " + std::to_string(i) + ": flags " + std::to_string(gm[i].flags) + " / " +
                          std::to_string(cm[i].flags));
        }
        // The +-90 degree pair must average to the identity.
        mg.add(rotationAngle(gm.back().q, {0, 0, 0, 1}), "the mean of +-90 degrees about y is not the identity");
        rows.push_back(mg.done(groups));
        MeanResult g1 = gpu::mean(ctx, q), c1 = cpu::mean<float>(q);
        m1.add(g1.flags != c1.flags ? std::numeric_limits<double>::infinity() : rotationAngle(g1.q, c1.q),
               "all quaternions");
        rows.push_back(m1.done(q.size()));
    }
}

}  // namespace quatvk
