// Robust alignment by IRLS (quatvk/align_robust.hpp): groups of 16 points with a quarter of gross
// outliers, every loss on both paths, robust = none bit for bit the plain call, GPU against the
// CPU reference, the covariance of a fit with outliers, the per-point outputs, bad input and flags.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>
#include "quatvk/errors.hpp"

#include "lib/cases.hpp"
#include "quatvk/align_robust.hpp"
#include "support.hpp"

using namespace quatvk;

namespace {

constexpr double kNoise = 0.01;

struct Data {
    std::vector<Vec3> a, b;
    std::vector<std::uint32_t> offsets{0};
    std::vector<Quatd> truth;
    std::vector<char> outlier;
};

Quatd randomQuat(std::mt19937& rng) {
    std::normal_distribution<double> n(0, 1);
    Quatd q{n(rng), n(rng), n(rng), n(rng)};
    const double l = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
    q = {q.x / l, q.y / l, q.z / l, q.w / l};
    if (q.w < 0) q = {-q.x, -q.y, -q.z, -q.w};
    return q;
}

Vec3d rotate(const Quatd& q, const Vec3d& p) {
    const double x = q.x, y = q.y, z = q.z, w = q.w;
    const double m[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - z * w),     2 * (x * z + y * w),
                         2 * (x * y + z * w),     1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                         2 * (x * z - y * w),     2 * (y * z + x * w),     1 - 2 * (x * x + y * y)};
    return {m[0] * p.x + m[1] * p.y + m[2] * p.z, m[3] * p.x + m[4] * p.y + m[5] * p.z,
            m[6] * p.x + m[7] * p.y + m[8] * p.z};
}

/// G groups of n points (spread ~1 about a random centre, noise kNoise), `bad` of each replaced by
/// gross outliers (targets 5 to 10 away).
Data makeData(std::size_t G, std::size_t n = 16, std::size_t bad = 4, unsigned seed = 7) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1);
    std::normal_distribution<double> e(0, kNoise);
    Data d;
    for (std::size_t g = 0; g < G; ++g) {
        const Quatd q = randomQuat(rng);
        const Vec3d t{5 * u(rng), 5 * u(rng), 5 * u(rng)};
        d.truth.push_back(q);
        for (std::size_t i = 0; i < n; ++i) {
            const Vec3d p{u(rng), u(rng), u(rng)};
            Vec3d r = rotate(q, p);
            r = {r.x + t.x + e(rng), r.y + t.y + e(rng), r.z + t.z + e(rng)};
            const bool out = i % (n / (bad ? bad : n)) == 1 && bad;
            if (out) {
                Vec3d dir{u(rng), u(rng), u(rng)};
                const double l = std::sqrt(dir.x * dir.x + dir.y * dir.y + dir.z * dir.z) + 1e-9;
                const double k = (5 + 5 * (u(rng) + 1) / 2) / l;
                r = {r.x + k * dir.x, r.y + k * dir.y, r.z + k * dir.z};
            }
            d.a.push_back({float(p.x), float(p.y), float(p.z)});
            d.b.push_back({float(r.x), float(r.y), float(r.z)});
            d.outlier.push_back(out);
        }
        d.offsets.push_back(std::uint32_t(d.a.size()));
    }
    return d;
}

double angle(const Quatd& p, const Quatd& q) {
    const double d = std::fabs(p.x * q.x + p.y * q.y + p.z * q.z + p.w * q.w);
    return 2 * std::acos(std::min(1.0, d));
}

bool sameBits(const AlignResult& x, const AlignResult& y) {
    return std::memcmp(&x.q, &y.q, sizeof x.q) == 0 && std::memcmp(&x.matrix, &y.matrix, sizeof x.matrix) == 0 &&
           std::memcmp(&x.translation, &y.translation, sizeof x.translation) == 0 &&
           std::memcmp(&x.scale, &y.scale, sizeof x.scale) == 0 && std::memcmp(&x.rmsd, &y.rmsd, sizeof x.rmsd) == 0 &&
           std::memcmp(x.eigenvalues, y.eigenvalues, sizeof x.eigenvalues) == 0 &&
           std::memcmp(&x.weight, &y.weight, sizeof x.weight) == 0 && x.flags == y.flags &&
           std::memcmp(x.covariance, y.covariance, sizeof x.covariance) == 0;
}

constexpr RobustLoss kLosses[] = {RobustLoss::huber, RobustLoss::cauchy, RobustLoss::gemanMcClure, RobustLoss::tls};

