// Horn's absolute orientation (quatvk/align.hpp): the CPU reference against Eigen::umeyama and
// known motions, the GPU path against the CPU reference, degenerate cases, chunking, groups.
#include <catch2/catch.hpp>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "quatvk/align.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/errors.hpp"
#include "support.hpp"

using namespace quatvk;
using quatvk_test::rotationDistance;

namespace {

using quatvk_test::sameBits;

struct Problem {
    std::vector<Vec3> a, b;  // float data, as the GPU sees it
    std::vector<float> w;
    Quatd q;
    Vec3d t;
    double s = 1;
};

Vec3d rot(const Quatd& q, const Vec3d& p) {
    Quatd qq[1] = {q};
    Vec3d pp[1] = {p}, out[1];
    cpu::rotate<double>(qq, pp, out);
    return out[0];
}

/// n points around `centre` with standard deviation `spread` per axis (anisotropic by 1 : 0.7 :
/// 0.4 so that the problem is well conditioned), moved by a random rotation, translation
/// `t` and scale s, plus Gaussian noise.
Problem makeProblem(std::size_t n, unsigned seed, double spread = 1, Vec3d centre = {0, 0, 0}, double noise = 0,
                    double scale = 1, bool weighted = false, Vec3d t = {0.5, -2, 3}) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0, 1);
    std::uniform_real_distribution<double> u(0.2, 2.0);
    Problem p;
    p.q = quatvk_test::randomQuatsd(1, seed + 1000)[0];
    p.t = t;
    p.s = scale;
    for (std::size_t i = 0; i < n; ++i) {
        Vec3d a{centre.x + spread * g(rng), centre.y + 0.7 * spread * g(rng), centre.z + 0.4 * spread * g(rng)};
        Vec3 af{float(a.x), float(a.y), float(a.z)};
        Vec3d ad{af.x, af.y, af.z};
        Vec3d r = rot(p.q, ad);
        Vec3d b{scale * r.x + t.x + noise * g(rng), scale * r.y + t.y + noise * g(rng),
                scale * r.z + t.z + noise * g(rng)};
        p.a.push_back(af);
        p.b.push_back({float(b.x), float(b.y), float(b.z)});
        if (weighted) p.w.push_back(float(u(rng)));
    }
    return p;
}

Eigen::Matrix4d umeyama(const Problem& p, bool scale) {
    Eigen::Matrix3Xd A(3, p.a.size()), B(3, p.a.size());
    for (std::size_t i = 0; i < p.a.size(); ++i) {
        A.col(Eigen::Index(i)) << p.a[i].x, p.a[i].y, p.a[i].z;
        B.col(Eigen::Index(i)) << p.b[i].x, p.b[i].y, p.b[i].z;
    }
    return Eigen::umeyama(A, B, scale);
}

double det(const Mat3d& m) {
    return m(0, 0) * (m(1, 1) * m(2, 2) - m(1, 2) * m(2, 1)) - m(0, 1) * (m(1, 0) * m(2, 2) - m(1, 2) * m(2, 0)) +
           m(0, 2) * (m(1, 0) * m(2, 1) - m(1, 1) * m(2, 0));
}

double dist(const Vec3d& a, const Vec3d& b) {
    return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) + (a.z - b.z) * (a.z - b.z));
}
double norm(const Vec3d& a) { return std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z); }

AlignResult cpuAlign(const Problem& p, bool scale = false) { return cpu::align<float>(p.a, p.b, p.w, {scale}); }

/// The result is a proper rotation matching its quaternion, w >= 0.
void requireSoundRotation(const AlignResult& r) {
    double n = std::sqrt(r.q.x * r.q.x + r.q.y * r.q.y + r.q.z * r.q.z + r.q.w * r.q.w);
    REQUIRE(n == Approx(1).margin(1e-12));
    REQUIRE(r.q.w >= 0);
    REQUIRE(det(r.matrix) == Approx(1).margin(1e-12));
}

