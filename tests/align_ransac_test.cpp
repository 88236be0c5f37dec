// RANSAC rigid alignment (quatvk/ransac.hpp): recovery with 70 % gross outliers, determinism,
// GPU against the CPU reference, small and degenerate problems, empty groups, option checks.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "lib/cases.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/ransac.hpp"
#include "solve/ransac.hpp"
#include "support.hpp"

using namespace quatvk;
using quatvk_test::rotationDistance;
using quatvk_test::sameBits;

namespace {

struct Batch {
    std::vector<Vec3> a, b;
    std::vector<std::uint32_t> offsets{0};
    std::vector<Quatd> q;
    std::vector<Vec3d> t;
    std::vector<std::uint8_t> truth;  // 1: an inlier by construction
};

Vec3d rot(const Quatd& q, const Vec3d& p) {
    Quatd qq[1] = {q};
    Vec3d pp[1] = {p}, out[1];
    cpu::rotate<double>(qq, pp, out);
    return out[0];
}

/// `problems` problems of n points each: a fraction `outliers` of them (rounded) has a target
/// drawn uniformly in a box of side 4 about the translation, the rest moved by the problem's
/// random rotation and translation plus Gaussian noise `noise` per axis. Sources uniform in [-1, 1]^3.
Batch makeBatch(std::size_t problems, std::size_t n, double outliers, unsigned seed, double noise = 0.005) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1);
    std::normal_distribution<double> g(0, 1);
    Batch B;
    const std::vector<Quatd> qs = quatvk_test::randomQuatsd(problems, seed + 7);
    for (std::size_t p = 0; p < problems; ++p) {
        const Vec3d t{3 * u(rng), 3 * u(rng), 3 * u(rng)};
        B.q.push_back(qs[p]);
        B.t.push_back(t);
        const std::size_t bad = std::size_t(std::lround(outliers * double(n)));
        std::vector<std::uint8_t> in(n, 1);
        for (std::size_t i = 0; i < bad; ++i) in[i] = 0;
        std::shuffle(in.begin(), in.end(), rng);
        for (std::size_t i = 0; i < n; ++i) {
            const Vec3 a{float(u(rng)), float(u(rng)), float(u(rng))};
            Vec3d b;
            if (in[i]) {
                const Vec3d r = rot(qs[p], {a.x, a.y, a.z});
                b = {r.x + t.x + noise * g(rng), r.y + t.y + noise * g(rng), r.z + t.z + noise * g(rng)};
            } else {
                b = {t.x + 2 * u(rng), t.y + 2 * u(rng), t.z + 2 * u(rng)};
            }
            B.a.push_back(a);
            B.b.push_back({float(b.x), float(b.y), float(b.z)});
            B.truth.push_back(in[i]);
        }
        B.offsets.push_back(std::uint32_t(B.a.size()));
    }
    return B;
}

struct Run {
    std::vector<AlignResult> out;
    std::vector<std::uint8_t> inliers;
};

Run run(bool gpu, const Batch& B, const RansacOptions& o) {
    Run r;
    r.out.resize(B.offsets.size() - 1);
    r.inliers.assign(B.a.size(), 7);
    if (gpu) gpu::alignRansac(quatvk_test::gpu(), B.a, B.b, B.offsets, r.out, r.inliers, o);
    else cpu::alignRansac<float>(B.a, B.b, B.offsets, r.out, r.inliers, o);
    return r;
}

/// Problems whose rotation is within 0.01 rad and translation within 0.01 of the truth (the
/// noise bound: 30 inliers of noise 0.005 give errors of about 1e-3).
std::size_t recovered(const Batch& B, const Run& r) {
    std::size_t ok = 0;
    for (std::size_t p = 0; p < r.out.size(); ++p) {
        const AlignResult& x = r.out[p];
        const double dt =
            std::hypot(x.translation.x - B.t[p].x, x.translation.y - B.t[p].y, x.translation.z - B.t[p].z);
        if (!(x.flags & kAlignNoConsensus) && rotationDistance(x.q, B.q[p]) < 0.01 && dt < 0.01) ++ok;
    }
    return ok;
}