constexpr double kThreshold = 0.05;  // 5 sigma

/// Huber's influence stays bounded, not zero: with a quarter of outliers its bias is a few c over
/// the spread (about 0.035 rad at c = 5 sigma); the redescending losses reach the inlier-only noise.
double boundOf(RobustLoss l) { return l == RobustLoss::huber ? 0.06 : 0.02; }

RobustOptions opts(RobustLoss l, std::optional<double> thr = kThreshold) {
    RobustOptions o;
    o.loss = l;
    o.threshold = thr;
    return o;
}

/// Robust groups on either path.
std::vector<AlignResult> run(bool onGpu, const Data& d, RobustOptions o, std::vector<double>* w = nullptr,
                             std::vector<std::uint8_t>* in = nullptr, AlignOptions ao = {}) {
    std::vector<AlignResult> out(d.offsets.size() - 1);
    std::vector<double> ws(d.a.size());
    std::vector<std::uint8_t> is(d.a.size());
    if (onGpu) gpu::alignGroupsRobust(quatvk_test::gpu(), d.a, d.b, d.offsets, out, {}, ao, o, ws, is);
    else cpu::alignGroupsRobust<float>(d.a, d.b, d.offsets, out, {}, ao, o, ws, is);
    if (w) *w = ws;
    if (in) *in = is;
    return out;
}

void checkAccurate(const Data& d, const std::vector<AlignResult>& r, double bound) {
    for (std::size_t g = 0; g < r.size(); ++g) {
        INFO("group " << g);
        CHECK(r[g].flags == 0);
        CHECK(angle(r[g].q, d.truth[g]) < bound);
    }
}

}  // namespace

TEST_CASE("align robust: the plain fit is far off, every loss within the noise (CPU)", "[cpu][align]") {
    const Data d = makeData(40);
    std::vector<AlignResult> plain(40);
    cpu::alignGroups<float>(d.a, d.b, d.offsets, plain, {});
    double worst = 0;
    for (std::size_t g = 0; g < 40; ++g) worst = std::max(worst, angle(plain[g].q, d.truth[g]));
    CHECK(worst > 0.1);
    for (RobustLoss l : kLosses) {
        INFO("loss " << int(l));
        checkAccurate(d, run(false, d, opts(l)), boundOf(l));
    }
    // The threshold estimated from the plain fit's residuals (k * 1.4826 * MAD): with outliers this
    // gross the plain fit's MAD is large; Geman-McClure still recovers every group.
    checkAccurate(d, run(false, d, opts(RobustLoss::gemanMcClure, std::nullopt)), 0.02);
    for (RobustLoss l : kLosses) {
        const auto r = run(false, d, opts(l, std::nullopt));
        for (const AlignResult& x : r) CHECK(std::isfinite(x.q.x + x.q.y + x.q.z + x.q.w));
    }
}

TEST_CASE("align robust gpu: every loss within the noise, within the contract of the CPU", "[gpu][align]") {
    const Data d = makeData(64 * 3 + 5);  // not a multiple of the workgroup size
    for (RobustLoss l : kLosses) {
        INFO("loss " << int(l));
        std::vector<double> gw, cw;
        std::vector<std::uint8_t> gi, ci;
        const auto g = run(true, d, opts(l), &gw, &gi);
        const auto c = run(false, d, opts(l), &cw, &ci);
        checkAccurate(d, g, boundOf(l));
        for (std::size_t k = 0; k < g.size(); ++k) {
            INFO("group " << k);
            CHECK(g[k].flags == c[k].flags);
            CHECK(angle(g[k].q, c[k].q) < 2e-5);
            CHECK(std::fabs(g[k].rmsd - c[k].rmsd) <= 1e-4 * c[k].rmsd + 1e-6);
        }
        std::size_t differ = 0;
        for (std::size_t i = 0; i < gi.size(); ++i) differ += gi[i] != ci[i];
        CHECK(differ <= gi.size() / 1000);
    }
    // the estimated threshold on the device too
    const auto g = run(true, d, opts(RobustLoss::gemanMcClure, std::nullopt));
    const auto c = run(false, d, opts(RobustLoss::gemanMcClure, std::nullopt));
    checkAccurate(d, g, 0.02);
    for (std::size_t k = 0; k < g.size(); ++k) CHECK(angle(g[k].q, c[k].q) < 2e-5);
}

