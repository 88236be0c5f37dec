// The batched host finish of grouped Horn problems (host/src/solve/finish_batch.cpp) against the
// scalar finishAlign it must reproduce: same flags, same values to rounding, the special cases
// handed to the scalar path unchanged, and results independent of how the groups are sliced.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "solve/finish.hpp"
#include "support.hpp"

using quatvk::AlignResult;
namespace solve = quatvk::solve;

namespace {

using quatvk_test::sameBits;

constexpr std::size_t kF = solve::kHornGroupPartialFloats;

/// The grouped partial (device layout) of points a -> b = R a + t (+ noise), centred in double.
void makePartial(float* p, std::mt19937_64& rng, int n, double noise, double spread, bool flat = false) {
    std::normal_distribution<double> g(0, 1);
    const double c = std::cos(0.7), s = std::sin(0.7);
    std::vector<double> a(3 * std::size_t(n)), b(3 * std::size_t(n));
    for (int i = 0; i < n; ++i) {
        double x = spread * g(rng), y = spread * g(rng), z = flat ? 0.0 : spread * g(rng);
        a[3 * i] = x, a[3 * i + 1] = y, a[3 * i + 2] = z;
        b[3 * i] = c * x - s * y + 1 + noise * g(rng);
        b[3 * i + 1] = s * x + c * y - 2 + noise * g(rng);
        b[3 * i + 2] = z + 3 + noise * g(rng);
    }
    double ma[3] = {0, 0, 0}, mb[3] = {0, 0, 0};
    for (int i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k) ma[k] += a[3 * i + k] / n, mb[k] += b[3 * i + k] / n;
    double S[9] = {}, saa = 0, sbb = 0;
    for (int i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k) {
            saa += (a[3 * i + k] - ma[k]) * (a[3 * i + k] - ma[k]);
            sbb += (b[3 * i + k] - mb[k]) * (b[3 * i + k] - mb[k]);
            for (int l = 0; l < 3; ++l) S[3 * k + l] += (a[3 * i + k] - ma[k]) * (b[3 * i + l] - mb[l]);
        }
    std::memset(p, 0, kF * sizeof(float));
    p[0] = float(n), p[1] = float(std::min(n, 3)), p[2] = float(saa), p[3] = float(sbb);
    for (int k = 0; k < 3; ++k)
        for (int l = 0; l < 3; ++l) p[4 + 4 * k + l] = float(S[3 * k + l]);
    for (int k = 0; k < 3; ++k) p[16 + k] = float(ma[k]), p[20 + k] = float(mb[k]);
}

AlignResult scalar(const float* p, bool scale) {
    int distinct = 0;
    const solve::HornSums s = solve::groupSums(p, distinct);
    return solve::finishAlign(s, scale, distinct < 3, true);
}

/// The largest difference, each quantity on its own scale: q and the matrix absolute, the
/// translation and scale relative, the eigenvalues relative to the largest, and the rmsd through
/// rmsd^2 relative to the spread (it comes from the cancellation Sbb - 2 s lambda + s^2 Saa).
double maxDiff(const AlignResult& x, const AlignResult& y) {
    double d = 0;
    auto put = [&d](double a, double b, double scale) {
        if (!(std::isnan(a) && std::isnan(b))) d = std::max(d, std::fabs(a - b) / scale);
    };
    put(x.q.x, y.q.x, 1), put(x.q.y, y.q.y, 1), put(x.q.z, y.q.z, 1), put(x.q.w, y.q.w, 1);
    for (int k = 0; k < 9; ++k) put(x.matrix.m[k], y.matrix.m[k], 1);
    const double t =
        std::max({1.0, std::fabs(y.translation.x), std::fabs(y.translation.y), std::fabs(y.translation.z)});
    put(x.translation.x, y.translation.x, t), put(x.translation.y, y.translation.y, t),
        put(x.translation.z, y.translation.z, t);
    put(x.scale, y.scale, std::max(1.0, std::fabs(y.scale)));
    const double e = std::max(1.0, std::fabs(y.eigenvalues[0]));
    for (int k = 0; k < 4; ++k) put(x.eigenvalues[k], y.eigenvalues[k], e);
    put(x.rmsd * x.rmsd, y.rmsd * y.rmsd, e / std::max(1.0, y.weight));
    put(x.weight, y.weight, 1);
    return d;
}

}  // namespace

