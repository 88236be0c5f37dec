// Markley's mean of rotations (quatvk/align.hpp): sign invariance, the +-90 degree case, weights,
// groups; the GPU against the CPU reference.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "quatvk/align.hpp"
#include "quatvk/cpu.hpp"
#include "support.hpp"

using namespace quatvk;
using quatvk_test::rotationDistance;

namespace {

using quatvk_test::sameBits;

Quatd mul(const Quatd& a, const Quatd& b) {
    Quatd x[1] = {a}, y[1] = {b}, o[1];
    cpu::multiply<double>(x, y, o);
    return o[0];
}

Quatd small(double x, double y, double z) {  // exp of a small rotation vector
    Vec3d v[1] = {{x, y, z}};
    Quatd q[1];
    cpu::fromRotvec<double>(v, q);
    return q[0];
}

/// n rotations scattered by about `spread` rad around q0, random signs, as floats.
std::vector<Quat> cluster(const Quatd& q0, std::size_t n, double spread, unsigned seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0, spread);
    std::vector<Quat> out;
    for (std::size_t i = 0; i < n; ++i) {
        Quatd q = mul(q0, small(g(rng), g(rng), g(rng)));
        double s = rng() % 2 ? -1 : 1;
        out.push_back({float(s * q.x), float(s * q.y), float(s * q.z), float(s * q.w)});
    }
    return out;
}

std::vector<std::uint32_t> offsetsOf(const std::vector<std::uint32_t>& sizes) {
    std::vector<std::uint32_t> o{0};
    for (auto s : sizes) o.push_back(o.back() + s);
    return o;
}

const double kS = std::sqrt(0.5);
const std::vector<Quat> kPlusMinus90Y{{0, float(kS), 0, float(kS)}, {0, -float(kS), 0, float(kS)}};

}  // namespace

TEST_CASE("mean cpu: +90 and -90 degrees about y average to the identity (averaged matrices are singular)",
          "[cpu][mean]") {
    MeanResult r = cpu::mean<float>(kPlusMinus90Y);
    CHECK(rotationDistance(r.q, {0, 0, 0, 1}) < 1e-7);
    CHECK(r.q.w > 0.99999);
    // Every rotation about y fits these two equally well (a tie in Markley's criterion): flagged,
    // and the tie broken towards the identity.
    CHECK((r.flags & kAlignDegenerate) != 0);
    std::vector<Mat3> m(2);
    cpu::toMatrix<float>(kPlusMinus90Y, m);
    double avg[9];
    for (int k = 0; k < 9; ++k) avg[k] = 0.5 * (double(m[0].m[k]) + double(m[1].m[k]));
    double det = avg[0] * (avg[4] * avg[8] - avg[5] * avg[7]) - avg[1] * (avg[3] * avg[8] - avg[5] * avg[6]) +
                 avg[2] * (avg[3] * avg[7] - avg[4] * avg[6]);
    CHECK(std::fabs(det) < 1e-7);
    // Either sign of either input: the same answer.
    std::vector<Quat> flipped{kPlusMinus90Y[0], {0, float(kS), 0, -float(kS)}};
    CHECK(rotationDistance(cpu::mean<float>(flipped).q, {0, 0, 0, 1}) < 1e-7);
}

