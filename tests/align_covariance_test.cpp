// The covariance of a rigid fit (AlignResult::covariance, quatvk/align.hpp): a closed form on a
// symmetric point set, the documented formula computed directly from the points, the spread of
// repeated noisy fits, GPU against the CPU reference, and NaN with a flag where it cannot be formed.
#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "quatvk/align.hpp"
#include "solve/covariance.hpp"
#include "support.hpp"

using namespace quatvk;

namespace {

Eigen::Matrix3d cross(const Eigen::Vector3d& v) {
    Eigen::Matrix3d m;
    m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
    return m;
}

Eigen::Matrix<double, 6, 6> covOf(const AlignResult& r) {
    Eigen::Matrix<double, 6, 6> m;
    for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 6; ++j) m(i, j) = r.covariance[6 * i + j];
    return m;
}

Eigen::Matrix3d matOf(const AlignResult& r) {
    Eigen::Matrix3d m;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) m(i, j) = r.matrix(i, j);
    return m;
}

/// The documented formula straight from the points (no centring): q = s R a, u = b - t,
/// H = sum w [[(u.q) I - sym(u q^T), [q]x], [-[q]x, I]], cov = sum w |r|^2 / (3N - 6) H^-1.
Eigen::Matrix<double, 6, 6> directCov(const std::vector<Vec3d>& a, const std::vector<Vec3d>& b,
                                      const std::vector<double>& w, const AlignResult& r) {
    const Eigen::Matrix3d R = matOf(r);
    const Eigen::Vector3d t(r.translation.x, r.translation.y, r.translation.z);
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    double ss = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
        const double wi = w.empty() ? 1.0 : w[i];
        const Eigen::Vector3d q = r.scale * R * Eigen::Vector3d(a[i].x, a[i].y, a[i].z);
        const Eigen::Vector3d u = Eigen::Vector3d(b[i].x, b[i].y, b[i].z) - t;
        const Eigen::Matrix3d uq = u * q.transpose();
        H.block<3, 3>(0, 0) += wi * (u.dot(q) * Eigen::Matrix3d::Identity() - 0.5 * (uq + uq.transpose()));
        H.block<3, 3>(0, 3) += wi * cross(q);
        H.block<3, 3>(3, 0) -= wi * cross(q);
        H.block<3, 3>(3, 3) += wi * Eigen::Matrix3d::Identity();
        ss += wi * (u - q).squaredNorm();
    }
    return ss / (3.0 * double(a.size()) - 6.0) * H.inverse();
}

struct Problem {
    std::vector<Vec3d> a, b;
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
};

Problem makeProblem(std::size_t n, unsigned seed, double noise) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> g(0.0, 1.0);
    Problem p;
    p.R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, -0.5).normalized()).toRotationMatrix();
    p.t = {3, -2, 5};
    for (std::size_t i = 0; i < n; ++i) {
        Eigen::Vector3d x(2 * g(rng), 1.4 * g(rng), 0.8 * g(rng));
        x += Eigen::Vector3d(1, 0.5, -1);
        Eigen::Vector3d y = p.R * x + p.t;
        p.a.push_back({x.x(), x.y(), x.z()});
        p.b.push_back({y.x() + noise * g(rng), y.y() + noise * g(rng), y.z() + noise * g(rng)});
    }
    return p;
}

std::vector<Vec3> toFloat(const std::vector<Vec3d>& v) {
    std::vector<Vec3> f;
    for (const auto& p : v) f.push_back({float(p.x), float(p.y), float(p.z)});
    return f;
}

bool allNaN(const AlignResult& r) {
    for (double v : r.covariance)
        if (!std::isnan(v)) return false;
    return true;
}

}  // namespace

