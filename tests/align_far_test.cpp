// Horn's method and the mean where float32 sums lose the digits that matter: small clusters far
// from the origin and weights of very different sizes. The GPU path (single and grouped) against
// the double CPU reference, an independent Eigen::umeyama (unweighted) and the true motion.
#include <catch2/catch.hpp>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "quatvk/align.hpp"
#include "quatvk/cpu.hpp"
#include "support.hpp"

using namespace quatvk;
using quatvk_test::rotationDistance;

namespace {

Vec3d rot(const Quatd& q, const Vec3d& p) {
    Quatd qq[1] = {q};
    Vec3d pp[1] = {p}, out[1];
    cpu::rotate<double>(qq, pp, out);
    return out[0];
}

/// Groups of 4..6 points (uniform in a box of `size` per side, a well-conditioned shape) around
/// `centre` plus a random offset of up to `size`, each moved by its own random rotation and a
/// translation of the order of `centre`; b from the float a in double, then rounded.
struct Groups {
    std::vector<Vec3> a, b;
    std::vector<float> w;
    std::vector<std::uint32_t> offsets{0};
    std::vector<Quatd> q;
};

Groups makeGroups(std::size_t G, double size, double centre, unsigned seed, std::size_t minN = 4,
                  std::size_t maxN = 6) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-0.5, 0.5);
    std::uniform_int_distribution<std::size_t> ni(minN, maxN);
    std::vector<Quatd> qs = quatvk_test::randomQuatsd(G, seed + 17);
    Groups out;
    for (std::size_t g = 0; g < G; ++g) {
        const std::size_t n = ni(rng);
        const Vec3d c{centre * (1 + 0.1 * u(rng)), -centre * (1 + 0.1 * u(rng)), 0.5 * centre * (1 + 0.1 * u(rng))};
        const Vec3d t{0.3 * centre * u(rng), 0.3 * centre * u(rng), 0.3 * centre * u(rng)};
        // Rotate about the cluster so that the target cluster is as far from the origin.
        const Vec3d rc = rot(qs[g], c);
        for (std::size_t i = 0; i < n; ++i) {
            const Vec3 af{float(c.x + size * u(rng)), float(c.y + size * u(rng)), float(c.z + size * u(rng))};
            const Vec3d r = rot(qs[g], {af.x, af.y, af.z});
            out.a.push_back(af);
            out.b.push_back(
                {float(r.x - rc.x + c.x + t.x), float(r.y - rc.y + c.y + t.y), float(r.z - rc.z + c.z + t.z)});
        }
        out.offsets.push_back(out.offsets.back() + std::uint32_t(n));
        out.q.push_back(qs[g]);
    }
    return out;
}

std::span<const Vec3> slice(const std::vector<Vec3>& v, std::size_t b, std::size_t e) { return {v.data() + b, e - b}; }
std::span<const float> sliceW(const std::vector<float>& v, std::size_t b, std::size_t e) {
    return v.empty() ? std::span<const float>{} : std::span<const float>{v.data() + b, e - b};
}

/// Eigen's Umeyama (no weights): the rotation as a quaternion.
Quatd umeyamaQ(std::span<const Vec3> a, std::span<const Vec3> b) {
    Eigen::Matrix3Xd A(3, a.size()), B(3, a.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        A.col(Eigen::Index(i)) << a[i].x, a[i].y, a[i].z;
        B.col(Eigen::Index(i)) << b[i].x, b[i].y, b[i].z;
    }
    Eigen::Matrix4d T = Eigen::umeyama(A, B, false);
    Eigen::Quaterniond q(Eigen::Matrix3d(T.block<3, 3>(0, 0)));
    return {q.x(), q.y(), q.z(), q.w()};
}

/// The largest rotation error of the GPU against the CPU reference (and the reference's own
/// distance to Eigen's Umeyama, unweighted), single calls and one grouped call.
struct Errors {
    double single = 0, grouped = 0, eigen = 0, translation = 0;
    std::uint32_t flags = 0;
};

Errors measure(const Groups& p, bool checkEigen) {
    auto& ctx = quatvk_test::gpu();
    const std::size_t G = p.offsets.size() - 1;
    std::vector<AlignResult> grouped(G);
    gpu::alignGroups(ctx, p.a, p.b, p.offsets, grouped, p.w, {false, true});
    Errors e;
    for (std::size_t g = 0; g < G; ++g) {
        const std::size_t b = p.offsets[g], end = p.offsets[g + 1];
        const AlignResult c =
            cpu::align<float>(slice(p.a, b, end), slice(p.b, b, end), sliceW(p.w, b, end), {false, true});
        const AlignResult s =
            gpu::align(ctx, slice(p.a, b, end), slice(p.b, b, end), sliceW(p.w, b, end), {false, true});
        e.single = std::max(e.single, rotationDistance(s.q, c.q));
        e.grouped = std::max(e.grouped, rotationDistance(grouped[g].q, c.q));
        for (const AlignResult* r : {&s, static_cast<const AlignResult*>(&grouped[g])}) {
            e.flags |= r->flags | c.flags;
            const double dt = std::hypot(r->translation.x - c.translation.x, r->translation.y - c.translation.y,
                                         r->translation.z - c.translation.z);
            e.translation = std::max(e.translation, dt);
        }
        if (checkEigen)
            e.eigen = std::max(e.eigen, rotationDistance(umeyamaQ(slice(p.a, b, end), slice(p.b, b, end)), c.q));
    }
    return e;
}

}  // namespace

