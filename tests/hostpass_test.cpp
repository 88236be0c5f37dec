// Work moved off the host passes, results bitwise the same: the covariance information of the
// grouped Horn finish formed in the vector lanes (host/src/solve/finish_batch.cpp) against
// prepareCovariance on the group's sums (what the finish did before, after the lanes); SLERP's t
// scans reported by the kernel (host/src/ops/slerp_pairs.cpp) against the host's scans (the path
// that results over an input still take), errors named as the host's range check names them.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "common/checks.hpp"
#include "ops/slerp_internal.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/slerp.hpp"
#include "solve/covariance.hpp"
#include "solve/finish.hpp"
#include "support.hpp"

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
    const double R[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - z * w),     2 * (x * z + y * w),
                         2 * (x * y + z * w),     1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                         2 * (x * z - y * w),     2 * (y * z + x * w),     1 - 2 * (x * x + y * y)};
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
    parts[5 * kF + 0] = 0;                                        // no weight
    parts[9 * kF + 5] = std::numeric_limits<float>::quiet_NaN();  // non-finite sums
    parts[(G - 1) * kF + 1] = 2;                                  // two distinct points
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

namespace {

using quatvk::Quat;
using quatvk::ops::SlerpPath;

/// out = slerp / nlerp of (q0, q1, t) on the kernel-flag path (results in their own memory).
std::vector<Quat> pairs(quatvk::Context& ctx, SlerpPath p, bool nlerp, const std::vector<Quat>& q0,
                        const std::vector<Quat>& q1, const std::vector<float>& t) {
    std::vector<Quat> out(q0.size());
    quatvk::ops::slerpPairs(ctx, p, nlerp, q0, q1, t, out);
    return out;
}

/// The same on the path of the host's t scans (results over q0: the host scans t first).
std::vector<Quat> pairsHostScan(quatvk::Context& ctx, SlerpPath p, bool nlerp, const std::vector<Quat>& q0,
                                const std::vector<Quat>& q1, const std::vector<float>& t) {
    std::vector<Quat> x = q0;
    quatvk::ops::slerpPairs(ctx, p, nlerp, x, q1, t, x);
    return x;
}

bool sameQuats(const std::vector<Quat>& a, const std::vector<Quat>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Quat)) == 0;
}

/// The message of the host's range check of t (what slerp raised before for this t).
std::string hostMessage(const char* op, const std::vector<float>& t) {
    try {
        quatvk::detail::checkSlerpTimes<float>(op, std::span<const float>(t));
    } catch (const quatvk::InvalidArgument& e) {
        return e.what();
    }
    return "";
}

}  // namespace

TEST_CASE("hostpass: slerp's t scans reported by the kernel, results bitwise the host scans', errors as before",
          "[gpu][slerp]") {
    quatvk::ContextOptions o;
    o.maxBindingBytes = 4096;  // 256 quaternions per binding: many chunks
    o.maxBatchBytes = 40000;   // several batches
    quatvk::Context small = quatvk_test::makeContext(o);
    quatvk::ContextOptions s;
    s.forceStaging = true;
    s.maxBindingBytes = 4096;
    quatvk::Context staged = quatvk_test::makeContext(s);
    quatvk::Context plain = quatvk_test::makeContext({});
    const std::size_t n = 3001;  // the last chunk partial, a tail of 1 past the groups of 4
    const auto a = quatvk_test::randomQuats(n, 16), b = quatvk_test::randomQuats(n, 17);
    std::vector<float> t(n);
    for (std::size_t i = 0; i < n; ++i) t[i] = float((i * 37) % 101) / 100.0f;
    std::vector<float> ext = t;  // extrapolation in the first chunk, a later one and the tail
    ext[0] = -0.25f, ext[1234] = 1.5f, ext[n - 1] = 3.0f, ext[700] = -0.0f, ext[701] = 1.0f;
    for (quatvk::Context* ctx : {&small, &staged, &plain})
        for (SlerpPath p : {SlerpPath::fast, SlerpPath::plain})
            for (bool nlerp : {false, true}) {
                INFO((ctx == &staged  ? "staging"
                      : ctx == &small ? "small limits"
                                      : "default")
                     << " path " << int(p) << " nlerp " << nlerp);
                for (const std::vector<float>* tt : {&t, &ext}) {
                    const std::vector<Quat> got = pairs(*ctx, p, nlerp, a, b, *tt);
                    CHECK(ctx->lastInputFlag() == quatvk::InputFlag::clean);
                    CHECK(sameQuats(got, pairsHostScan(*ctx, p, nlerp, a, b, *tt)));
                }
                // The extrapolated items differ from what the interpolating kernel alone gives.
                if (!nlerp) CHECK(!sameQuats(pairs(*ctx, p, nlerp, a, b, ext), pairs(*ctx, p, nlerp, a, b, t)));
                const char* op = nlerp ? "nlerp" : "slerp";
                for (std::size_t i : {std::size_t(0), std::size_t(1234), n - 1})
                    for (float bad : {float(quatvk::kSlerpMaxT) * 1.001f, -1e30f, std::nanf(""),
                                      -std::numeric_limits<float>::infinity()}) {
                        std::vector<float> tb = ext;
                        tb[i] = bad;
                        if (i == 0) tb[2000] = 1e9f;  // two bad times: the first is named
                        const std::string want = hostMessage(op, tb);
                        INFO("bad t " << bad << " at " << i << ": " << want);
                        REQUIRE(want.find("t[" + std::to_string(i) + "]") != std::string::npos);
                        std::vector<Quat> out(n);
                        try {
                            quatvk::ops::slerpPairs(*ctx, p, nlerp, a, b, tb, out);
                            FAIL("no error");
                        } catch (const quatvk::InvalidArgument& e) {
                            CHECK(std::string(e.what()) == want);
                        }
                    }
                // kSlerpMaxT itself is allowed (extrapolated): the range test is the host's, to the bit.
                std::vector<float> edge = ext;
                edge[5] = float(quatvk::kSlerpMaxT), edge[6] = -float(quatvk::kSlerpMaxT);
                CHECK(sameQuats(pairs(*ctx, p, nlerp, a, b, edge), pairsHostScan(*ctx, p, nlerp, a, b, edge)));
            }
    // The public API: the same bits.
    std::vector<Quat> out(n);
    quatvk::gpu::slerp(plain, a, b, ext, out);
    CHECK(sameQuats(out, pairsHostScan(plain, SlerpPath::automatic, false, a, b, ext)));
}