TEST_CASE("align covariance: closed form on six points on the axes", "[cpu][align]") {
    const double L = 2.0, eps = 0.01;
    std::vector<Vec3d> a, b;
    for (int k = 0; k < 3; ++k)
        for (double sgn : {1.0, -1.0}) {
            double v[3] = {0, 0, 0};
            v[k] = sgn * L;
            a.push_back({v[0], v[1], v[2]});
            b.push_back({(1 + eps) * v[0], (1 + eps) * v[1], (1 + eps) * v[2]});
        }
    AlignResult r = cpu::align<double>(a, b);
    REQUIRE(r.flags == 0);
    // R = I, t = 0, residuals eps a: sigma^2 = 6 eps^2 L^2 / 12; H = diag(4 (1 + eps) L^2 x3, 6 x3).
    const double s2 = 6 * eps * eps * L * L / 12;
    for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 6; ++j) {
            double want = i != j ? 0.0 : i < 3 ? s2 / (4 * (1 + eps) * L * L) : s2 / 6;
            INFO("i " << i << " j " << j);
            CHECK(r.covariance[6 * i + j] == Approx(want).epsilon(1e-9).margin(1e-18));
        }
    // Shifted and rotated: the direct formula (translation couples to rotation through s R abar).
    const Eigen::Matrix3d R = Eigen::AngleAxisd(0.4, Eigen::Vector3d(0, 1, 1).normalized()).toRotationMatrix();
    std::vector<Vec3d> a2, b2;
    for (std::size_t i = 0; i < a.size(); ++i) {
        Eigen::Vector3d x(a[i].x + 1, a[i].y - 2, a[i].z + 0.5), y(b[i].x, b[i].y, b[i].z);
        y = R * y + Eigen::Vector3d(4, 1, -3);
        a2.push_back({x.x(), x.y(), x.z()});
        b2.push_back({y.x(), y.y(), y.z()});
    }
    r = cpu::align<double>(a2, b2);
    REQUIRE(r.flags == 0);
    const Eigen::Matrix<double, 6, 6> want = directCov(a2, b2, {}, r), got = covOf(r);
    CHECK((got - want).norm() <= 1e-9 * want.norm());
    CHECK(got.block<3, 3>(0, 3).cwiseAbs().maxCoeff() > 0.1 * std::sqrt(got(0, 0) * got(3, 3)));  // coupled blocks
}

TEST_CASE("align covariance: the direct formula with weights and scale", "[cpu][align]") {
    Problem p = makeProblem(40, 7, 0.05);
    std::vector<double> w;
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(0.2, 3.0);
    for (std::size_t i = 0; i < p.a.size(); ++i) w.push_back(u(rng));
    for (bool scale : {false, true}) {
        AlignResult r = cpu::align<double>(p.a, p.b, w, {scale});
        REQUIRE(r.flags == 0);
        const Eigen::Matrix<double, 6, 6> want = directCov(p.a, p.b, w, r), got = covOf(r);
        CHECK((got - want).norm() <= 1e-8 * want.norm());
        // The weights' common scale does not matter.
        std::vector<double> w2 = w;
        for (double& v : w2) v *= 1000;
        AlignResult r2 = cpu::align<double>(p.a, p.b, w2, {scale});
        CHECK((covOf(r2) - got).norm() <= 1e-9 * got.norm());
    }
}

TEST_CASE("align covariance: predicts the spread of 500 noisy fits", "[cpu][align]") {
    const double noise = 0.01;
    const std::size_t n = 30;
    Problem base = makeProblem(n, 11, 0.0);
    std::mt19937 rng(12345);
    std::normal_distribution<double> g(0.0, noise);
    const int fits = 500;
    std::vector<Eigen::Matrix<double, 6, 1>> err;
    Eigen::Matrix<double, 6, 6> predicted = Eigen::Matrix<double, 6, 6>::Zero();
    for (int f = 0; f < fits; ++f) {
        std::vector<Vec3d> b = base.b;
        for (auto& v : b) v = {v.x + g(rng), v.y + g(rng), v.z + g(rng)};
        AlignResult r = cpu::align<double>(base.a, b);
        REQUIRE(r.flags == 0);
        Eigen::AngleAxisd aa(matOf(r) * base.R.transpose());
        Eigen::Matrix<double, 6, 1> e;
        e.head<3>() = aa.angle() * aa.axis();
        e.tail<3>() = Eigen::Vector3d(r.translation.x, r.translation.y, r.translation.z) - base.t;
        err.push_back(e);
        predicted += covOf(r) / fits;
    }
    Eigen::Matrix<double, 6, 6> empirical = Eigen::Matrix<double, 6, 6>::Zero();
    for (const auto& e : err) empirical += e * e.transpose() / fits;  // the true values are known: mean 0
    for (int i = 0; i < 6; ++i) {
        INFO("i " << i << " predicted " << predicted(i, i) << " empirical " << empirical(i, i));
        CHECK(empirical(i, i) == Approx(predicted(i, i)).epsilon(0.2));
    }
    // The correlation between rotation and translation (the centroid lies off the origin) too.
    const double corr = predicted(1, 3) / std::sqrt(predicted(1, 1) * predicted(3, 3));
    const double ecorr = empirical(1, 3) / std::sqrt(empirical(1, 1) * empirical(3, 3));
    INFO("correlation predicted " << corr << " empirical " << ecorr);
    CHECK(std::fabs(corr - ecorr) < 0.15);
}