TEST_CASE("align gpu: 2 cm clusters at 0 to 1000 m within 2e-6 rad of the double reference, single and grouped",
          "[gpu][align]") {
    for (double centre : {0.0, 1.0, 10.0, 40.0, 100.0, 1000.0}) {
        const Groups p = makeGroups(300, 0.02, centre, unsigned(centre) + 3);
        const Errors e = measure(p, true);
        INFO("centre " << centre << " m: single " << e.single << " grouped " << e.grouped << " rad, Eigen vs reference "
                       << e.eigen << ", translation " << e.translation << " m");
        WARN("centre " << centre << " m: single " << e.single << " grouped " << e.grouped);
        CHECK(e.flags == 0);
        CHECK(e.single <= kAlignRotationTol);
        CHECK(e.grouped <= kAlignRotationTol);
        // The reference itself agrees with an independent double implementation.
        CHECK(e.eigen <= 1e-9);
        // Translations: the rotation's error times the distance, plus the float inputs' rounding.
        CHECK(e.translation <= kAlignRotationTol * (0.02 + 2 * centre) + 1e-7 * centre + 1e-9);
    }
}

namespace {

/// n exact points (b = R a + t from the float a, rounded) of a well-conditioned cloud of `size`
/// around `centre`, weights 1 except `heavy` (at index `at`); or, with heavy == 0, weights spread
/// log-uniformly over [1e-6, 1e6].
struct Weighted {
    std::vector<Vec3> a, b;
    std::vector<float> w;
    Quatd q;
};

Weighted makeWeighted(std::size_t n, double size, double centre, double heavy, std::size_t at, unsigned seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0, 1);
    std::uniform_real_distribution<double> e(-6, 6);
    Weighted p;
    p.q = quatvk_test::randomQuatsd(1, seed + 5)[0];
    const Vec3d t{0.3 * centre + 1, -0.2 * centre, 2};
    for (std::size_t i = 0; i < n; ++i) {
        const Vec3 af{float(centre + size * g(rng)), float(-centre + 0.7 * size * g(rng)),
                      float(0.5 * centre + 0.4 * size * g(rng))};
        const Vec3d r = rot(p.q, {af.x, af.y, af.z});
        p.a.push_back(af);
        p.b.push_back({float(r.x + t.x), float(r.y + t.y), float(r.z + t.z)});
        p.w.push_back(heavy > 0 ? (i == at ? float(heavy) : 1.0f) : float(std::pow(10.0, e(rng))));
    }
    return p;
}

}  // namespace

