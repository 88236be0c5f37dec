// Bad numeric input: one documented behaviour per case, the same on the GPU and the CPU
// reference (docs/design/reliability.md, "Bad numeric input", has the table). Element-wise NaN/infinity:
// tests/numeric_range_test.cpp; SLERP times: tests/slerp_test.cpp.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "quatvk/align.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/slerp.hpp"
#include "quatvk/tolerances.hpp"
#include "support.hpp"

using namespace quatvk;
using quatvk_test::rotationDistance;

namespace {

const float kNan = std::numeric_limits<float>::quiet_NaN(), kInf = std::numeric_limits<float>::infinity();

struct Pts {
    std::vector<Vec3> a, b;
};

/// b = R a + t + noise, coordinates scaled by `scale`.
Pts points(std::size_t n, double scale, unsigned seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0, 1);
    Pts p;
    for (std::size_t i = 0; i < n; ++i) {
        double x = g(rng), y = g(rng), z = g(rng);
        p.a.push_back({float(x * scale), float(y * scale), float(z * scale)});
        p.b.push_back({float((-y + 0.3 + 0.01 * g(rng)) * scale), float((x - 0.2) * scale),
                       float((z + 0.1 + 0.01 * g(rng)) * scale)});
    }
    return p;
}

void sameAlign(const AlignResult& g, const AlignResult& c) {
    CHECK(g.flags == c.flags);
    if (!(c.flags & (kAlignNonFinite | kAlignBadWeight))) {
        CHECK(rotationDistance(g.q, c.q) <= kAlignRotationTol);
        double tn = std::sqrt(c.translation.x * c.translation.x + c.translation.y * c.translation.y +
                              c.translation.z * c.translation.z);
        CHECK(std::fabs(g.translation.x - c.translation.x) <= 1e-5 * std::max(1.0, tn));
        CHECK(std::fabs(g.rmsd - c.rmsd) <= 1e-4 * c.rmsd + 1e-30);
    } else {
        CHECK(g.q.w == 1);
        CHECK(c.q.w == 1);
    }
}

/// alignGroups of three groups, `mid` between two copies of ordinary points (seed `seed`), GPU
/// against the CPU reference group by group.
void sameGroupsAround(Context& ctx, const Pts& mid, unsigned seed) {
    Pts q = points(100, 1.0, seed);
    std::vector<Vec3> a = q.a, b = q.b;
    a.insert(a.end(), mid.a.begin(), mid.a.end());
    b.insert(b.end(), mid.b.begin(), mid.b.end());
    a.insert(a.end(), q.a.begin(), q.a.end());
    b.insert(b.end(), q.b.begin(), q.b.end());
    const auto n = static_cast<std::uint32_t>(mid.a.size());
    std::vector<std::uint32_t> off{0, 100, 100 + n, 200 + n};
    std::vector<AlignResult> g(3), c(3);
    gpu::alignGroups(ctx, a, b, off, g);
    cpu::alignGroups<float>(a, b, off, c);
    for (int k = 0; k < 3; ++k) {
        INFO("group " << k);
        sameAlign(g[k], c[k]);
    }
}

}  // namespace

TEST_CASE("bad input: align with points up to 3e37 (float32 sums would overflow) gives the reference's answer",
          "[gpu][badinput]") {
    auto& ctx = quatvk_test::gpu();
    for (double scale : {1e18, 1e25, 1e30, 1e37}) {
        INFO("coordinates ~" << scale);
        Pts p = points(500, scale, 3);
        sameAlign(gpu::align(ctx, p.a, p.b), cpu::align<float>(p.a, p.b));
        sameAlign(gpu::align(ctx, p.a, p.b, {}, {true, true}), cpu::align<float>(p.a, p.b, {}, {true, true}));
        sameGroupsAround(ctx, p, 4);  // groups: a huge one between normal ones
    }
}

TEST_CASE("bad input: align with points down to 1e-35 (float32 products would underflow) gives the reference's answer",
          "[gpu][badinput]") {
    auto& ctx = quatvk_test::gpu();
    for (double scale : {1e-12, 1e-19, 1e-21, 1e-23, 1e-30, 1e-35}) {
        INFO("coordinates ~" << scale);
        Pts p = points(500, scale, 7);
        const AlignResult c = cpu::align<float>(p.a, p.b);
        CHECK(c.flags == 0);
        sameAlign(gpu::align(ctx, p.a, p.b), c);
        sameAlign(gpu::align(ctx, p.a, p.b, {}, {true, true}), cpu::align<float>(p.a, p.b, {}, {true, true}));
        sameGroupsAround(ctx, p, 8);  // groups: a tiny one between normal ones
    }
}