TEST_CASE("align robust: tls from a warm start keeps groups with a quarter of outliers", "[cpu][gpu][align]") {
    const Data d = makeData(300, 16, 4, 11);
    checkAccurate(d, run(false, d, opts(RobustLoss::tls)), 0.02);
    checkAccurate(d, run(true, d, opts(RobustLoss::tls)), 0.02);
}

TEST_CASE("align robust: none is the plain call bit for bit", "[cpu][gpu][align]") {
    const Data d = makeData(70);
    for (bool scale : {false, true}) {
        AlignOptions ao;
        ao.scale = scale;
        std::vector<AlignResult> pc(70), pg(70);
        cpu::alignGroups<float>(d.a, d.b, d.offsets, pc, {}, ao);
        gpu::alignGroups(quatvk_test::gpu(), d.a, d.b, d.offsets, pg, {}, ao);
        std::vector<double> w;
        std::vector<std::uint8_t> in;
        const auto rc = run(false, d, opts(RobustLoss::none), &w, &in, ao);
        const auto rg = run(true, d, opts(RobustLoss::none), nullptr, nullptr, ao);
        for (std::size_t g = 0; g < 70; ++g) {
            CHECK(sameBits(rc[g], pc[g]));
            CHECK(sameBits(rg[g], pg[g]));
        }
        for (std::size_t i = 0; i < w.size(); ++i) CHECK((w[i] == 1.0 && in[i] == 1));
        const std::span<const Vec3> a(d.a.data(), 16), b(d.b.data(), 16);
        CHECK(sameBits(cpu::alignRobust<float>(a, b, {}, ao, opts(RobustLoss::none)), cpu::align<float>(a, b, {}, ao)));
        CHECK(sameBits(gpu::alignRobust(quatvk_test::gpu(), a, b, {}, ao, opts(RobustLoss::none)),
                       gpu::align(quatvk_test::gpu(), a, b, {}, ao)));
    }
}

TEST_CASE("align robust: covariance of a cauchy fit with outliers near the inlier-only fit's", "[cpu][gpu][align]") {
    const Data d = makeData(30, 16, 4, 5);
    Data in;  // the inliers alone
    for (std::size_t g = 0; g < 30; ++g) {
        for (std::size_t i = d.offsets[g]; i < d.offsets[g + 1]; ++i)
            if (!d.outlier[i]) in.a.push_back(d.a[i]), in.b.push_back(d.b[i]);
        in.offsets.push_back(std::uint32_t(in.a.size()));
    }
    std::vector<AlignResult> ref(30);
    cpu::alignGroups<float>(in.a, in.b, in.offsets, ref, {});
    for (RobustLoss l : {RobustLoss::cauchy, RobustLoss::gemanMcClure, RobustLoss::tls})
        for (bool onGpu : {false, true}) {
            INFO("loss " << int(l) << " gpu " << onGpu);
            const auto r = run(onGpu, d, opts(l));
            for (std::size_t g = 0; g < 30; ++g)
                for (int k = 0; k < 6; ++k) {
                    INFO("group " << g << " diagonal " << k);
                    const double ratio = r[g].covariance[7 * k] / ref[g].covariance[7 * k];
                    CHECK(ratio < 2.0);
                    CHECK(ratio > 0.5);
                }
        }
}

TEST_CASE("align robust: per-point weights and inliers", "[cpu][gpu][align]") {
    const Data d = makeData(20);
    for (bool onGpu : {false, true})
        for (RobustLoss l : kLosses) {
            INFO("loss " << int(l) << " gpu " << onGpu);
            std::vector<double> w;
            std::vector<std::uint8_t> in;
            const auto r = run(onGpu, d, opts(l), &w, &in);
            REQUIRE(w.size() == d.a.size());
            REQUIRE(in.size() == d.a.size());
            for (std::size_t i = 0; i < w.size(); ++i) {
                INFO("point " << i);
                CHECK(bool(in[i]) == !d.outlier[i]);
                if (d.outlier[i]) CHECK(w[i] < 0.05);
                else CHECK(w[i] > 0.2);
            }
            // weight: the sum of the final weights
            for (std::size_t g = 0; g < 20; ++g) {
                double s = 0;
                for (std::size_t i = d.offsets[g]; i < d.offsets[g + 1]; ++i) s += w[i];
                CHECK(std::fabs(r[g].weight - s) <= 1e-12 * s);
            }
        }
}