/// GPU result within the accuracy contract of the CPU reference: 2e-6 rad where the relative
/// eigenvalue gap is at least 1/4 (well conditioned), else the error model 5e-7 / gap.
void requireClose(const AlignResult& g, const AlignResult& c, double spread, double tScale) {
    double relgap = (c.eigenvalues[0] - c.eigenvalues[1]) / c.eigenvalues[0];
    double k = std::max(1.0, 0.25 / relgap);
    INFO("gpu q (" << g.q.x << ", " << g.q.y << ", " << g.q.z << ", " << g.q.w << ") cpu q (" << c.q.x << ", " << c.q.y
                   << ", " << c.q.z << ", " << c.q.w << ") flags " << g.flags << " / " << c.flags);
    CHECK(g.flags == c.flags);
    CHECK(rotationDistance(g.q, c.q) <= 2e-6 * k);
    CHECK(dist(g.translation, c.translation) <= 2e-6 * k * tScale);
    CHECK(g.scale == Approx(c.scale).epsilon(2e-6));
    CHECK(std::fabs(g.rmsd - c.rmsd) <= 1e-5 * spread + 1e-4 * c.rmsd);
    CHECK(g.weight == Approx(c.weight).epsilon(1e-6));
    for (int k = 0; k < 4; ++k) CHECK(g.eigenvalues[k] == Approx(c.eigenvalues[k]).margin(1e-5 * c.eigenvalues[0]));
}

std::vector<std::uint32_t> offsetsOf(const std::vector<std::uint32_t>& sizes) {
    std::vector<std::uint32_t> o{0};
    for (auto s : sizes) o.push_back(o.back() + s);
    return o;
}

}  // namespace

// ---- the CPU reference ---------------------------------------------------------------------------

TEST_CASE("align cpu: matches Eigen::umeyama with and without scale", "[cpu][align]") {
    for (std::size_t n : {3u, 4u, 10u, 100u, 5000u}) {
        for (int scaled = 0; scaled < 2; ++scaled) {
            Problem p = makeProblem(n, unsigned(n * 7 + scaled), 2.0, {3, -1, 5}, 0.05, scaled ? 1.7 : 1.0);
            AlignResult r = cpuAlign(p, scaled);
            Eigen::Matrix4d T = umeyama(p, scaled);
            double c = T.block<3, 3>(0, 0).col(0).norm();
            INFO("n " << n << " scaled " << scaled);
            requireSoundRotation(r);
            CHECK(r.flags == 0);
            double worst = 0;
            for (int i = 0; i < 3; ++i)
                for (int j = 0; j < 3; ++j) worst = std::max(worst, std::fabs(r.matrix(i, j) - T(i, j) / c));
            CHECK(worst < 1e-10);
            CHECK(dist(r.translation, {T(0, 3), T(1, 3), T(2, 3)}) < 1e-9);
            CHECK(r.scale == Approx(scaled ? c : 1.0).epsilon(1e-12));
            // rmsd from the sums equals the residual computed point by point.
            double ss = 0;
            for (std::size_t i = 0; i < n; ++i) {
                Vec3d ra = rot(r.q, {p.a[i].x, p.a[i].y, p.a[i].z});
                Vec3d e{p.b[i].x - (r.scale * ra.x + r.translation.x), p.b[i].y - (r.scale * ra.y + r.translation.y),
                        p.b[i].z - (r.scale * ra.z + r.translation.z)};
                ss += e.x * e.x + e.y * e.y + e.z * e.z;
            }
            CHECK(r.rmsd == Approx(std::sqrt(ss / double(n))).epsilon(1e-9));
            CHECK(r.weight == double(n));
        }
    }
}