TEST_CASE("mean cpu: sign invariance, symmetric scatter, weights, normalisation", "[cpu][mean]") {
    const Quatd q0 = quatvk_test::randomQuatsd(1, 3)[0];
    std::vector<Quat> q = cluster(q0, 200, 0.3, 1);
    MeanResult r = cpu::mean<float>(q);
    CHECK(r.flags == 0);
    CHECK(r.q.w >= 0);
    CHECK(r.weight == 200);
    std::vector<Quat> f = q;
    for (std::size_t i = 0; i < f.size(); i += 3) f[i] = {-f[i].x, -f[i].y, -f[i].z, -f[i].w};
    CHECK(sameBits(cpu::mean<float>(f), r));
    // Non-unit inputs are normalised first.
    std::vector<Quat> big = q;
    for (auto& e : big) e = {3 * e.x, 3 * e.y, 3 * e.z, 3 * e.w};
    CHECK(rotationDistance(cpu::mean<float>(big).q, r.q) < 1e-7);  // 3 q rounds in float
    // Pairs q0 exp(+v), q0 exp(-v): the mean is q0.
    std::vector<Quatd> pairs;
    std::mt19937_64 rng(4);
    std::normal_distribution<double> g(0, 0.4);
    for (int i = 0; i < 50; ++i) {
        double x = g(rng), y = g(rng), z = g(rng);
        pairs.push_back(mul(q0, small(x, y, z)));
        pairs.push_back(mul(q0, small(-x, -y, -z)));
    }
    CHECK(rotationDistance(cpu::mean<double>(pairs).q, q0) < 1e-12);
    // A weight of 2 equals a duplicated quaternion.
    std::vector<float> w(q.size(), 1.0f);
    std::vector<Quat> d = q;
    for (std::size_t i = 0; i < q.size(); i += 4) {
        w[i] = 2;
        d.push_back(q[i]);
    }
    MeanResult rw = cpu::mean<float>(q, w), rd = cpu::mean<float>(d);
    CHECK(rotationDistance(rw.q, rd.q) < 1e-12);
    CHECK(rw.weight == rd.weight);
}

TEST_CASE("mean cpu: empty, single, weightless and NaN inputs are flagged", "[cpu][mean]") {
    MeanResult e = cpu::mean<float>({});
    CHECK(e.flags == (kAlignFewPoints | kAlignBadWeight));
    CHECK(e.q.w == 1);
    std::vector<Quat> one{{0.f, 0.f, -0.6f, -0.8f}};
    MeanResult o = cpu::mean<float>(one);
    CHECK(o.flags == 0);
    CHECK(rotationDistance(o.q, {0, 0, 0.6, 0.8}) < 1e-7);
    CHECK(o.q.w > 0);
    std::vector<float> zero{0.0f};
    CHECK(cpu::mean<float>(one, zero).flags == kAlignBadWeight);
    std::vector<Quat> nan{{0, 0, 0, 1}, {std::numeric_limits<float>::quiet_NaN(), 0, 0, 1}};
    CHECK((cpu::mean<float>(nan).flags & kAlignNonFinite) != 0);
}

TEST_CASE("meanGroups cpu: one call per group", "[cpu][mean]") {
    std::vector<Quat> q = cluster(quatvk_test::randomQuatsd(1, 9)[0], 60, 0.5, 2);
    std::vector<std::uint32_t> off = offsetsOf({0, 1, 2, 3, 54});
    std::vector<MeanResult> out(5);
    cpu::meanGroups<float>(q, off, out);
    CHECK(out[0].flags == (kAlignFewPoints | kAlignBadWeight));
    for (std::size_t g = 1; g < 5; ++g)
        CHECK(sameBits(out[g], cpu::mean<float>(std::span(q).subspan(off[g], off[g + 1] - off[g]))));
}