TEST_CASE("align gpu: one dominant weight (1e6, 1e10) or weights from 1e-6 to 1e6 keep 2e-6 rad, single and grouped",
          "[gpu][align]") {
    auto& ctx = quatvk_test::gpu();
    for (double centre : {0.0, 100.0}) {
        for (double heavy : {0.0, 1e6, 1e10}) {
            for (std::size_t at : {std::size_t(0), std::size_t(617)}) {
                const double size = centre > 0 ? 0.5 : 1.0;
                const Weighted p = makeWeighted(1000, size, centre, heavy, at,
                                                unsigned(heavy > 0 ? std::log10(heavy) : 0) + unsigned(at));
                const AlignResult c = cpu::align<float>(p.a, p.b, p.w);
                const AlignResult g = gpu::align(ctx, p.a, p.b, p.w);
                // The same problem in groups of 1000 (the dominant point in one of them) and of 40.
                std::vector<Vec3> ga, gb;
                std::vector<float> gw;
                std::vector<std::uint32_t> off{0};
                for (int k = 0; k < 3; ++k) {
                    ga.insert(ga.end(), p.a.begin(), p.a.end());
                    gb.insert(gb.end(), p.b.begin(), p.b.end());
                    gw.insert(gw.end(), p.w.begin(), p.w.end());
                    off.push_back(std::uint32_t(ga.size()));
                }
                std::vector<AlignResult> grouped(3);
                gpu::alignGroups(ctx, ga, gb, off, grouped, gw);
                std::vector<std::uint32_t> off40;
                for (std::uint32_t i = 0; i <= 1000; i += 40) off40.push_back(i);
                std::vector<AlignResult> small(off40.size() - 1);
                gpu::alignGroups(ctx, p.a, p.b, off40, small, p.w);
                INFO("centre " << centre << " heavy " << heavy << " at " << at << ": single "
                               << rotationDistance(g.q, c.q) << " grouped " << rotationDistance(grouped[1].q, c.q)
                               << " rad; reference to truth " << rotationDistance(c.q, p.q));
                CHECK(c.flags == 0);
                // The CPU reference itself, up to the float inputs' rounding (ulp(centre) / size).
                CHECK(rotationDistance(c.q, p.q) <= 1e-6 + 4 * centre * 0x1p-23 / size);
                CHECK(g.flags == 0);
                CHECK(rotationDistance(g.q, c.q) <= kAlignRotationTol);
                CHECK(std::fabs(g.rmsd - c.rmsd) <= 1e-5 * size + 1e-4 * c.rmsd);
                CHECK(g.weight == Approx(c.weight).epsilon(1e-6));
                for (const AlignResult& r : grouped) {
                    CHECK(r.flags == 0);
                    CHECK(rotationDistance(r.q, c.q) <= kAlignRotationTol);
                    CHECK(std::fabs(r.rmsd - c.rmsd) <= 1e-5 * size + 1e-4 * c.rmsd);
                }
                for (std::size_t k = 0; k + 1 < off40.size(); ++k) {
                    const AlignResult ck =
                        cpu::align<float>(slice(p.a, off40[k], off40[k + 1]), slice(p.b, off40[k], off40[k + 1]),
                                          sliceW(p.w, off40[k], off40[k + 1]));
                    const double relgap = (ck.eigenvalues[0] - ck.eigenvalues[1]) / ck.eigenvalues[0];
                    INFO("group " << k << " relgap " << relgap);
                    CHECK(small[k].flags == ck.flags);
                    CHECK(rotationDistance(small[k].q, ck.q) <= kAlignRotationTol * std::max(1.0, 0.25 / relgap));
                }
            }
        }
    }
}

TEST_CASE("align cpu: one dominant weight and weights from 1e-6 to 1e6 give the true rotation", "[cpu][align]") {
    for (double heavy : {0.0, 1e6, 1e10}) {
        for (double centre : {0.0, 100.0}) {
            const Weighted p = makeWeighted(1000, 1.0, centre, heavy, 3, 11);
            const AlignResult c = cpu::align<float>(p.a, p.b, p.w);
            CHECK(c.flags == 0);
            CHECK(rotationDistance(c.q, p.q) <= 1e-6 + 4 * centre * 0x1p-23);  // the float inputs' rounding
        }
    }
}

TEST_CASE("mean gpu: tight clusters, dominant weights and weights from 1e-6 to 1e6 within 2e-6 rad of the reference",
          "[gpu][align]") {
    auto& ctx = quatvk_test::gpu();
    std::mt19937_64 rng(5);
    std::normal_distribution<double> n01(0, 1);
    std::uniform_real_distribution<double> e(-6, 6);
    for (double spread : {1e-4, 1e-2, 0.3}) {
        for (double heavy : {0.0, 1e6, 1e10}) {
            const Quatd q0 = quatvk_test::randomQuatsd(1, unsigned(spread * 1e4) + 3)[0];
            std::vector<Quat> q;
            std::vector<float> w;
            std::vector<std::uint32_t> off{0};
            for (std::size_t i = 0; i < 1200; ++i) {
                Vec3d v[1] = {{spread * n01(rng), spread * n01(rng), spread * n01(rng)}};
                Quatd d[1], x[1] = {q0}, o[1];
                cpu::fromRotvec<double>(v, d);
                cpu::multiply<double>(x, d, o);
                const double sgn = i % 3 == 0 ? -1 : 1;
                q.push_back({float(sgn * o[0].x), float(sgn * o[0].y), float(sgn * o[0].z), float(sgn * o[0].w)});
                w.push_back(heavy > 0 ? (i == 77 ? float(heavy) : 1.0f) : float(std::pow(10.0, e(rng))));
                if ((i + 1) % 100 == 0) off.push_back(std::uint32_t(i + 1));
            }
            const MeanResult c = cpu::mean<float>(q, w);
            const MeanResult g = gpu::mean(ctx, q, w);
            INFO("spread " << spread << " heavy " << heavy << ": " << rotationDistance(g.q, c.q));
            CHECK(g.flags == c.flags);
            CHECK(rotationDistance(g.q, c.q) <= kAlignRotationTol);
            std::vector<MeanResult> gg(off.size() - 1), cg(off.size() - 1);
            gpu::meanGroups(ctx, q, off, gg, w);
            cpu::meanGroups<float>(q, off, cg, w);
            for (std::size_t k = 0; k < gg.size(); ++k) {
                INFO("group " << k << ": " << rotationDistance(gg[k].q, cg[k].q));
                CHECK(gg[k].flags == cg[k].flags);
                CHECK(rotationDistance(gg[k].q, cg[k].q) <= kAlignRotationTol);
            }
        }
    }
}