TEST_CASE("align cpu: known rotations, exact and with noise", "[cpu][align]") {
    for (unsigned seed = 1; seed <= 20; ++seed) {
        Problem p = makeProblem(50, seed, 1.0, {0, 0, 0}, 0.0);
        AlignResult r = cpuAlign(p);
        CHECK(rotationDistance(r.q, p.q) < 1e-6);  // the float rounding of b only
        CHECK(dist(r.translation, p.t) < 1e-6);
        CHECK(r.rmsd < 1e-6);
        requireSoundRotation(r);
    }
    // Noise sigma 0.01 on 2000 points of spread ~1: rotation error ~ sigma / sqrt(n) ~ 2e-4.
    Problem p = makeProblem(2000, 99, 1.0, {10, 20, 30}, 0.01, 2.5);
    AlignResult r = cpuAlign(p, true);
    CHECK(rotationDistance(r.q, p.q) < 2e-3);
    CHECK(r.scale == Approx(2.5).epsilon(2e-3));
    CHECK(r.rmsd == Approx(0.01 * std::sqrt(3.0)).epsilon(0.1));
    CHECK(r.flags == 0);
}

TEST_CASE("align cpu: a weight of 2 equals a duplicated point", "[cpu][align]") {
    Problem p = makeProblem(40, 5, 1.0, {1, 2, 3}, 0.1, 1.3, true);
    for (auto& w : p.w) w = std::round(w * 2);  // integer weights 0..4
    p.w[0] = 2;
    Problem d;
    for (std::size_t i = 0; i < p.a.size(); ++i)
        for (int k = 0; k < int(p.w[i]); ++k) {
            d.a.push_back(p.a[i]);
            d.b.push_back(p.b[i]);
        }
    for (bool scale : {false, true}) {
        AlignResult rw = cpuAlign(p, scale), rd = cpuAlign(d, scale);
        CHECK(rotationDistance(rw.q, rd.q) < 1e-12);
        CHECK(dist(rw.translation, rd.translation) < 1e-12);
        CHECK(rw.scale == Approx(rd.scale).epsilon(1e-12));
        CHECK(rw.rmsd == Approx(rd.rmsd).epsilon(1e-10));
        CHECK(rw.weight == rd.weight);
    }
}

TEST_CASE("align cpu: reflections are never returned", "[cpu][align]") {
    // Mirror image: the best proper rotation (Eigen's sign-corrected answer), det R = +1.
    Problem p = makeProblem(30, 17, 1.0, {0, 0, 0}, 0.0);
    for (auto& b : p.b) b.x = -b.x;
    AlignResult r = cpuAlign(p, true);
    requireSoundRotation(r);
    Eigen::Matrix4d T = umeyama(p, true);
    double c = T.block<3, 3>(0, 0).col(0).norm();
    CHECK(T.block<3, 3>(0, 0).determinant() > 0);
    double worst = 0;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) worst = std::max(worst, std::fabs(r.matrix(i, j) - T(i, j) / c));
    CHECK(worst < 1e-10);
    CHECK(r.scale == Approx(c).epsilon(1e-10));
    CHECK(r.rmsd > 0.1);  // a mirror image is not a rotation
    // Point inversion of a cube (-I, improper): every 180-degree turn about a cube axis fits
    // equally well, so the answer is not unique: flagged, still a proper rotation.
    Problem cube;
    for (int i = 0; i < 8; ++i) {
        Vec3 v{i & 1 ? 1.f : -1.f, i & 2 ? 1.f : -1.f, i & 4 ? 1.f : -1.f};
        cube.a.push_back(v);
        cube.b.push_back({-v.x, -v.y, -v.z});
    }
    AlignResult rc = cpuAlign(cube);
    requireSoundRotation(rc);
    CHECK((rc.flags & kAlignDegenerate) != 0);
    CHECK(std::fabs(rc.q.w) < 1e-12);  // a half turn
}

