// GPU mean / meanGroups on large sets against the double reference.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "quatvk/align.hpp"
#include "quatvk/cpu.hpp"
#include "support.hpp"

using namespace quatvk;

namespace {

/// n rotations q0 * exp(noise), rotation-vector noise sigma rad per axis, random signs.
std::vector<Quat> noisyCluster(const Quatd& q0, std::size_t n, double sigma, unsigned seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0, sigma);
    std::vector<Quat> out(n);
    for (auto& o : out) {
        double x = g(rng), y = g(rng), z = g(rng), th = std::sqrt(x * x + y * y + z * z);
        double k = th < 1e-12 ? 0.5 : std::sin(0.5 * th) / th;
        Quatd e{k * x, k * y, k * z, std::cos(0.5 * th)};
        Quatd q{q0.w * e.x + q0.x * e.w + q0.y * e.z - q0.z * e.y, q0.w * e.y - q0.x * e.z + q0.y * e.w + q0.z * e.x,
                q0.w * e.z + q0.x * e.y - q0.y * e.x + q0.z * e.w, q0.w * e.w - q0.x * e.x - q0.y * e.y - q0.z * e.z};
        double s = (rng() & 1) ? -1.0 : 1.0;
        o = {float(s * q.x), float(s * q.y), float(s * q.z), float(s * q.w)};
    }
    return out;
}

}  // namespace

TEST_CASE("mean gpu: up to 1M noisy clustered rotations within the bound of the double reference",
          "[gpu][mean][large]") {
    auto& ctx = quatvk_test::gpu();
    for (const Quatd& q0 : {Quatd{0, 0, 0, 1}, quatvk_test::axisAngle(0.3, -0.5, 0.8, 2.1)})
        for (std::size_t n : {std::size_t(230000), std::size_t(240000), std::size_t(1000000)}) {
            auto q = noisyCluster(q0, n, 0.5, unsigned(n));
            MeanResult g = gpu::mean(ctx, q);
            MeanResult c = cpu::mean<float>(q);
            double d = quatvk_test::rotationDistance(g.q, c.q);
            // meanGroups: the set as one group, and next to small groups (the CLI's path).
            const std::uint32_t nn = std::uint32_t(n);
            std::vector<std::uint32_t> off{0, 3, nn / 2, nn - 5000, nn};
            std::vector<MeanResult> gg(4), cg(4);
            gpu::meanGroups(ctx, q, off, gg);
            cpu::meanGroups<float>(q, off, cg);
            std::vector<std::uint32_t> one{0, nn};
            std::vector<MeanResult> g1(1);
            gpu::meanGroups(ctx, q, one, g1);
            double dg = quatvk_test::rotationDistance(g1[0].q, c.q);
            for (int k = 0; k < 4; ++k) dg = std::max(dg, quatvk_test::rotationDistance(gg[k].q, cg[k].q));
            std::printf("mean gpu vs cpu, %zu noisy rotations: mean %.3g rad, meanGroups %.3g rad (gap %.3g)\n", n, d,
                        dg, (c.eigenvalues[0] - c.eigenvalues[1]) / c.eigenvalues[0]);
            CHECK(d <= kAlignRotationTol);
            CHECK(dg <= kAlignRotationTol);
        }
    std::vector<Quat> same(300000, Quat{0.1f, 0.2f, 0.3f, 0.927361849f});
    MeanResult g = gpu::mean(ctx, same), c = cpu::mean<float>(same);
    std::vector<std::uint32_t> one{0, 300000};
    std::vector<MeanResult> g1(1);
    gpu::meanGroups(ctx, same, one, g1);
    std::printf("mean gpu vs cpu, 300000 identical: mean %.3g rad, meanGroups %.3g rad\n",
                quatvk_test::rotationDistance(g.q, c.q), quatvk_test::rotationDistance(g1[0].q, c.q));
    CHECK(quatvk_test::rotationDistance(g.q, c.q) <= kAlignRotationTol);
    CHECK(quatvk_test::rotationDistance(g1[0].q, c.q) <= kAlignRotationTol);
}

TEST_CASE("alignGroups gpu: one group of 1M points as accurate as align", "[gpu][align][large]") {
    auto& ctx = quatvk_test::gpu();
    const std::size_t n = 1000000;
    std::mt19937_64 rng(77);
    std::normal_distribution<double> g(0, 1);
    const Quatd q = quatvk_test::axisAngle(1, 2, 3, 0.7);
    std::vector<Vec3> a(n), b(n);
    for (std::size_t i = 0; i < n; ++i) {
        Vec3d p{g(rng) * 3 + 100, g(rng) + 50, g(rng) * 0.5 - 20};
        // b = R p + t + noise
        Quatd pq{p.x, p.y, p.z, 0};
        auto mul = [](const Quatd& x, const Quatd& y) {
            return Quatd{x.w * y.x + x.x * y.w + x.y * y.z - x.z * y.y, x.w * y.y - x.x * y.z + x.y * y.w + x.z * y.x,
                         x.w * y.z + x.x * y.y - x.y * y.x + x.z * y.w, x.w * y.w - x.x * y.x - x.y * y.y - x.z * y.z};
        };
        Quatd r = mul(mul(q, pq), Quatd{-q.x, -q.y, -q.z, q.w});
        a[i] = {float(p.x), float(p.y), float(p.z)};
        b[i] = {float(r.x + 5 + 0.05 * g(rng)), float(r.y - 7 + 0.05 * g(rng)), float(r.z + 1 + 0.05 * g(rng))};
    }
    std::vector<std::uint32_t> off{0, std::uint32_t(n)};
    std::vector<AlignResult> gg(1), cg(1);
    gpu::alignGroups(ctx, a, b, off, gg);
    cpu::alignGroups<float>(a, b, off, cg);
    AlignResult g1 = gpu::align(ctx, a, b);
    double dg = quatvk_test::rotationDistance(gg[0].q, cg[0].q), d1 = quatvk_test::rotationDistance(g1.q, cg[0].q);
    std::printf("alignGroups gpu vs cpu, one group of 1M points: %.3g rad (align: %.3g rad)\n", dg, d1);
    CHECK(dg <= kAlignRotationTol);
    CHECK(d1 <= kAlignRotationTol);
}