RansacOptions opts(std::uint32_t H = 256, std::uint64_t seed = 0, double thr = 0.025) {
    RansacOptions o;
    o.threshold = thr;
    o.hypotheses = H;
    o.seed = seed;
    return o;
}

bool sameRuns(const Run& x, const Run& y) {
    if (x.inliers != y.inliers || x.out.size() != y.out.size()) return false;
    for (std::size_t i = 0; i < x.out.size(); ++i)
        if (!sameBits(x.out[i], y.out[i])) return false;
    return true;
}

/// Refined until the set stopped changing: the inliers of problem p are the points within the
/// threshold of the returned fit (but for residuals at the threshold itself).
bool fixedPoint(const Batch& B, const Run& r, std::size_t p, double thr) {
    const AlignResult& x = r.out[p];
    for (std::uint32_t i = B.offsets[p]; i < B.offsets[p + 1]; ++i) {
        const Vec3d ra = rot(x.q, {B.a[i].x, B.a[i].y, B.a[i].z});
        const double d = std::hypot(B.b[i].x - ra.x - x.translation.x, B.b[i].y - ra.y - x.translation.y,
                                    B.b[i].z - ra.z - x.translation.z);
        if (std::fabs(d - thr) > 1e-6 && (d <= thr) != (r.inliers[i] == 1)) return false;
    }
    return true;
}

void checkRecovery(bool gpu) {
    const Batch B = makeBatch(200, 100, 0.7, 11);
    const Run r256 = run(gpu, B, opts(256));
    const std::size_t ok256 = recovered(B, r256);
    INFO("recovered with 256 hypotheses: " << ok256 << " of 200");
    CHECK(ok256 >= 190);
    const Run r512 = run(gpu, B, opts(512));
    const std::size_t ok512 = recovered(B, r512);
    INFO("recovered with 512 hypotheses: " << ok512 << " of 200");
    CHECK(ok512 >= 198);
    // A recovered problem: the inliers found are (almost exactly) the true ones, the result is the
    // Horn fit over them (rmsd about the noise, weight = inlier count), no outlier flagged inlier.
    std::size_t exact = 0, notFixed = 0;
    for (std::size_t p = 0; p < 200; ++p) {
        const AlignResult& x = r512.out[p];
        if (x.flags & kAlignNoConsensus) {
            for (std::uint32_t i = B.offsets[p]; i < B.offsets[p + 1]; ++i) CHECK(r512.inliers[i] == 0);
            continue;
        }
        std::size_t count = 0, wrongIn = 0, missed = 0;
        for (std::uint32_t i = B.offsets[p]; i < B.offsets[p + 1]; ++i) {
            REQUIRE(r512.inliers[i] <= 1);
            count += r512.inliers[i];
            wrongIn += r512.inliers[i] && !B.truth[i];
            missed += !r512.inliers[i] && B.truth[i];
        }
        CHECK(double(count) == x.weight);
        notFixed += !fixedPoint(B, r512, p, 0.025);
        CHECK(wrongIn <= 1);
        exact += missed == 0 && wrongIn == 0;
        CHECK(x.rmsd > 0.002);
        CHECK(x.rmsd < 0.015);
        CHECK(x.scale == 1);
        CHECK(std::isfinite(x.covariance[0]));
    }
    CHECK(exact >= 190);
    CHECK(notFixed <= 2);
}

}  // namespace

TEST_CASE("ransac: the sample hash draws 3 distinct indices, and different seeds different samples", "[ransac]") {
    std::size_t differ = 0;
    for (std::uint32_t n : {3u, 4u, 5u, 17u, 100u, 1000u}) {
        for (std::uint32_t h = 0; h < 200; ++h) {
            std::uint32_t i[3], j[3];
            ransacSample(0, 5, h, n, i);
            ransacSample(1, 5, h, n, j);
            for (const std::uint32_t* x : {i, j}) {
                REQUIRE(x[0] < n);
                REQUIRE(x[1] < n);
                REQUIRE(x[2] < n);
                REQUIRE(x[0] != x[1]);
                REQUIRE(x[0] != x[2]);
                REQUIRE(x[1] != x[2]);
            }
            differ += !std::equal(i, i + 3, j);
        }
    }
    CHECK(differ > 1000);  // of 1200 (n = 3 has only 6 orders)
    // Counter-based: the high word of the seed matters too, and the problem index.
    CHECK(ransacHash(1ull << 32, 0, 0, 0) != ransacHash(0, 0, 0, 0));
    CHECK(ransacHash(0, 1, 0, 0) != ransacHash(0, 0, 0, 0));
}