TEST_CASE("align cpu: degenerate problems are flagged and still answered", "[cpu][align]") {
    const Quatd rz90{0, 0, std::sqrt(0.5), std::sqrt(0.5)};
    SECTION("no points") {
        AlignResult r = cpu::align<float>({}, {});
        CHECK(r.flags == (kAlignFewPoints | kAlignDegenerate | kAlignBadWeight));
        CHECK(r.q.w == 1);
        CHECK(norm(r.translation) == 0);
    }
    SECTION("one point: identity and the translation between the points") {
        std::vector<Vec3> a{{1, 2, 3}}, b{{4, 4, 4}};
        AlignResult r = cpu::align<float>(a, b);
        CHECK(r.flags == (kAlignFewPoints | kAlignDegenerate));
        CHECK(r.q.w == 1);
        CHECK(dist(r.translation, {3, 2, 1}) < 1e-12);
        CHECK(r.rmsd == 0);
    }
    SECTION("two points, three points of which two coincide: the smallest rotation that fits") {
        std::vector<Vec3> a{{1, 0, 0}, {3, 0, 0}}, b{{0, 1, 0}, {0, 3, 0}};
        AlignResult r = cpu::align<float>(a, b);
        CHECK(r.flags == (kAlignFewPoints | kAlignDegenerate));
        CHECK(rotationDistance(r.q, rz90) < 1e-9);
        CHECK(r.rmsd < 1e-9);
        a.push_back(a[0]);
        b.push_back(b[0]);
        AlignResult r3 = cpu::align<float>(a, b);
        CHECK(r3.flags == (kAlignFewPoints | kAlignDegenerate));
        CHECK(rotationDistance(r3.q, rz90) < 1e-9);
    }
    SECTION("collinear points: degenerate, the smallest rotation that fits, zero residual") {
        std::vector<Vec3> a, b;
        for (int i = 0; i < 10; ++i) {
            a.push_back({float(i) - 3.f, 0, 0});
            b.push_back({5, float(i) - 3.f, -1});
        }
        AlignResult r = cpu::align<float>(a, b);
        CHECK(r.flags == kAlignDegenerate);
        CHECK(rotationDistance(r.q, rz90) < 1e-9);
        CHECK(r.rmsd < 1e-9);
        CHECK(dist(r.translation, {5, 0, -1}) < 1e-9);
    }
    SECTION("coincident points") {
        std::vector<Vec3> a(5, Vec3{0.1f, 0.2f, 0.3f}), b(5, Vec3{1, 1, 1});
        AlignResult r = cpu::align<float>(a, b, {}, {true});
        CHECK(r.flags == (kAlignFewPoints | kAlignDegenerate));
        CHECK(r.q.w == 1);
        CHECK(r.scale == 1);
        CHECK(dist(r.translation, {0.9, 0.8, 0.7}) < 1e-7);
    }
    SECTION("zero and negative total weight") {
        Problem p = makeProblem(10, 3, 1, {0, 0, 0}, 0, 1, true);
        std::vector<float> zero(10, 0.0f);
        AlignResult r0 = cpu::align<float>(p.a, p.b, zero);
        CHECK(r0.flags == (kAlignFewPoints | kAlignDegenerate | kAlignBadWeight));
        std::vector<float> neg(10, -1.0f);
        AlignResult rn = cpu::align<float>(p.a, p.b, neg);
        CHECK((rn.flags & kAlignBadWeight) != 0);
        CHECK(rn.q.w == 1);
    }
    SECTION("NaN in the input") {
        Problem p = makeProblem(10, 3);
        p.b[4].y = std::numeric_limits<float>::quiet_NaN();
        AlignResult r = cpuAlign(p);
        CHECK((r.flags & kAlignNonFinite) != 0);
        CHECK(std::isnan(r.rmsd));
        CHECK(r.q.w == 1);
    }
    SECTION("coplanar points are sound") {
        Problem p = makeProblem(20, 8);
        for (auto& a : p.a) a.z = 0;
        for (std::size_t i = 0; i < p.a.size(); ++i) {
            Vec3d r = rot(p.q, {p.a[i].x, p.a[i].y, 0});
            p.b[i] = {float(r.x), float(r.y), float(r.z)};
        }
        AlignResult r = cpuAlign(p);
        CHECK(r.flags == 0);
        CHECK(rotationDistance(r.q, p.q) < 1e-6);
    }
}