TEST_CASE("finishAlignGroups: the vector lanes reproduce finishAlign, special cases included", "[cpu][align]") {
    std::mt19937_64 rng(11);
    std::vector<float> parts;
    auto add = [&]() -> float* {
        parts.resize(parts.size() + kF);
        return parts.data() + parts.size() - kF;
    };
    for (int i = 0; i < 40; ++i) makePartial(add(), rng, 3 + i % 20, i % 3 ? 1e-3 : 0.0, i % 2 ? 1.0 : 250.0);
    makePartial(add(), rng, 10, 0.0, 1.0, true);  // flat points: a unique rotation still
    makePartial(add(), rng, 2, 0.0, 1.0);         // 2 points: few, degenerate
    float* p = add();
    makePartial(p, rng, 8, 0.0, 1.0);
    p[1] = 2;  // the device found 2 distinct points
    p = add();
    makePartial(p, rng, 8, 0.0, 1.0);
    p[0] = 0;  // no weight
    p = add();
    makePartial(p, rng, 8, 0.0, 1.0);
    p[5] = std::numeric_limits<float>::quiet_NaN();  // non-finite sums
    p = add();
    makePartial(p, rng, 8, 0.0, 1.0);
    p[20] = std::numeric_limits<float>::infinity();  // non-finite mean
    p = add();
    makePartial(p, rng, 8, 0.0, 1.0);
    for (int k = 2; k < 16; ++k) p[k] = 0;  // zero spread
    p = add();
    makePartial(p, rng, 8, 0.0, 1.0);
    for (int k = 4; k < 16; ++k) p[k] = 0;  // no cross-covariance: every rotation ties
    // 180 degrees about x (w = 0: the canonical sign's tie rule), S = diag(1, -1, -1).
    p = add();
    std::memset(p, 0, kF * sizeof(float));
    p[0] = 4, p[1] = 3, p[2] = 3, p[3] = 3, p[4] = 1, p[9] = -1, p[14] = -1;
    const std::size_t G = parts.size() / kF;
    // Both builds of the lanes: the baseline one (SSE2 pairs on x86-64) and AVX2 where the CPU has it.
    std::vector<int> isas{0};
    if (solve::finishAlignGroupsHasAvx2()) isas.push_back(1);
    for (int isa : isas)
        for (int scale = 0; scale < 2; ++scale) {
            INFO("isa " << isa);
            std::vector<AlignResult> out(G), ref(G);
            solve::finishAlignGroups(parts.data(), G, scale == 1, out.data(), isa);
            std::size_t fast = 0;
            for (std::size_t g = 0; g < G; ++g) {
                ref[g] = scalar(parts.data() + g * kF, scale == 1);
                INFO("group " << g << " scale " << scale);
                CHECK(out[g].flags == ref[g].flags);
                CHECK(maxDiff(out[g], ref[g]) < 1e-12);
                if (!sameBits(out[g], ref[g])) ++fast;
            }
            // Most sound groups take the vector path (bits may differ from the scalar rounding there).
            CHECK(fast > 0);
            CHECK(ref[40].flags == 0);                                       // flat
            for (std::size_t g = 41; g < 48; ++g) CHECK(ref[g].flags != 0);  // the special ones, flagged by finishAlign
            CHECK(ref[48].flags == 0);                                       // the 180 degree turn: w = 0, x > 0
            CHECK(ref[48].q.w == 0.0);
            CHECK(ref[48].q.x == Approx(1.0));
            for (std::size_t g = 41; g < G; ++g) CHECK(sameBits(out[g], ref[g]));  // the scalar path itself
            // Any slicing (threads, counts not a multiple of 4): bitwise the same results.
            for (std::size_t cut : {std::size_t(1), std::size_t(3), std::size_t(5), std::size_t(22)}) {
                std::vector<AlignResult> sliced(G);
                solve::finishAlignGroups(parts.data(), cut, scale == 1, sliced.data(), isa);
                solve::finishAlignGroups(parts.data() + cut * kF, G - cut, scale == 1, sliced.data() + cut, isa);
                for (std::size_t g = 0; g < G; ++g) CHECK(sameBits(sliced[g], out[g]));
            }
        }
}