TEST_CASE("ransac cpu: 70% outliers, 256 hypotheses recover >= 95%, 512 >= 99% of 200 problems", "[ransac]") {
    checkRecovery(false);
}

TEST_CASE("ransac gpu: 70% outliers, 256 hypotheses recover >= 95%, 512 >= 99% of 200 problems", "[gpu][ransac]") {
    checkRecovery(true);
}

TEST_CASE("ransac: the refinement ends at a fixed point (the inliers of the final fit)", "[gpu][ransac]") {
    // A threshold of about 2 sigma of the residual norm: the hypothesis' inliers and those of the
    // Horn fit differ; the refinement goes on until they no longer do.
    const Batch B = makeBatch(100, 100, 0.5, 17);
    for (bool gpu : {false, true}) {
        INFO((gpu ? "gpu" : "cpu"));
        const Run r = run(gpu, B, opts(256, 0, 0.012));
        std::size_t notFixed = 0;
        for (std::size_t p = 0; p < 100; ++p) notFixed += !fixedPoint(B, r, p, 0.012);
        CHECK(notFixed <= 2);
    }
}

TEST_CASE("ransac: the same seed gives the same bits, run to run (GPU and CPU)", "[gpu][ransac]") {
    const Batch B = makeBatch(40, 64, 0.6, 3);
    for (bool gpu : {false, true}) {
        INFO((gpu ? "gpu" : "cpu"));
        const Run x = run(gpu, B, opts(128, 42)), y = run(gpu, B, opts(128, 42));
        CHECK(sameRuns(x, y));
        // Another seed draws other samples: the problems are still solved (the results may differ
        // in the last bits where the inlier sets are the same).
        const Run z = run(gpu, B, opts(128, 43));
        CHECK(recovered(B, z) >= 36);
        CHECK(recovered(B, x) >= 36);
    }
}

TEST_CASE("ransac: GPU against the CPU reference (same inlier sets, rotations within the contract)", "[gpu][ransac]") {
    const Batch B = makeBatch(100, 80, 0.5, 5);
    const Run g = run(true, B, opts(200, 9)), c = run(false, B, opts(200, 9));
    std::size_t same = 0;
    for (std::size_t p = 0; p < 100; ++p) {
        const std::uint32_t b = B.offsets[p], e = B.offsets[p + 1];
        const bool sameSet = std::equal(g.inliers.begin() + b, g.inliers.begin() + e, c.inliers.begin() + b);
        if (!sameSet) continue;
        ++same;
        CHECK(g.out[p].flags == c.out[p].flags);
        if (c.out[p].flags) continue;
        CHECK(compare::alignRotation(g.out[p].q, c.out[p].q, c.out[p].eigenvalues) <= kAlignRotationTol);
        CHECK(std::fabs(g.out[p].rmsd - c.out[p].rmsd) <= 1e-5);
        CHECK(g.out[p].weight == c.out[p].weight);
    }
    CHECK(same >= 95);
}

TEST_CASE("ransac: the device's scores pick the reference's hypotheses (same samples, same ties)", "[gpu][ransac]") {
    // 150 problems of 1..80 points (the first ones below 3), 30 % outliers, 97 hypotheses; seeds
    // with a high word. A sample hash of the shader that differs from ransacSample picks other
    // hypotheses almost everywhere.
    for (std::uint64_t seed : {0ull, 0x123456789abcull}) {
        Batch B = makeBatch(150, 40, 0.3, unsigned(seed % 1000) + 2);
        std::vector<std::uint32_t> off{0};
        for (std::size_t p = 0; p < 150; ++p) off.push_back(off.back() + std::uint32_t((p * 37) % 41));  // 0 .. 40
        B.a.resize(off.back()), B.b.resize(off.back());
        RansacOptions o = opts(97, seed);
        const auto g = solve::ransacBestGpu(quatvk_test::gpu(), B.a, B.b, off, o);
        const auto c = solve::ransacBestCpu<float>(B.a, B.b, off, o);
        REQUIRE(g.size() == 150);
        std::size_t same = 0, found = 0;
        for (std::size_t p = 0; p < 150; ++p) {
            const std::uint32_t n = off[p + 1] - off[p];
            if (n < 3) CHECK(g[p] == -1);
            same += g[p] == c[p];
            found += c[p] >= 0;
        }
        INFO("same hypothesis in " << same << " of 150 problems");
        CHECK(found >= 100);
        CHECK(same >= 140);  // float32 against double scores: near-ties may go either way
    }
}