TEST_CASE("align cpu: far centroid (1000x the spread), 10^6 points, noise-free", "[cpu][align]") {
    Problem p = makeProblem(1000000, 21, 1.0, {1000, -700, 400}, 0.0, 1.0, false, {1200, 300, -900});
    AlignResult r = cpuAlign(p);
    CHECK(rotationDistance(r.q, p.q) < 1e-6);
    CHECK(dist(r.translation, p.t) < 1e-5 * norm(p.t));
}

TEST_CASE("align cpu: groups equal one call per group, bad offsets are rejected", "[cpu][align]") {
    Problem p = makeProblem(200, 4, 1, {1, 1, 1}, 0.01, 1, true);
    std::vector<std::uint32_t> off = offsetsOf({0, 1, 2, 3, 50, 144});
    std::vector<AlignResult> out(6);
    cpu::alignGroups<float>(p.a, p.b, off, out, p.w, {true});
    for (std::size_t g = 0; g < 6; ++g) {
        std::size_t b = off[g], n = off[g + 1] - b;
        AlignResult one = cpu::align<float>(std::span(p.a).subspan(b, n), std::span(p.b).subspan(b, n),
                                            std::span<const float>(p.w).subspan(b, n), {true});
        CHECK(sameBits(out[g], one));
    }
    CHECK_THROWS_AS(cpu::alignGroups<float>(p.a, p.b, offsetsOf({100, 99}), std::span(out).first(2)), InvalidArgument);
    std::vector<std::uint32_t> dec{0, 120, 100, 200};
    CHECK_THROWS_AS(cpu::alignGroups<float>(p.a, p.b, dec, std::span(out).first(3)), InvalidArgument);
    CHECK_THROWS_AS(cpu::alignGroups<float>(p.a, p.b, off, std::span(out).first(5)), InvalidArgument);
    CHECK_THROWS_AS(cpu::align<float>(p.a, std::span(p.b).first(10)), InvalidArgument);
    CHECK_THROWS_AS(cpu::align<float>(p.a, p.b, std::span<const float>(p.w).first(3)), InvalidArgument);
}

// ---- the GPU path --------------------------------------------------------------------------------

TEST_CASE("align gpu: matches the CPU reference (sizes, weights, scale)", "[gpu][align]") {
    auto& ctx = quatvk_test::gpu();
    for (std::size_t n : {3u, 5u, 7u, 64u, 1023u, 1025u, 4099u, 70001u}) {
        for (int variant = 0; variant < 3; ++variant) {
            bool weighted = variant == 1, scaled = variant == 2;
            Problem p = makeProblem(n, unsigned(n + variant), 3.0, {-20, 5, 12}, 0.02, scaled ? 0.8 : 1.0, weighted);
            INFO("n " << n << " variant " << variant);
            AlignResult g = gpu::align(ctx, p.a, p.b, p.w, {scaled});
            AlignResult c = cpuAlign(p, scaled);
            requireSoundRotation(g);
            requireClose(g, c, 3.0, 30.0);
        }
    }
}

TEST_CASE("align gpu: far centroid (1000x the spread), 10^6 points: rotation 1e-5 rad, translation 1e-5 relative",
          "[gpu][align]") {
    auto& ctx = quatvk_test::gpu();
    Problem p = makeProblem(1000000, 21, 1.0, {1000, -700, 400}, 0.0, 1.0, false, {1200, 300, -900});
    AlignResult r = gpu::align(ctx, p.a, p.b);
    INFO("rotation error " << rotationDistance(r.q, p.q) << " translation error " << dist(r.translation, p.t));
    CHECK(r.flags == 0);
    CHECK(rotationDistance(r.q, p.q) < 1e-5);
    CHECK(dist(r.translation, p.t) < 1e-5 * norm(p.t));
    AlignResult c = cpuAlign(p);
    CHECK(rotationDistance(r.q, c.q) < 2e-6);
}