TEST_CASE("align covariance: degenerate problems give NaN and a flag", "[cpu][align]") {
    std::vector<Vec3d> a = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}},
                       b = {{1, 1, 0}, {1, 2, 0}, {1, 3, 0}, {1, 4.01, 0}};
    AlignResult r = cpu::align<double>(a, b);
    CHECK((r.flags & kAlignDegenerate));
    CHECK(allNaN(r));
    r = cpu::align<double>(std::vector<Vec3d>{{0, 0, 0}, {1, 0, 0}}, std::vector<Vec3d>{{0, 0, 0}, {0, 1, 0}});
    CHECK((r.flags & kAlignFewPoints));
    CHECK(allNaN(r));
    r = cpu::align<double>(std::vector<Vec3d>{}, std::vector<Vec3d>{});
    CHECK(r.flags != 0);
    CHECK(allNaN(r));
    std::vector<double> zero(4, 0.0);
    r = cpu::align<double>(a, b, zero);
    CHECK((r.flags & kAlignBadWeight));
    CHECK(allNaN(r));
    b[1].y = std::nan("");
    r = cpu::align<double>(a, b);
    CHECK((r.flags & kAlignNonFinite));
    CHECK(allNaN(r));
    // Three points: 3N - 6 = 3 degrees of freedom, formed.
    r = cpu::align<double>(std::vector<Vec3d>{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}},
                           std::vector<Vec3d>{{0, 0, 0.01}, {1, 0, 0}, {0, 1, -0.01}});
    CHECK(r.flags == 0);
    CHECK(std::isfinite(r.covariance[0]));
    // A singular information matrix with no other flag: kAlignNoCovariance.
    AlignResult s;
    s.flags = solve::kAlignCovariancePending;
    s.rmsd = 1;
    solve::finishCovariance(s, 10);
    CHECK(s.flags == kAlignNoCovariance);
    CHECK(allNaN(s));
}