TEST_CASE("ransac: more hypotheses than one workgroup scores: the blocks merge as the reference picks",
          "[gpu][ransac]") {
    // 600 hypotheses = 3 workgroups per problem (256 each, the last partly empty), problems of
    // 5..44 points at offsets that are no multiple of 4 (blocks masked at both ends). A merge that
    // dropped a block, or broke ties by block instead of index, would differ in most problems.
    Batch B = makeBatch(60, 44, 0.6, 41);
    std::vector<std::uint32_t> off{0};
    for (std::size_t p = 0; p < 60; ++p) off.push_back(off.back() + 5 + std::uint32_t((p * 13) % 40));
    B.a.resize(off.back()), B.b.resize(off.back());
    const RansacOptions o = opts(600, 9);
    const auto g = solve::ransacBestGpu(quatvk_test::gpu(), B.a, B.b, off, o);
    const auto c = solve::ransacBestCpu<float>(B.a, B.b, off, o);
    std::size_t same = 0, late = 0;
    for (std::size_t p = 0; p < 60; ++p) {
        same += g[p] == c[p];
        late += c[p] >= 256;
    }
    INFO("same hypothesis in " << same << " of 60 problems, " << late << " picked past the first 256");
    CHECK(late >= 20);
    CHECK(same >= 56);
    // Cut into many batches and dispatches (a few problems each): the same picks.
    ContextOptions co;
    co.maxBatchBytes = 4096;
    Context small = quatvk_test::makeContext(co);
    CHECK(solve::ransacBestGpu(small, B.a, B.b, off, o) == g);
    CHECK(small.lastSubmits() >= 5);
}

TEST_CASE("ransac: problems of 0, 2, 3 points, empty groups, collinear points", "[gpu][ransac]") {
    // Groups: empty, 2 points, 3 points (an exact fit), empty, 10 collinear points, 4 coincident.
    const Quatd q = quatvk_test::axisAngle(0.3, -0.5, 0.8, 1.1);
    const Vec3d t{1, 2, -3};
    Batch B;
    auto add = [&](Vec3 a) {
        const Vec3d r = rot(q, {a.x, a.y, a.z});
        B.a.push_back(a);
        B.b.push_back({float(r.x + t.x), float(r.y + t.y), float(r.z + t.z)});
    };
    B.offsets = {0, 0};
    add({0, 0, 0}), add({1, 0, 0});
    B.offsets.push_back(2);
    add({0, 0, 0}), add({1, 0.2f, 0}), add({0.1f, 1, 0.5f});
    B.offsets.push_back(5);
    B.offsets.push_back(5);
    for (int i = 0; i < 10; ++i) add({0.5f * float(i), 0.25f * float(i), -0.1f * float(i)});
    B.offsets.push_back(15);
    for (int i = 0; i < 4; ++i) add({1, 1, 1});
    B.offsets.push_back(19);
    for (bool gpu : {false, true}) {
        INFO((gpu ? "gpu" : "cpu"));
        const Run r = run(gpu, B, opts(64, 0, 1e-3));
        for (std::size_t g : {0u, 1u, 3u, 4u, 5u}) {
            INFO("group " << g);
            const AlignResult& x = r.out[g];
            CHECK(x.flags == kAlignNoConsensus);
            CHECK(x.q.w == 1);
            CHECK((x.q.x == 0 && x.q.y == 0 && x.q.z == 0));
            CHECK((x.translation.x == 0 && x.translation.y == 0 && x.translation.z == 0));
            CHECK(x.rmsd == 0);
            CHECK(x.weight == 0);
            CHECK(std::isnan(x.covariance[0]));
        }
        for (std::uint32_t i = 0; i < 19; ++i)
            if (i < 2 || i >= 5) CHECK(r.inliers[i] == 0);
        const AlignResult& x = r.out[2];
        CHECK(!(x.flags & kAlignNoConsensus));
        CHECK(rotationDistance(x.q, q) < 1e-5);
        CHECK(std::fabs(x.translation.z - t.z) < 1e-5);
        CHECK(x.weight == 3);
        CHECK((r.inliers[2] == 1 && r.inliers[3] == 1 && r.inliers[4] == 1));
    }
}