TEST_CASE("align robust: bad options throw", "[cpu][gpu][align]") {
    const Data d = makeData(2);
    std::vector<AlignResult> out(2);
    const double bad[] = {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()};
    for (bool onGpu : {false, true}) {
        auto call = [&](RobustOptions o) {
            if (onGpu) gpu::alignGroupsRobust(quatvk_test::gpu(), d.a, d.b, d.offsets, out, {}, {}, o);
            else cpu::alignGroupsRobust<float>(d.a, d.b, d.offsets, out, {}, {}, o);
        };
        for (double t : bad) CHECK_THROWS_AS(call(opts(RobustLoss::huber, t)), InvalidArgument);
        CHECK_THROWS_AS(call(opts(RobustLoss(9))), InvalidArgument);
        RobustOptions o = opts(RobustLoss::cauchy);
        o.maxIterations = 0;
        CHECK_THROWS_AS(call(o), InvalidArgument);
        std::vector<double> shortW(3);
        CHECK_THROWS_AS(
            onGpu ? gpu::alignGroupsRobust(quatvk_test::gpu(), d.a, d.b, d.offsets, out, {}, {},
                                           opts(RobustLoss::huber), shortW)
                  : cpu::alignGroupsRobust<float>(d.a, d.b, d.offsets, out, {}, {}, opts(RobustLoss::huber), shortW),
            InvalidArgument);
    }
    CHECK_THROWS_AS(robustLossFromName("bisquare"), InvalidArgument);
    CHECK(robustLossFromName("geman_mcclure") == RobustLoss::gemanMcClure);
}

TEST_CASE("align robust: empty groups, two points and everything rejected are flagged", "[cpu][gpu][align]") {
    Data d = makeData(3);
    // group 1 empty, group 2 two points, group 3 a normal one
    Data e;
    e.a = {d.a[0], d.a[1]};
    e.b = {d.b[0], d.b[1]};
    e.a.insert(e.a.end(), d.a.begin() + 16, d.a.begin() + 32);
    e.b.insert(e.b.end(), d.b.begin() + 16, d.b.begin() + 32);
    e.offsets = {0, 0, 2, 18};
    for (bool onGpu : {false, true})
        for (RobustLoss l : kLosses) {
            INFO("loss " << int(l) << " gpu " << onGpu);
            std::vector<double> w;
            std::vector<std::uint8_t> in;
            const auto r = run(onGpu, e, opts(l), &w, &in);
            CHECK((r[0].flags & kAlignRobustFailed));
            CHECK((r[1].flags & kAlignRobustFailed));
            CHECK(r[2].flags == 0);
            for (int k = 0; k < 2; ++k) {
                CHECK(std::isfinite(r[k].q.x + r[k].q.y + r[k].q.z + r[k].q.w));
                CHECK(r[k].q.w >= 0);
            }
            CHECK((w[0] == 0 && w[1] == 0 && in[0] == 0 && in[1] == 0));
        }
    // Every point rejected: tls at a threshold far below the noise.
    for (bool onGpu : {false, true}) {
        INFO("gpu " << onGpu);
        std::vector<double> w;
        const auto r = run(onGpu, d, opts(RobustLoss::tls, 1e-9), &w);
        std::vector<AlignResult> plain(3);
        cpu::alignGroups<float>(d.a, d.b, d.offsets, plain, {});
        for (std::size_t g = 0; g < 3; ++g) {
            CHECK((r[g].flags & kAlignRobustFailed));
            CHECK(std::isfinite(r[g].q.x + r[g].q.y + r[g].q.z + r[g].q.w));
            CHECK(angle(r[g].q, plain[g].q) < 1e-5);
        }
        for (double v : w) CHECK(v == 0);
    }
}

TEST_CASE("align robust: one problem as the groups call", "[cpu][gpu][align]") {
    const Data d = makeData(1);
    for (RobustLoss l : kLosses) {
        const auto c = cpu::alignRobust<float>(d.a, d.b, {}, {}, opts(l));
        const auto g = gpu::alignRobust(quatvk_test::gpu(), d.a, d.b, {}, {}, opts(l));
        CHECK(angle(c.q, d.truth[0]) < boundOf(l));
        CHECK(angle(g.q, c.q) < 2e-5);
    }
}