TEST_CASE("align gpu: chunk and batch boundaries (small bindings), staging, determinism", "[gpu][align]") {
    // 4 KiB bindings: 340 points per dispatch; 64 KiB batches: a few thousand points per submit
    Context small = quatvk_test::makeContext(quatvk_test::contextOptions("small"));
    Context staged = quatvk_test::makeContext(quatvk_test::contextOptions("staged"));
    auto& ctx = quatvk_test::gpu();
    for (std::size_t n : {339u, 340u, 341u, 681u, 2039u, 2040u, 2041u, 9001u}) {
        for (int weighted = 0; weighted < 2; ++weighted) {
            Problem p = makeProblem(n, unsigned(3 * n + weighted), 1.0, {4, 4, -4}, 0.01, 1.0, weighted);
            INFO("n " << n << " weighted " << weighted);
            AlignResult c = cpuAlign(p);
            AlignResult s = gpu::align(small, p.a, p.b, p.w);
            requireClose(s, c, 1.0, 10.0);
            AlignResult d1 = gpu::align(ctx, p.a, p.b, p.w), d2 = gpu::align(ctx, p.a, p.b, p.w);
            CHECK(sameBits(d1, d2));  // run to run
            AlignResult st = gpu::align(staged, p.a, p.b, p.w);
            CHECK(sameBits(d1, st));  // staging copies change nothing
            CHECK(sameBits(s, gpu::align(small, p.a, p.b, p.w)));
        }
    }
    CHECK(ctx.lastDeviceTimeNs() > 0);
}

TEST_CASE("align gpu: degenerate problems flagged as on the CPU", "[gpu][align]") {
    auto& ctx = quatvk_test::gpu();
    const Quatd rz90{0, 0, std::sqrt(0.5), std::sqrt(0.5)};
    std::vector<Vec3> line, lineB;
    for (int i = 0; i < 10; ++i) {
        line.push_back({float(i) - 3.f, 0, 0});
        lineB.push_back({5, float(i) - 3.f, -1});
    }
    AlignResult r = gpu::align(ctx, line, lineB);
    CHECK(r.flags == kAlignDegenerate);
    CHECK(rotationDistance(r.q, rz90) < 1e-6);
    CHECK(dist(r.translation, {5, 0, -1}) < 1e-5);
    CHECK(gpu::align(ctx, {}, {}).flags == (kAlignFewPoints | kAlignDegenerate | kAlignBadWeight));
    std::vector<Vec3> one{{1, 2, 3}}, oneB{{4, 4, 4}};
    AlignResult r1 = gpu::align(ctx, one, oneB);
    CHECK(r1.flags == (kAlignFewPoints | kAlignDegenerate));
    CHECK(dist(r1.translation, {3, 2, 1}) < 1e-6);
    std::vector<Vec3> same(7, Vec3{1, 2, 3});
    CHECK(gpu::align(ctx, same, std::span<const Vec3>(lineB).first(7)).flags == (kAlignFewPoints | kAlignDegenerate));
    Problem p = makeProblem(100, 9);
    std::vector<float> zero(100, 0.0f);
    CHECK((gpu::align(ctx, p.a, p.b, zero).flags & kAlignBadWeight) != 0);
    p.a[57].z = std::numeric_limits<float>::infinity();
    CHECK((gpu::align(ctx, p.a, p.b).flags & kAlignNonFinite) != 0);
}