TEST_CASE("align covariance gpu: matches the CPU reference, single and grouped", "[gpu][align]") {
    auto& ctx = quatvk_test::gpu();
    Problem p = makeProblem(300, 5, 0.02);
    const std::vector<Vec3> a = toFloat(p.a), b = toFloat(p.b);
    std::vector<float> w;
    for (std::size_t i = 0; i < a.size(); ++i) w.push_back(0.5f + float(i % 7) * 0.25f);
    auto close = [](const AlignResult& g, const AlignResult& c) {
        REQUIRE(g.flags == c.flags);
        for (int i = 0; i < 6; ++i)
            for (int j = 0; j < 6; ++j) {
                const double tol = 1e-3 * std::sqrt(c.covariance[7 * i] * c.covariance[7 * j]);
                INFO("i " << i << " j " << j);
                CHECK(std::fabs(g.covariance[6 * i + j] - c.covariance[6 * i + j]) <= tol);
            }
    };
    for (bool scale : {false, true})
        for (bool weighted : {false, true}) {
            INFO("scale " << scale << " weighted " << weighted);
            std::span<const float> ws = weighted ? std::span<const float>(w) : std::span<const float>();
            AlignResult c = cpu::align<float>(a, b, ws, {scale});
            REQUIRE(c.flags == 0);
            close(gpu::align(ctx, a, b, ws, {scale}), c);
            // Groups: the problem, a degenerate one (collinear) and an empty one.
            std::vector<Vec3> ga = a, gb = b;
            std::vector<float> gw = w;
            for (int k = 0; k < 5; ++k) ga.push_back({float(k), 0, 0}), gb.push_back({0, float(k), 1}), gw.push_back(1);
            const std::vector<std::uint32_t> off = {0, 300, 305, 305};
            std::span<const float> gws = weighted ? std::span<const float>(gw) : std::span<const float>();
            std::vector<AlignResult> go(3), co(3);
            gpu::alignGroups(ctx, ga, gb, off, go, gws, {scale});
            cpu::alignGroups<float>(ga, gb, off, co, gws, {scale});
            close(go[0], c);
            close(co[0], c);
            CHECK((go[1].flags & kAlignDegenerate));
            CHECK(allNaN(go[1]));
            CHECK(allNaN(go[2]));
            CHECK(allNaN(co[1]));
        }
}

TEST_CASE("cli: align --json writes the covariance (6 rows of 6, null where not formed)", "[cli][gpu]") {
    Problem p = makeProblem(12, 9, 0.05);
    std::string a, b;
    std::vector<Vec3> fa, fb;
    for (std::size_t i = 0; i < p.a.size(); ++i) {
        char la[160], lb[160];
        std::snprintf(la, sizeof la, "%.9g,%.9g,%.9g\n", p.a[i].x, p.a[i].y, p.a[i].z);
        std::snprintf(lb, sizeof lb, "%.9g,%.9g,%.9g\n", p.b[i].x, p.b[i].y, p.b[i].z);
        a += la, b += lb;
        fa.push_back({float(p.a[i].x), float(p.a[i].y), float(p.a[i].z)});
        fb.push_back({float(p.b[i].x), float(p.b[i].y), float(p.b[i].z)});
    }
    const std::string dir = quatvk_test::tempDir("align_cov");
    quatvk_test::writeFile(dir, "a.csv", a);
    quatvk_test::writeFile(dir, "b.csv", b);
    quatvk_test::writeFile(dir, "la.csv", "0,0,0\n1,0,0\n2,0,0\n3,0,0\n");
    const AlignResult ref = cpu::align<float>(fa, fb);
    REQUIRE(ref.flags == 0);
    for (const char* device : {"--device cpu", ""}) {
        auto r =
            quatvk_test::runCli(std::string("align --src a.csv --dst b.csv --json -o out.json ") + device, "", dir);
        INFO(device << ": " << r.err);
        REQUIRE(r.rc == 0);
        const std::string json = quatvk_test::readFile(dir + "/out.json");
        const auto at = json.find("\"covariance\": [[");
        REQUIRE(at != std::string::npos);
        const auto end = json.find("]]", at);
        REQUIRE(end != std::string::npos);
        std::string body = json.substr(at + 16, end - at - 16);
        for (char& ch : body)
            if (ch == '[' || ch == ']' || ch == ',') ch = ' ';
        std::vector<double> v;
        std::istringstream in(body);
        for (double x; in >> x;) v.push_back(x);
        REQUIRE(v.size() == 36);
        for (int i = 0; i < 6; ++i)
            for (int j = 0; j < 6; ++j)
                CHECK(std::fabs(v[6 * i + j] - ref.covariance[6 * i + j]) <=
                      1e-3 * std::sqrt(ref.covariance[7 * i] * ref.covariance[7 * j]));
    }
    auto d = quatvk_test::runCli("align --src la.csv --dst la.csv --json -o line.json", "", dir);
    CHECK(d.rc == 0);  // flagged, with a warning
    const std::string json = quatvk_test::readFile(dir + "/line.json");
    CHECK_THAT(json, Catch::Contains("\"covariance\": [[null, null, null, null, null, null], [null"));
}
