// Weights of any finite positive size for align / alignGroups / mean / meanGroups on the GPU:
// subnormal (1e-45), tiny, huge (3e38) and mixed per group, against the double
// CPU reference. The device sums in float32; the host scales each problem's weights by a power of
// two first (ops/reduce.cpp, scaleWeights), so the answers mean the same.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include "quatvk/align.hpp"
#include "quatvk/cpu.hpp"
#include "support.hpp"

using namespace quatvk;
using quatvk_test::rotationDistance;

namespace {

struct Data {
    std::vector<Vec3> a, b;
    std::vector<Quat> q;
    std::vector<std::uint32_t> off{0};
    std::vector<float> w;
};

/// Groups of `sizes` points (b = R a + t + noise) and noisy rotation clusters; weights of group g
/// are scales[g] * (1 + u) with u in [0, 1) (or exactly scales[g] where exact).
Data make(const std::vector<std::uint32_t>& sizes, const std::vector<float>& scales, bool exact) {
    Data d;
    std::mt19937_64 rng(1234);
    std::normal_distribution<double> g(0, 1);
    std::uniform_real_distribution<float> u(0, 1);
    for (std::size_t k = 0; k < sizes.size(); ++k) {
        Quatd r = quatvk_test::axisAngle(g(rng), g(rng), g(rng), 0.3 + 0.2 * double(k));
        for (std::uint32_t i = 0; i < sizes[k]; ++i) {
            Vec3d p{g(rng) * 2, g(rng), g(rng) * 0.5};
            double c[3][3] = {
                {1 - 2 * (r.y * r.y + r.z * r.z), 2 * (r.x * r.y - r.z * r.w), 2 * (r.x * r.z + r.y * r.w)},
                {2 * (r.x * r.y + r.z * r.w), 1 - 2 * (r.x * r.x + r.z * r.z), 2 * (r.y * r.z - r.x * r.w)},
                {2 * (r.x * r.z - r.y * r.w), 2 * (r.y * r.z + r.x * r.w), 1 - 2 * (r.x * r.x + r.y * r.y)}};
            d.a.push_back({float(p.x), float(p.y), float(p.z)});
            d.b.push_back({float(c[0][0] * p.x + c[0][1] * p.y + c[0][2] * p.z + 1 + 0.01 * g(rng)),
                           float(c[1][0] * p.x + c[1][1] * p.y + c[1][2] * p.z - 2 + 0.01 * g(rng)),
                           float(c[2][0] * p.x + c[2][1] * p.y + c[2][2] * p.z + 3 + 0.01 * g(rng))});
            Quatd e = quatvk_test::axisAngle(g(rng), g(rng), g(rng), 0.3 * std::fabs(g(rng)));
            Quatd m{r.w * e.x + r.x * e.w + r.y * e.z - r.z * e.y, r.w * e.y - r.x * e.z + r.y * e.w + r.z * e.x,
                    r.w * e.z + r.x * e.y - r.y * e.x + r.z * e.w, r.w * e.w - r.x * e.x - r.y * e.y - r.z * e.z};
            d.q.push_back(quatvk_test::toF(m));
            d.w.push_back(exact ? scales[k] : float(double(scales[k]) * (1.0 + u(rng))));
        }
        d.off.push_back(std::uint32_t(d.a.size()));
    }
    return d;
}

/// rmsdTol: relative; the rmsd from the first pass's sums alone (rmsdPass = false) is coarse by
/// design (align.hpp), so that check is looser.
void checkAlign(const AlignResult& g, const AlignResult& c, double rmsdTol = 1e-4) {
    CHECK(g.flags == c.flags);
    CHECK(rotationDistance(g.q, c.q) <= kAlignRotationTol);
    CHECK(std::fabs(g.weight - c.weight) <= 1e-6 * c.weight);
    CHECK(std::fabs(g.rmsd - c.rmsd) <= rmsdTol * c.rmsd + 1e-6);
    CHECK(std::fabs(g.eigenvalues[0] - c.eigenvalues[0]) <= 1e-5 * std::fabs(c.eigenvalues[0]));
}

void checkMean(const MeanResult& g, const MeanResult& c) {
    CHECK(g.flags == c.flags);
    CHECK(rotationDistance(g.q, c.q) <= kAlignRotationTol);
    CHECK(std::fabs(g.weight - c.weight) <= 1e-6 * c.weight);
    CHECK(std::fabs(g.eigenvalues[0] - c.eigenvalues[0]) <= 1e-5 * c.eigenvalues[0]);
}

}  // namespace

TEST_CASE("weights gpu: subnormal, tiny and huge weights give the answer of the double reference", "[gpu][weights]") {
    auto& ctx = quatvk_test::gpu();
    for (float s : {1e-45f, 1e-40f, 1e-30f, 1e-7f, 1.0f, 1e10f, 1e30f, 3e38f}) {
        for (bool exact : {true, false}) {
            if (!exact && s > 1e38f) continue;  // 3e38 * (1 + u) overflows float
            INFO("weights " << s << (exact ? " (all equal)" : " (scaled 1..2)"));
            for (std::uint32_t n : {4u, 100u, 5000u}) {
                INFO("points " << n);
                Data d = make({n}, {s}, exact);
                checkAlign(gpu::align(ctx, d.a, d.b, d.w), cpu::align<float>(d.a, d.b, d.w));
                checkAlign(gpu::align(ctx, d.a, d.b, d.w, {true, false}),
                           cpu::align<float>(d.a, d.b, d.w, {true, false}), 5e-3);
                checkMean(gpu::mean(ctx, d.q, d.w), cpu::mean<float>(d.q, d.w));
            }
        }
    }
}

TEST_CASE("weights gpu: groups with weights of very different sizes (each scaled on its own)", "[gpu][weights]") {
    auto& ctx = quatvk_test::gpu();
    const std::vector<std::uint32_t> sizes{4, 16, 5000, 30, 3, 200};
    const std::vector<float> scales{1e-45f, 1.0f, 3e38f, 1e-30f, 1e30f, 2.5f};
    Data d = make(sizes, scales, true);
    const std::size_t G = sizes.size();
    std::vector<AlignResult> ga(G), ca(G);
    std::vector<MeanResult> gm(G), cm(G);
    gpu::alignGroups(ctx, d.a, d.b, d.off, ga, d.w);
    cpu::alignGroups<float>(d.a, d.b, d.off, ca, d.w);
    gpu::meanGroups(ctx, d.q, d.off, gm, d.w);
    cpu::meanGroups<float>(d.q, d.off, cm, d.w);
    for (std::size_t g = 0; g < G; ++g) {
        INFO("group " << g << " weights " << scales[g]);
        checkAlign(ga[g], ca[g]);
        checkMean(gm[g], cm[g]);
    }
}