TEST_CASE("align gpu: a weight of 2 equals a duplicated point, reflections never returned", "[gpu][align]") {
    auto& ctx = quatvk_test::gpu();
    Problem p = makeProblem(3000, 15, 1.0, {2, 0, 0}, 0.05, 1.0, true);
    for (auto& w : p.w) w = std::round(w);
    Problem d;
    for (std::size_t i = 0; i < p.a.size(); ++i)
        for (int k = 0; k < int(p.w[i]); ++k) {
            d.a.push_back(p.a[i]);
            d.b.push_back(p.b[i]);
        }
    AlignResult rw = gpu::align(ctx, p.a, p.b, p.w), rd = gpu::align(ctx, d.a, d.b);
    CHECK(rotationDistance(rw.q, rd.q) < 2e-6);
    CHECK(dist(rw.translation, rd.translation) < 1e-5);
    CHECK(rw.weight == rd.weight);
    for (auto& b : p.b) b.y = -b.y;
    AlignResult m = gpu::align(ctx, p.a, p.b, {}, {true});
    requireSoundRotation(m);
    CHECK(rotationDistance(m.q, cpuAlign(Problem{p.a, p.b, {}, {}, {}, 1}, true).q) < 2e-6);
}

TEST_CASE("alignGroups gpu: fewer than 3 distinct points (counted on the device) flagged per group as on the CPU",
          "[gpu][align]") {
    auto& ctx = quatvk_test::gpu();
    // Groups starting anywhere in the 4-point blocks, duplicates in different blocks, a third
    // distinct point only with zero weight, and a last group in the chunk's partial block.
    std::vector<std::uint32_t> sizes{5, 3, 7, 2, 9, 6, 4, 11, 3};
    std::vector<std::uint32_t> off = offsetsOf(sizes);
    Problem p = makeProblem(off.back(), 31, 1.0, {1, 2, 3}, 0.0, 1.0, true);
    auto setGroup = [&](std::size_t g,
                        std::initializer_list<int> pattern) {  // point k of group g := base point pattern[k]
        std::size_t k = 0;
        for (int b : pattern) {
            p.a[off[g] + k] = p.a[off[g] + std::size_t(b)];
            p.b[off[g] + k] = p.b[off[g] + std::size_t(b)];
            ++k;
        }
    };
    setGroup(0, {0, 0, 0, 0, 0});              // 1 distinct
    setGroup(2, {0, 1, 0, 1, 1, 0, 0});        // 2 distinct, spread over two blocks
    setGroup(4, {0, 1, 0, 1, 0, 1, 0, 1, 8});  // 3 distinct: the last point is new
    setGroup(5, {0, 1, 2, 0, 1, 2});
    p.w[off[5] + 2] = 0;  // the third distinct point weighs nothing
    p.w[off[5] + 5] = 0;
    setGroup(8, {0, 1, 1});  // the last group, in the chunk's partial block
    for (int weighted = 0; weighted < 2; ++weighted) {
        std::span<const float> w = weighted ? std::span<const float>(p.w) : std::span<const float>();
        std::vector<AlignResult> c(sizes.size()), g(sizes.size());
        cpu::alignGroups<float>(p.a, p.b, off, c, w);
        gpu::alignGroups(ctx, p.a, p.b, off, g, w);
        std::vector<bool> few(sizes.size());
        for (std::size_t k = 0; k < sizes.size(); ++k) {
            INFO("group " << k << " weighted " << weighted);
            CHECK(g[k].flags == c[k].flags);
            few[k] = (g[k].flags & kAlignFewPoints) != 0;
        }
        CHECK(few == std::vector<bool>{true, false, true, true, false, weighted == 1, false, false, true});
    }
}