TEST_CASE("ransac: points with NaN or infinity are never inliers", "[gpu][ransac]") {
    Batch B = makeBatch(2, 40, 0.25, 12);
    B.a[3].y = std::nanf("");
    B.b[45].x = INFINITY;
    B.a[0].z = std::nanf("");  // sample points may hold them too
    for (bool gpu : {false, true}) {
        INFO((gpu ? "gpu" : "cpu"));
        const Run r = run(gpu, B, opts(128));
        CHECK(r.inliers[0] == 0);
        CHECK(r.inliers[3] == 0);
        CHECK(r.inliers[45] == 0);
        CHECK(recovered(B, r) == 2);
        CHECK(r.out[0].flags == 0);
        CHECK(std::isfinite(r.out[1].rmsd));
    }
}

TEST_CASE("ransac: problem count not a multiple of the workgroup size, and one problem", "[gpu][ransac]") {
    // 65 problems x 1 hypothesis, no outliers: the last invocation is one past a workgroup of 64,
    // and every problem is solved by its one sample.
    const Batch C = makeBatch(65, 30, 0.0, 22, 0.0005);
    const Run one1 = run(true, C, opts(1, 3));
    CHECK(recovered(C, one1) == 65);
    CHECK(!(one1.out[64].flags & kAlignNoConsensus));
    // 13 problems x 5 hypotheses = 65 invocations.
    const Batch B = makeBatch(13, 30, 0.2, 21);
    const Run g = run(true, B, opts(5, 1)), c = run(false, B, opts(5, 1));
    std::size_t same = 0;
    for (std::size_t p = 0; p < 13; ++p) {
        const std::uint32_t b = B.offsets[p], e = B.offsets[p + 1];
        if (!std::equal(g.inliers.begin() + b, g.inliers.begin() + e, c.inliers.begin() + b)) continue;
        ++same;
        CHECK(rotationDistance(g.out[p].q, c.out[p].q) < 1e-4);
    }
    CHECK(same >= 12);
    // The last problem was scored (a missed invocation would leave it without consensus).
    CHECK(!(g.out[12].flags & kAlignNoConsensus));
    // One problem: offsets {0, N}, inliers not wanted.
    const Batch one = makeBatch(1, 100, 0.7, 4);
    AlignResult r[1];
    gpu::alignRansac(quatvk_test::gpu(), one.a, one.b, one.offsets, r, {}, opts(512));
    CHECK(rotationDistance(r[0].q, one.q[0]) < 0.01);
}

TEST_CASE("ransac: bad options and arguments name what is wrong", "[gpu][ransac]") {
    const Batch B = makeBatch(2, 10, 0.0, 1);
    std::vector<AlignResult> out(2);
    std::vector<std::uint8_t> in(B.a.size());
    auto fails = [&](RansacOptions o, const std::string& what, std::size_t outN = 2, std::size_t inN = 20) {
        std::vector<AlignResult> o2(outN);
        std::vector<std::uint8_t> i2(inN);
        for (bool gpu : {false, true}) {
            INFO(what << (gpu ? " gpu" : " cpu"));
            try {
                if (gpu) gpu::alignRansac(quatvk_test::gpu(), B.a, B.b, B.offsets, o2, i2, o);
                else cpu::alignRansac<float>(B.a, B.b, B.offsets, o2, i2, o);
                FAIL("no exception");
            } catch (const InvalidArgument& e) {
                CHECK_THAT(e.what(), Catch::Contains(what));
            }
        }
    };
    RansacOptions o = opts();
    for (double thr : {0.0, -1.0, std::nan(""), double(INFINITY)}) {
        o.threshold = thr;
        fails(o, "threshold");
    }
    o = opts(0);
    fails(o, "hypotheses");
    o = opts(kRansacMaxHypotheses + 1);
    fails(o, "hypotheses");
    o = opts();
    o.refineIterations = 0;
    fails(o, "refineIterations");
    fails(opts(), "inliers", 2, 19);
    fails(opts(), "offsets", 3, 20);
    // The good call works.
    cpu::alignRansac<float>(B.a, B.b, B.offsets, out, in, opts());
    gpu::alignRansac(quatvk_test::gpu(), B.a, B.b, B.offsets, out, in, opts());
    CHECK(out[1].weight == 10);
}