TEST_CASE("mean gpu: matches the CPU reference, sign invariance, +-90 degrees", "[gpu][mean]") {
    auto& ctx = quatvk_test::gpu();
    for (std::size_t n : {1u, 2u, 5u, 1023u, 1025u, 4097u, 100001u}) {
        for (int weighted = 0; weighted < 2; ++weighted) {
            std::vector<Quat> q = cluster(quatvk_test::randomQuatsd(1, unsigned(n))[0], n, 0.4, unsigned(n + weighted));
            std::vector<float> w;
            std::mt19937 rng{unsigned(n)};
            if (weighted)
                for (std::size_t i = 0; i < n; ++i) w.push_back(0.1f + float(rng() % 100) / 10.0f);
            MeanResult g = gpu::mean(ctx, q, w), c = cpu::mean<float>(q, w);
            INFO("n " << n << " weighted " << weighted);
            CHECK(g.flags == c.flags);
            CHECK(rotationDistance(g.q, c.q) < 2e-6);
            CHECK(g.q.w >= 0);
            CHECK(g.weight == Approx(c.weight).epsilon(1e-6));
            for (int k = 0; k < 4; ++k) CHECK(g.eigenvalues[k] == Approx(c.eigenvalues[k]).margin(1e-6 * c.weight));
            std::vector<Quat> f = q;
            for (std::size_t i = 1; i < f.size(); i += 2) f[i] = {-f[i].x, -f[i].y, -f[i].z, -f[i].w};
            CHECK(sameBits(gpu::mean(ctx, f, w), g));  // q and -q count the same, bit for bit
            CHECK(sameBits(gpu::mean(ctx, q, w), g));  // run to run
        }
    }
    MeanResult pm = gpu::mean(ctx, kPlusMinus90Y);
    CHECK(rotationDistance(pm.q, {0, 0, 0, 1}) < 1e-6);
    CHECK((pm.flags & kAlignDegenerate) != 0);
    CHECK(gpu::mean(ctx, {}).flags == (kAlignFewPoints | kAlignBadWeight));
}

TEST_CASE("meanGroups gpu: sizes 0..3, ragged, chunked, staged", "[gpu][mean]") {
    auto& ctx = quatvk_test::gpu();
    ContextOptions o;
    o.maxBindingBytes = 2048;  // 128 quaternions per dispatch
    o.maxBatchBytes = 16384;
    o.forceStaging = true;
    Context small = quatvk_test::makeContext(o);
    std::vector<std::uint32_t> sizes{0, 1, 2, 3, 0, 127, 128, 129, 700, 2, 0};
    std::mt19937 rng(6);
    for (int i = 0; i < 500; ++i) sizes.push_back(rng() % 20);
    std::vector<std::uint32_t> off = offsetsOf(sizes);
    std::vector<Quat> q;
    auto centres = quatvk_test::randomQuatsd(sizes.size(), 12);
    for (std::size_t g = 0; g < sizes.size(); ++g) {
        auto c = cluster(centres[g], sizes[g], 0.3, unsigned(g));
        q.insert(q.end(), c.begin(), c.end());
    }
    q.push_back(kPlusMinus90Y[0]);  // a last group: the +-90 degree pair
    q.push_back(kPlusMinus90Y[1]);
    sizes.push_back(2);
    off.push_back(off.back() + 2);
    for (int weighted = 0; weighted < 2; ++weighted) {
        std::vector<float> w;
        if (weighted)
            for (std::size_t i = 0; i < q.size(); ++i) w.push_back(float(1 + rng() % 4));
        std::vector<MeanResult> c(sizes.size()), g1(sizes.size()), g2(sizes.size()), gs(sizes.size());
        cpu::meanGroups<float>(q, off, c, w);
        gpu::meanGroups(ctx, q, off, g1, w);
        gpu::meanGroups(ctx, q, off, g2, w);
        gpu::meanGroups(small, q, off, gs, w);
        for (std::size_t g = 0; g < sizes.size(); ++g) {
            INFO("group " << g << " size " << sizes[g] << " weighted " << weighted);
            CHECK(sameBits(g1[g], g2[g]));
            CHECK(g1[g].flags == c[g].flags);
            CHECK(gs[g].flags == c[g].flags);
            CHECK(rotationDistance(g1[g].q, c[g].q) < 2e-6);
            CHECK(rotationDistance(gs[g].q, c[g].q) < 2e-6);
        }
        if (!weighted) CHECK(rotationDistance(g1.back().q, {0, 0, 0, 1}) < 1e-6);  // the +-90 degree pair
    }
}