TEST_CASE("alignGroups gpu: sizes 0..3, ragged groups, groups larger than a binding", "[gpu][align]") {
    auto& ctx = quatvk_test::gpu();
    ContextOptions o;
    o.maxBindingBytes = 4096;
    o.maxBatchBytes = 32768;
    Context small = quatvk_test::makeContext(o);
    std::vector<std::uint32_t> sizes{0, 1, 2, 3, 0, 4, 5, 339, 340, 341, 1000, 3, 2, 1, 0, 17, 2500, 64, 0};
    std::mt19937 rng(2);
    for (int i = 0; i < 300; ++i) sizes.push_back(rng() % 40);
    std::uint32_t total = 0;
    for (auto s : sizes) total += s;
    for (int weighted = 0; weighted < 2; ++weighted) {
        Problem p = makeProblem(total, 77u + unsigned(weighted), 1.0, {-3, 8, 1}, 0.01, 1.0, weighted);
        // Each group its own motion: rotate group g's targets by an extra rotation.
        auto extra = quatvk_test::randomQuatsd(sizes.size(), 5);
        std::vector<std::uint32_t> off = offsetsOf(sizes);
        for (std::size_t g = 0; g < sizes.size(); ++g)
            for (std::uint32_t i = off[g]; i < off[g + 1]; ++i) {
                Vec3d r = rot(extra[g], {p.b[i].x, p.b[i].y, p.b[i].z});
                p.b[i] = {float(r.x), float(r.y), float(r.z)};
            }
        std::vector<AlignResult> c(sizes.size()), g1(sizes.size()), g2(sizes.size()), gs(sizes.size());
        cpu::alignGroups<float>(p.a, p.b, off, c, p.w, {true});
        gpu::alignGroups(ctx, p.a, p.b, off, g1, p.w, {true});
        gpu::alignGroups(ctx, p.a, p.b, off, g2, p.w, {true});
        gpu::alignGroups(small, p.a, p.b, off, gs, p.w, {true});
        for (std::size_t g = 0; g < sizes.size(); ++g) {
            INFO("group " << g << " size " << sizes[g] << " weighted " << weighted);
            CHECK(sameBits(g1[g], g2[g]));
            CHECK(g1[g].flags == c[g].flags);
            CHECK(gs[g].flags == c[g].flags);
            if (c[g].flags == 0) {
                requireClose(g1[g], c[g], 1.0, 20.0);
                requireClose(gs[g], c[g], 1.0, 20.0);
            }
        }
    }
}

TEST_CASE("alignGroups gpu: 10^5 groups of 3 to 40 points in one call", "[gpu][align]") {
    auto& ctx = quatvk_test::gpu();
    std::mt19937 rng(8);
    std::vector<std::uint32_t> sizes(100000);
    for (auto& s : sizes) s = 3 + rng() % 38;
    std::vector<std::uint32_t> off = offsetsOf(sizes);
    Problem p = makeProblem(off.back(), 31, 1.0, {0, 0, 0}, 0.001);
    std::vector<AlignResult> g(sizes.size()), c(sizes.size());
    gpu::alignGroups(ctx, p.a, p.b, off, g);
    cpu::alignGroups<float>(p.a, p.b, off, c);
    // Rotation error ~ (relative float32 error of the sums) / (relative eigenvalue gap): random
    // triangles can be badly conditioned, so the 2e-6 contract applies where the gap is at least
    // a quarter of the largest eigenvalue, and the error model everywhere.
    double worstWell = 0, worstModel = 0;
    std::size_t flagsDiffer = 0, well = 0;
    for (std::size_t i = 0; i < sizes.size(); ++i) {
        if (g[i].flags != c[i].flags) ++flagsDiffer;
        if (c[i].flags) continue;
        double relgap = (c[i].eigenvalues[0] - c[i].eigenvalues[1]) / c[i].eigenvalues[0];
        double e = rotationDistance(g[i].q, c[i].q);
        worstModel = std::max(worstModel, e * relgap);
        if (relgap >= 0.25) {
            ++well;
            worstWell = std::max(worstWell, e);
        }
    }
    INFO("worst rotation difference " << worstWell << " over " << well << " well-conditioned groups; worst error x gap "
                                      << worstModel);
    CHECK(flagsDiffer == 0);
    CHECK(well > 90000);
    CHECK(worstWell < 2e-6);
    CHECK(worstModel < 5e-7);
}