TEST_CASE("finishMeanGroups: the vector lanes reproduce finishMean, special cases included", "[cpu][mean]") {
    constexpr std::size_t kM = solve::kMeanPartialFloats;
    std::mt19937_64 rng(23);
    std::normal_distribution<double> g(0, 1);
    std::vector<float> parts;
    std::vector<std::uint32_t> offsets{0};
    // The device's partial of n quaternions about a random centre, spread `spread` (w, then
    // sum w q_i q_j: xx xy xz xw yy yz yw zz zw ww), either sign at random.
    auto add = [&](int n, double spread, double weight = 1.0) -> float* {
        double c[4], cn = 0;
        for (double& e : c) e = g(rng), cn += e * e;
        double m[10] = {}, w = 0;
        for (int i = 0; i < n; ++i) {
            double q[4], qn = 0;
            for (int k = 0; k < 4; ++k) q[k] = c[k] / std::sqrt(cn) + spread * g(rng), qn += q[k] * q[k];
            for (double& e : q) e /= std::sqrt(qn) * (rng() & 1 ? -1 : 1);
            for (int a = 0, k = 0; a < 4; ++a)
                for (int b = a; b < 4; ++b) m[k++] += weight * q[a] * q[b];
            w += weight;
        }
        parts.resize(parts.size() + kM, 0.0f);
        float* p = parts.data() + parts.size() - kM;
        p[0] = float(w);
        for (int k = 0; k < 10; ++k) p[1 + k] = float(m[k]);
        offsets.push_back(offsets.back() + std::uint32_t(n));
        return p;
    };
    for (int i = 0; i < 60; ++i) add(1 + i % 17, i % 3 ? 0.05 : 0.4, i % 4 ? 1.0 : 250.0);
    add(1, 0.0);  // one quaternion: M has rank 1, still unique
    float* p = add(8, 0.1);
    offsets.back() = offsets[offsets.size() - 2];  // no quaternions (count 0): flagged
    p = add(8, 0.1);
    p[0] = 0;  // no weight
    p = add(8, 0.1);
    p[3] = std::numeric_limits<float>::quiet_NaN();  // non-finite sums
    p = add(8, 0.1);
    for (int k = 1; k < 11; ++k) p[k] = 0;  // zero M: every rotation ties
    p = add(2, 0.0);
    const float half[10] = {0.5f, 0, 0, 0, 0, 0, 0, 0, 0, 0.5f};  // identity and 180 deg about x: a tie
    p[0] = 1;
    for (int k = 0; k < 10; ++k) p[1 + k] = half[k];
    const std::size_t G = parts.size() / kM, special = 61;
    auto scalar = [&](std::size_t i) {
        solve::MeanSums s;
        s.addPartial(parts.data() + i * kM);
        return solve::finishMean(s, offsets[i + 1] - offsets[i], true);
    };
    auto diff = [](const quatvk::MeanResult& x, const quatvk::MeanResult& y) {
        double d = std::max(
            {std::fabs(x.q.x - y.q.x), std::fabs(x.q.y - y.q.y), std::fabs(x.q.z - y.q.z), std::fabs(x.q.w - y.q.w)});
        for (int k = 0; k < 4; ++k)
            d = std::max(d, std::fabs(x.eigenvalues[k] - y.eigenvalues[k]) / std::max(1.0, y.weight));
        return std::max(d, std::fabs(x.weight - y.weight));
    };
    for (int isa : {0, 1}) {
        INFO("isa " << isa);
        std::vector<quatvk::MeanResult> out(G);
        solve::finishMeanGroups(parts.data(), offsets.data(), G, out.data(), isa);
        std::size_t lanes = 0;
        for (std::size_t i = 0; i < G; ++i) {
            const quatvk::MeanResult ref = scalar(i);
            INFO("group " << i);
            CHECK(out[i].flags == ref.flags);
            CHECK(diff(out[i], ref) < 1e-12);
            if (!sameBits(out[i], ref)) ++lanes;
            if (i >= special) CHECK(sameBits(out[i], ref));  // handed to the scalar path itself
            if (i < special) CHECK(ref.flags == 0);
            if (i > special) CHECK(ref.flags != 0);
        }
        CHECK(lanes > 0);  // most sound groups take the vector path (bits may differ there)
        for (std::size_t cut : {std::size_t(1), std::size_t(3), std::size_t(6), std::size_t(33)}) {
            std::vector<quatvk::MeanResult> sliced(G);
            solve::finishMeanGroups(parts.data(), offsets.data(), cut, sliced.data(), isa);
            solve::finishMeanGroups(parts.data() + cut * kM, offsets.data() + cut, G - cut, sliced.data() + cut, isa);
            for (std::size_t i = 0; i < G; ++i) CHECK(sameBits(sliced[i], out[i]));
        }
    }
}