TEST_CASE("bench case align_irls: builds, checks and runs at a tiny size", "[gpu][align]") {
    quatvk::bench::Case c = quatvk::bench::makeCase("align_irls", quatvk_test::gpu(), 50);
    const quatvk::bench::CheckResult r = c.check();
    INFO(r.what);
    CHECK(r.worst <= r.tol);
    c.gpu();
    REQUIRE(c.baselines.size() == 2);
    for (auto& b : c.baselines) b.second();
}

TEST_CASE("align robust: prior weights and scale, GPU against the CPU reference", "[gpu][align]") {
    Data d = makeData(100, 16, 4, 21);
    std::vector<float> w0(d.a.size());
    for (std::size_t i = 0; i < w0.size(); ++i) w0[i] = 0.5f + float(i % 5) * 0.25f;
    for (Vec3& b : d.b) b = {1.5f * b.x, 1.5f * b.y, 1.5f * b.z};  // scale 1.5 (and the translation)
    AlignOptions ao;
    ao.scale = true;
    for (RobustLoss l : kLosses) {
        INFO("loss " << int(l));
        std::vector<AlignResult> g(100), c(100);
        std::vector<double> gw(d.a.size()), cw(d.a.size());
        gpu::alignGroupsRobust(quatvk_test::gpu(), d.a, d.b, d.offsets, g, w0, ao, opts(l, 1.5 * kThreshold), gw);
        cpu::alignGroupsRobust<float>(d.a, d.b, d.offsets, c, w0, ao, opts(l, 1.5 * kThreshold), cw);
        for (std::size_t k = 0; k < 100; ++k) {
            INFO("group " << k);
            CHECK(c[k].flags == 0);
            CHECK(g[k].flags == c[k].flags);
            CHECK(angle(c[k].q, d.truth[k]) < boundOf(l));
            CHECK(angle(g[k].q, c[k].q) < 2e-5);
            CHECK(std::fabs(c[k].scale - 1.5) < (l == RobustLoss::huber ? 0.1 : 0.03));
            CHECK(std::fabs(g[k].scale - c[k].scale) < 1e-5);
        }
        // the prior weights carry through: an inlier's weight is w0 times its factor (<= w0)
        for (std::size_t i = 0; i < d.a.size(); ++i) CHECK(cw[i] <= double(w0[i]) * (1 + 1e-12));
    }
}

TEST_CASE("align robust: a given start (as from RANSAC), tls without the warm start", "[cpu][gpu][align]") {
    const Data d = makeData(50, 16, 4, 33);
    // Start: each group's fit of its first six inliers (as a RANSAC hypothesis refit on its inliers).
    std::vector<AlignResult> start(50);
    for (std::size_t g = 0; g < 50; ++g) {
        std::vector<Vec3> a, b;
        for (std::size_t i = d.offsets[g]; i < d.offsets[g + 1] && a.size() < 6; ++i)
            if (!d.outlier[i]) a.push_back(d.a[i]), b.push_back(d.b[i]);
        start[g] = cpu::align<float>(a, b);
    }
    start[7].q = {std::nan(""), 0, 0, 1};  // not a usable fit: the plain fit instead
    RobustOptions o = opts(RobustLoss::tls);
    o.start = start;
    const auto c = run(false, d, o);
    const auto g = run(true, d, o);
    for (std::size_t k = 0; k < 50; ++k) {
        INFO("group " << k);
        CHECK(std::isfinite(c[k].q.x + c[k].q.y + c[k].q.z + c[k].q.w));
        if (k == 7) continue;  // the plain fit without the warm start may fail: only finite
        CHECK(c[k].flags == 0);
        CHECK(angle(c[k].q, d.truth[k]) < 0.02);
        CHECK(angle(g[k].q, c[k].q) < 2e-5);
    }
    // One refit from the start is already within the noise (from the plain fit it is not): the start is used.
    o.maxIterations = 1;
    const auto one = run(false, d, o);
    RobustOptions plainStart = o;
    plainStart.start = {};
    const auto fromPlain = run(false, d, plainStart);
    std::size_t far = 0;
    for (std::size_t k = 0; k < 50; ++k) {
        if (k != 7) CHECK(angle(one[k].q, d.truth[k]) < 0.02);
        far += angle(fromPlain[k].q, d.truth[k]) > 0.02;
    }
    CHECK(far > 10);
    o.start = std::span<const AlignResult>(start).first(49);
    CHECK_THROWS_AS(run(false, d, o), InvalidArgument);
    CHECK_THROWS_AS(run(true, d, o), InvalidArgument);
}
