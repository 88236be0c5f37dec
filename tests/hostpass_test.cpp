// Work moved off the host passes, results bitwise the same: the covariance information of the
// grouped Horn finish formed in the vector lanes (host/src/solve/finish_batch.cpp) against
// prepareCovariance on the group's sums (what the finish did before, after the lanes).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "solve/covariance.hpp"
#include "solve/finish.hpp"

using quatvk::AlignResult;
namespace solve = quatvk::solve;

namespace {

constexpr std::size_t kF = solve::kHornGroupPartialFloats;

/// A grouped partial (device layout) of n random points a -> b = s R a + t + noise about the
/// origins oa, ob: means relative to them, sums about the means (double, then float32).
void randomPartial(float* p, std::mt19937_64& rng, int n, const double oa[3], const double ob[3]) {
    std::normal_distribution<double> g(0, 1);
    std::uniform_real_distribution<double> u(-1, 1);
    double q[4] = {g(rng), g(rng), g(rng), g(rng)};
    const double qn = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (double& v : q) v /= qn;
    const double x = q[0], y = q[1], z = q[2], w = q[3];
    const double R[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
                         2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                         2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)};
    const double spread = std::exp(3 * u(rng)), sc = std::exp(u(rng)), noise = 1e-3 * spread * (1 + u(rng));
    const double t[3] = {5 * u(rng), 5 * u(rng), 5 * u(rng)};
    std::vector<double> a(3 * std::size_t(n)), b(3 * std::size_t(n)), wt(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
        wt[std::size_t(i)] = 0.5 + std::fabs(u(rng));
        for (int k = 0; k < 3; ++k) a[3 * std::size_t(i) + std::size_t(k)] = spread * g(rng) + 2 * u(rng);
        for (int k = 0; k < 3; ++k) {
            double v = t[k] + noise * g(rng);
            for (int j = 0; j < 3; ++j) v += sc * R[3 * k + j] * a[3 * std::size_t(i) + std::size_t(j)];
            b[3 * std::size_t(i) + std::size_t(k)] = v;
        }
    }
    double W = 0, ma[3] = {0, 0, 0}, mb[3] = {0, 0, 0};
    for (int i = 0; i < n; ++i) {
        W += wt[std::size_t(i)];
        for (int k = 0; k < 3; ++k)
            ma[k] += wt[std::size_t(i)] * a[3 * std::size_t(i) + std::size_t(k)],
                mb[k] += wt[std::size_t(i)] * b[3 * std::size_t(i) + std::size_t(k)];
    }
    for (int k = 0; k < 3; ++k) ma[k] /= W, mb[k] /= W;
    double S[9] = {}, saa = 0, sbb = 0;
    for (int i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k) {
            const double wi = wt[std::size_t(i)], da = a[3 * std::size_t(i) + std::size_t(k)] - ma[k],
                         db = b[3 * std::size_t(i) + std::size_t(k)] - mb[k];
            saa += wi * da * da;
            sbb += wi * db * db;
            for (int l = 0; l < 3; ++l) S[3 * k + l] += wi * da * (b[3 * std::size_t(i) + std::size_t(l)] - mb[l]);
        }
    std::memset(p, 0, kF * sizeof(float));
    p[0] = float(W), p[1] = float(std::min(n, 3)), p[2] = float(saa), p[3] = float(sbb);
    for (int k = 0; k < 3; ++k)
        for (int l = 0; l < 3; ++l) p[4 + 4 * k + l] = float(S[3 * k + l]);
    p[7] = float(saa + sbb);  // raw: no cancellation
    for (int k = 0; k < 3; ++k) p[16 + k] = float(ma[k] - oa[k]), p[20 + k] = float(mb[k] - ob[k]);
}

bool sameDouble(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

}  // namespace

TEST_CASE("hostpass: the grouped finish forms the covariance information in its lanes, bitwise as before",
          "[cpu][align]") {
    std::mt19937_64 rng(97);
    std::uniform_real_distribution<double> u(-1, 1);
    constexpr std::size_t G = 4003;  // not a multiple of 4: a tail batch of 3
    std::vector<float> parts(G * kF);
    std::vector<quatvk::Vec3> a(G), b(G);
    std::vector<std::uint32_t> offsets(G + 1);
    for (std::size_t g = 0; g < G; ++g) {
        const double oa[3] = {100 * u(rng), 100 * u(rng), 100 * u(rng)}, ob[3] = {100 * u(rng), u(rng), 0};
        a[g] = {float(oa[0]), float(oa[1]), float(oa[2])};
        b[g] = {float(ob[0]), float(ob[1]), float(ob[2])};
        const double fa[3] = {a[g].x, a[g].y, a[g].z}, fb[3] = {b[g].x, b[g].y, b[g].z};
        randomPartial(parts.data() + g * kF, rng, 3 + int(g % 17), fa, fb);
        offsets[g] = std::uint32_t(g);
    }
    offsets[G] = std::uint32_t(G);
    // The special groups go through the scalar finishAlign (its own prepareCovariance).
    parts[5 * kF + 0] = 0;                                            // no weight
    parts[9 * kF + 5] = std::numeric_limits<float>::quiet_NaN();      // non-finite sums
    parts[(G - 1) * kF + 1] = 2;                                      // two distinct points
    const solve::GroupOrigins origins{a.data(), b.data(), offsets.data()};
    std::vector<int> isas{0};
    if (solve::finishAlignGroupsHasAvx2()) isas.push_back(1);
    for (int isa : isas)
        for (int scale = 0; scale < 2; ++scale)
            for (const solve::GroupOrigins* org : {static_cast<const solve::GroupOrigins*>(nullptr), &origins}) {
                INFO("isa " << isa << " scale " << scale << " origins " << (org != nullptr));
                std::vector<AlignResult> out(G);
                solve::finishAlignGroups(parts.data(), G, scale == 1, out.data(), isa, org);
                std::size_t fast = 0, checked = 0;
                for (std::size_t g = 0; g < G; ++g) {
                    // The previous finish: the lanes' fit, then prepareCovariance on the group's sums.
                    AlignResult ref = out[g];
                    int distinct = 0;
                    const quatvk::Vec3d oa = org ? org->originA(g) : quatvk::Vec3d{0, 0, 0};
                    const quatvk::Vec3d ob = org ? org->originB(g) : quatvk::Vec3d{0, 0, 0};
                    const solve::HornSums s = solve::groupSums(parts.data() + g * kF, distinct, oa, ob);
                    if (out[g].flags == 0) ++fast;
                    solve::prepareCovariance(s, ref);
                    bool same = true;
                    for (int k = 0; k < 12; ++k) same = same && sameDouble(out[g].covariance[k], ref.covariance[k]);
                    INFO("group " << g);
                    CHECK(same);
                    ++checked;
                }
                CHECK(checked == G);
                CHECK(fast > G - 10);  // nearly all took the lanes
                CHECK(out[5].flags != 0);
                CHECK(out[9].flags != 0);
                CHECK(out[G - 1].flags != 0);
                CHECK(std::isnan(out[9].covariance[0]));
            }
}