TEST_CASE("bad input: NaN / infinity in points or weights, negative weights: the same flags on GPU and CPU",
          "[gpu][badinput]") {
    auto& ctx = quatvk_test::gpu();
    Pts p = points(50, 1.0, 5);
    std::vector<float> w(50, 1.0f);
    SECTION("non-finite points: kAlignNonFinite, identity") {
        for (float bad : {kNan, kInf, -kInf})
            for (int k = 0; k < 6; ++k) {
                Pts q = p;
                Vec3& v = k < 3 ? q.a[17] : q.b[17];
                (&v.x)[k % 3] = bad;
                AlignResult g = gpu::align(ctx, q.a, q.b), c = cpu::align<float>(q.a, q.b);
                CHECK((c.flags & kAlignNonFinite) != 0);
                sameAlign(g, c);
            }
    }
    SECTION("non-finite weights") {
        for (float bad : {kNan, kInf}) {
            std::vector<float> ww = w;
            ww[3] = bad;
            AlignResult g = gpu::align(ctx, p.a, p.b, ww), c = cpu::align<float>(p.a, p.b, ww);
            CHECK(c.flags != 0);
            sameAlign(g, c);
            std::vector<Quat> q = quatvk_test::randomQuats(50, 6);
            MeanResult gm = gpu::mean(ctx, q, ww), cm = cpu::mean<float>(q, ww);
            CHECK(cm.flags != 0);
            CHECK(gm.flags == cm.flags);
        }
    }
    SECTION("negative weights: a non-positive total is kAlignBadWeight; otherwise computed as given on both") {
        std::vector<float> neg(50, -1.0f);
        sameAlign(gpu::align(ctx, p.a, p.b, neg), cpu::align<float>(p.a, p.b, neg));
        CHECK((cpu::align<float>(p.a, p.b, neg).flags & kAlignBadWeight) != 0);
        std::vector<float> some = w;
        some[0] = -0.5f;
        some[9] = -0.25f;
        sameAlign(gpu::align(ctx, p.a, p.b, some), cpu::align<float>(p.a, p.b, some));
        std::vector<Quat> q = quatvk_test::randomQuats(50, 7);
        for (auto& x : q) x = {0.1f * x.x, 0.1f * x.y, 0.1f * x.z, 1.0f};  // a cluster
        MeanResult gm = gpu::mean(ctx, q, neg), cm = cpu::mean<float>(q, neg);
        CHECK((cm.flags & kAlignBadWeight) != 0);
        CHECK(gm.flags == cm.flags);
        MeanResult gs = gpu::mean(ctx, q, some), cs = cpu::mean<float>(q, some);
        CHECK(gs.flags == cs.flags);
        CHECK(rotationDistance(gs.q, cs.q) <= kAlignRotationTol);
    }
}

TEST_CASE("bad input: zero and NaN quaternions in a mean are flagged alike, element-wise a zero quaternion gives NaN",
          "[gpu][badinput]") {
    auto& ctx = quatvk_test::gpu();
    std::vector<Quat> q = quatvk_test::randomQuats(40, 8);
    for (Quat bad : {Quat{0, 0, 0, 0}, Quat{kNan, 0, 0, 1}, Quat{0, kInf, 0, 1}}) {
        std::vector<Quat> x = q;
        x[11] = bad;
        MeanResult g = gpu::mean(ctx, x), c = cpu::mean<float>(x);
        CHECK((c.flags & kAlignNonFinite) != 0);
        CHECK(g.flags == c.flags);
        std::vector<std::uint32_t> off{0, 10, 40};
        std::vector<MeanResult> gg(2), cg(2);
        gpu::meanGroups(ctx, x, off, gg);
        cpu::meanGroups<float>(x, off, cg);
        CHECK(gg[0].flags == cg[0].flags);
        CHECK(gg[1].flags == cg[1].flags);
        CHECK((cg[1].flags & kAlignNonFinite) != 0);
    }
    std::vector<Quat> z{{0, 0, 0, 0}};
    std::vector<Mat3> gm(1), cm(1);
    gpu::toMatrix(ctx, z, gm);
    cpu::toMatrix<float>(z, cm);
    CHECK(std::isnan(gm[0].m[0]));
    CHECK(std::isnan(cm[0].m[0]));
    std::vector<Quat> gn(1), cn(1);
    gpu::normalize(ctx, z, gn);
    cpu::normalize<float>(z, cn);
    CHECK(std::isnan(gn[0].w));
    CHECK(std::isnan(cn[0].w));
}