TEST_CASE("cli: align --ransac finds the motion among outliers, prints the inlier count", "[cli][ransac]") {
    const std::string dir = quatvk_test::tempDir("ransac");
    const Batch B = makeBatch(3, 50, 0.6, 8);
    std::string sa, sb, ga, gb;
    for (std::size_t i = 0; i < B.a.size(); ++i) {
        char x[200], y[200];
        std::snprintf(x, sizeof x, "%.9g,%.9g,%.9g\n", B.a[i].x, B.a[i].y, B.a[i].z);
        std::snprintf(y, sizeof y, "%.9g,%.9g,%.9g\n", B.b[i].x, B.b[i].y, B.b[i].z);
        const std::string id = std::to_string(10 + i / 50) + ",";
        if (i < 50) sa += x, sb += y;
        ga += id + x, gb += id + y;
    }
    quatvk_test::writeFile(dir, "a.csv", sa);
    quatvk_test::writeFile(dir, "b.csv", sb);
    quatvk_test::writeFile(dir, "ga.csv", ga);
    quatvk_test::writeFile(dir, "gb.csv", gb);
    std::size_t truth = 0;
    for (std::size_t i = 0; i < 50; ++i) truth += B.truth[i];
    for (const char* device : {"", " --device cpu"}) {
        INFO("device:" << device);
        auto r = quatvk_test::runCli(
            std::string("align --ransac --src a.csv --dst b.csv --threshold 0.025 --seed 4") + device, "", dir);
        REQUIRE(r.rc == 0);
        const std::vector<double> v = quatvk_test::numbers(r.out);
        REQUIRE(v.size() == 10);  // qx,qy,qz,qw,tx,ty,tz,rmsd,inliers,flags
        CHECK(rotationDistance({v[0], v[1], v[2], v[3]}, B.q[0]) < 0.01);
        CHECK(std::fabs(v[4] - B.t[0].x) < 0.01);
        CHECK(v[8] == double(truth));
        CHECK(v[9] == 0);
        auto j = quatvk_test::runCli(
            std::string("align --ransac --src ga.csv --dst gb.csv --groups --threshold 0.025 --json") + device, "",
            dir);
        REQUIRE(j.rc == 0);
        CHECK_THAT(j.out, Catch::Contains("\"group\": 12"));
        CHECK_THAT(j.out, Catch::Contains("\"inliers\": " + std::to_string(truth)));
    }
    quatvk_test::checkRejected("align --ransac --src a.csv --dst b.csv -o out.csv", "--threshold", dir);
    quatvk_test::checkRejected("align --ransac --src a.csv --dst b.csv --threshold -1 -o out.csv", "--threshold", dir);
    quatvk_test::checkRejected("align --ransac --src a.csv --dst b.csv --threshold 0.1 --hypotheses 0 -o out.csv",
                               "--hypotheses", dir);
    quatvk_test::writeFile(dir, "two.csv", "0,0,0\n1,0,0\n");
    quatvk_test::checkRejected("align --ransac --src two.csv --dst two.csv --threshold 0.1 -o out.csv", "no consensus",
                               dir);
}

TEST_CASE("bench: the align_ransac case builds, checks and runs its baselines at a tiny size", "[gpu][ransac]") {
    quatvk::bench::Case c = quatvk::bench::makeCase("align_ransac", quatvk_test::gpu(), 40);  // 4 problems
    CHECK(c.items == 4);
    const quatvk::bench::CheckResult w = c.check();
    CHECK(w.worst <= w.tol);
    c.gpu();
    REQUIRE(c.baselines.size() == 2);
    for (auto& b : c.baselines) b.second();
}