TEST_CASE("bad input: non-orthogonal and reflection matrices give the same quaternion on GPU and CPU",
          "[gpu][badinput]") {
    auto& ctx = quatvk_test::gpu();
    auto q = quatvk_test::randomQuats(400, 9);
    std::vector<Mat3> m(q.size());
    cpu::toMatrix<float>(q, m);
    std::mt19937 rng(10);
    std::uniform_real_distribution<float> u(-1e-3f, 1e-3f);
    for (std::size_t i = 0; i < m.size(); ++i) {
        if (i % 2 == 0)
            for (float& x : m[i].m) x += u(rng);  // non-orthogonal (1e-3 noise)
        else if (i % 4 == 1)
            for (int k = 6; k < 9; ++k) m[i].m[k] = -m[i].m[k];  // a reflection (det -1)
        else
            for (float& x : m[i].m) x *= 2.5f;  // a scaled rotation
    }
    std::vector<Quat> g(m.size());
    std::vector<Quatd> c(m.size());
    gpu::fromMatrix(ctx, m, g);
    std::vector<Mat3d> md;
    for (auto& x : m) {
        Mat3d d{};
        for (int k = 0; k < 9; ++k) d.m[k] = x.m[k];
        md.push_back(d);
    }
    cpu::fromMatrix<double>(md, c);
    for (std::size_t i = 0; i < m.size(); ++i) {
        INFO("matrix " << i);
        CHECK(compare::quat(g[i], c[i], true) <= 4 * kQuatTol);
    }
}

TEST_CASE("bad input: NaN key or query times of tracks are an InvalidArgument on GPU and CPU", "[gpu][badinput]") {
    auto& ctx = quatvk_test::gpu();
    std::vector<std::uint32_t> koff{0, 3}, qoff{0, 2};
    std::vector<Quat> keys = quatvk_test::randomQuats(3, 11);
    const double dNan = std::numeric_limits<double>::quiet_NaN();
    std::vector<double> times{0, 1, 2}, badTimes{0, dNan, 2}, queries{0.5, dNan}, ok{0.5, 1.5};
    std::vector<Quat> out(2);
    CHECK_THROWS_AS(gpu::sampleTracks(ctx, KeyframeTracks{koff, badTimes, keys}, qoff, ok, out), InvalidArgument);
    CHECK_THROWS_AS(cpu::sampleTracks<float>(KeyframeTracks{koff, badTimes, keys}, qoff, ok, out), InvalidArgument);
    CHECK_THROWS_AS(gpu::sampleTracks(ctx, KeyframeTracks{koff, times, keys}, qoff, queries, out), InvalidArgument);
    CHECK_THROWS_AS(cpu::sampleTracks<float>(KeyframeTracks{koff, times, keys}, qoff, queries, out), InvalidArgument);
    CHECK_THROWS_AS(gpu::sampleTracks(ctx, KeyframeTracks{koff, times, keys}, qoff, queries, out, true),
                    InvalidArgument);
    CHECK_THROWS_AS(cpu::sampleTracks<float>(KeyframeTracks{koff, times, keys}, qoff, queries, out, true),
                    InvalidArgument);
}

TEST_CASE("bad input: size and offsets errors have one message style on GPU and CPU, naming the op and the argument",
          "[gpu][badinput]") {
    auto& ctx = quatvk_test::gpu();
    auto message = [](auto&& f) {
        try {
            f();
        } catch (const InvalidArgument& e) {
            return std::string(e.what());
        }
        return std::string("no InvalidArgument");
    };
    std::vector<Quat> q(2, Quat{0, 0, 0, 1}), out3(3);
    std::vector<Quatd> qd(2, Quatd{0, 0, 0, 1}), outd3(3);
    CHECK(message([&] { gpu::normalize(ctx, q, out3); }) == "quatvk::normalize: `out` has 3 elements, expected 2");
    CHECK(message([&] { cpu::normalize<double>(qd, outd3); }) ==
          "quatvk::cpu::normalize: `out` has 3 elements, expected 2 (size of q)");
    std::vector<Quat> a(3, Quat{0, 0, 0, 1}), b2(2, Quat{0, 0, 0, 1}), o3(3);
    CHECK(message([&] { gpu::multiply(ctx, a, b2, o3); }) ==
          "quatvk::multiply: `b` has 2 elements, expected 1 (broadcast) or 3");
    // Group offsets: the same checks and words on both paths.
    Pts p = points(8, 1.0, 5);
    std::vector<std::uint32_t> offsets{0, 4, 3, 8};
    std::vector<AlignResult> r(3);
    CHECK(message([&] { gpu::alignGroups(ctx, p.a, p.b, offsets, r); }) ==
          "quatvk::alignGroups: offsets decrease at group 1");
    CHECK(message([&] { cpu::alignGroups<float>(p.a, p.b, offsets, r); }) ==
          "quatvk::cpu::alignGroups: offsets decrease at group 1");
    std::vector<AlignResult> r2(2);
    CHECK(message([&] { gpu::alignGroups(ctx, p.a, p.b, offsets, r2); }) ==
          "quatvk::alignGroups: `offsets` has 4 elements, expected 3 (groups + 1)");
}
