// SLERP and NLERP: the CPU reference against closed forms and Eigen, the GPU (both kernel variants)
// against the CPU reference, shapes, chunking, staging, the polynomial's error bound.
#include <catch2/catch.hpp>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <numbers>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "ops/slerp_internal.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/slerp.hpp"
#include "support.hpp"
#include "validate/validate_slerp.hpp"

using quatvk::Quat;
using quatvk::Quatd;
using quatvk_test::axisAngle;
using quatvk_test::toD;
using quatvk_test::toF;
namespace cpu = quatvk::cpu;
namespace gpu = quatvk::gpu;
using quatvk::ops::SlerpPath;

namespace {

using quatvk_test::kPi;

Quatd neg(const Quatd& q) { return {-q.x, -q.y, -q.z, -q.w}; }
Quatd scaled(const Quatd& q, double s) { return {q.x * s, q.y * s, q.z * s, q.w * s}; }
double dot(const Quatd& a, const Quatd& b) { return a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w; }
double norm(const Quatd& q) { return std::sqrt(dot(q, q)); }
Quatd mul(const Quatd& a, const Quatd& b) {
    return {a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y, a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
            a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w, a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z};
}
double maxDiff(const Quatd& a, const Quatd& b) {
    return std::max({std::fabs(a.x - b.x), std::fabs(a.y - b.y), std::fabs(a.z - b.z), std::fabs(a.w - b.w)});
}
template <class T> double maxDiff(const quatvk::QuatT<T>& a, const Quatd& b) { return maxDiff(toD(a), b); }

Quatd slerp1(const Quatd& a, const Quatd& b, double t) {
    Quatd o;
    double tt = t;
    cpu::slerp<double>(std::span(&a, 1), std::span(&b, 1), std::span(&tt, 1), std::span(&o, 1));
    return o;
}
Quatd nlerp1(const Quatd& a, const Quatd& b, double t) {
    Quatd o;
    double tt = t;
    cpu::nlerp<double>(std::span(&a, 1), std::span(&b, 1), std::span(&tt, 1), std::span(&o, 1));
    return o;
}

/// Max compare::slerp (or nlerp) error of a GPU result; extrapolated t scaled by max(1, |t|, |1 - t|).
double worst(const std::vector<Quat>& got, const std::vector<Quat>& q0, const std::vector<Quat>& q1,
             const std::vector<float>& t, bool nlerp = false) {
    double w = 0;
    const std::size_t n = got.size();
    for (std::size_t i = 0; i < n; ++i) {
        const Quat& a = q0[q0.size() == 1 ? 0 : i];
        const Quat& b = q1[q1.size() == 1 ? 0 : i];
        const double ti = t[t.size() == 1 ? 0 : i];
        double e = nlerp ? quatvk::compare::nlerp(got[i], toD(a), toD(b), ti)
                         : quatvk::compare::slerp(got[i], toD(a), toD(b), ti);
        e /= std::max({1.0, std::fabs(ti), std::fabs(1 - ti)});
        if (!(e <= w)) w = e;  // NaN sticks
    }
    return w;
}

std::vector<Quat> run(quatvk::Context& ctx, SlerpPath path, bool nlerp, const std::vector<Quat>& q0,
                      const std::vector<Quat>& q1, const std::vector<float>& t, gpu::SlerpWorkspace* ws = nullptr) {
    std::vector<Quat> out(std::max({q0.size(), q1.size(), t.size()}));
    quatvk::ops::slerpPairs(ctx, path, nlerp, q0, q1, t, out, ws);
    return out;
}

const SlerpPath kPaths[] = {SlerpPath::fast, SlerpPath::plain};
const char* pathName(SlerpPath p) { return p == SlerpPath::fast ? "fast (texel + u64)" : "plain (SSBO)"; }

}  // namespace

// ---- the CPU reference -------------------------------------------------------------------------------

TEST_CASE("slerp cpu: rotation about one axis, angle(t) = t * theta exactly (closed form)", "[cpu][slerp]") {
    for (double a0 : {-2.0, 0.0, 0.7})
        for (double delta : {1e-9, 1e-5, 0.3, 2.0, 3.1})
            for (double t : {0.0, 0.1, 0.25, 0.5, 0.9, 1.0, -0.5, 1.7, 4.0}) {
                Quatd q0 = axisAngle(1, -2, 0.5, a0), q1 = axisAngle(1, -2, 0.5, a0 + delta);
                Quatd want = axisAngle(1, -2, 0.5, a0 + t * delta);
                INFO("a0 " << a0 << " delta " << delta << " t " << t);
                CHECK(maxDiff(slerp1(q0, q1, t), want) < 1e-14);
            }
}

TEST_CASE("slerp cpu: agrees with Eigen's Quaterniond::slerp", "[cpu][slerp]") {
    auto a = quatvk_test::randomQuatsd(500, 11), b = quatvk_test::randomQuatsd(500, 12);
    double w = 0;
    for (std::size_t i = 0; i < a.size(); ++i)
        for (double t : {0.0, 0.3, 0.5, 0.77, 1.0}) {
            Eigen::Quaterniond ea(a[i].w, a[i].x, a[i].y, a[i].z), eb(b[i].w, b[i].x, b[i].y, b[i].z);
            Eigen::Quaterniond e = ea.slerp(t, eb);
            w = std::max(w, maxDiff(slerp1(a[i], b[i], t), Quatd{e.x(), e.y(), e.z(), e.w()}));
        }
    CHECK(w < 1e-12);
    // Eigen takes the shortest arc too: q1 and -q1 give the same result.
    Quatd q0 = axisAngle(0, 1, 0, 0.2), q1 = neg(axisAngle(1, 1, 0, 2.5));
    Eigen::Quaterniond e =
        Eigen::Quaterniond(q0.w, q0.x, q0.y, q0.z).slerp(0.4, Eigen::Quaterniond(q1.w, q1.x, q1.y, q1.z));
    CHECK(maxDiff(slerp1(q0, q1, 0.4), Quatd{e.x(), e.y(), e.z(), e.w()}) < 1e-12);
}

TEST_CASE("slerp cpu: constant angular speed, nlerp is not, except at t = 0.5", "[cpu][slerp]") {
    Quatd q0 = axisAngle(1, 2, 3, 0.3), q1 = mul(q0, axisAngle(-1, 0.5, 2, 2.8));  // 160 degrees apart
    const int steps = 10;
    std::vector<double> sl, nl;
    for (int k = 0; k < steps; ++k) {
        sl.push_back(
            quatvk_test::rotationDistance(slerp1(q0, q1, k / double(steps)), slerp1(q0, q1, (k + 1) / double(steps))));
        nl.push_back(
            quatvk_test::rotationDistance(nlerp1(q0, q1, k / double(steps)), nlerp1(q0, q1, (k + 1) / double(steps))));
    }
    for (double s : sl) CHECK(s == Approx(2.8 / steps).margin(1e-12));
    double nmin = *std::min_element(nl.begin(), nl.end()), nmax = *std::max_element(nl.begin(), nl.end());
    CHECK(nmax - nmin > 0.05);                                         // unequal steps
    CHECK(maxDiff(nlerp1(q0, q1, 0.5), slerp1(q0, q1, 0.5)) < 1e-15);  // the midpoint by symmetry
    CHECK(maxDiff(nlerp1(q0, q1, 0.25), slerp1(q0, q1, 0.25)) > 1e-3);
}

TEST_CASE("slerp cpu: 60 and 120 degrees about one axis blend to 90 degrees, not their composition", "[cpu][slerp]") {
    Quatd a = axisAngle(0, 0, 1, kPi / 3), b = axisAngle(0, 0, 1, 2 * kPi / 3);
    Quatd m = slerp1(a, b, 0.5);
    CHECK(maxDiff(m, axisAngle(0, 0, 1, kPi / 2)) < 1e-15);
    CHECK(quatvk_test::rotationDistance(m, {0, 0, 0, 1}) == Approx(kPi / 2).margin(1e-14));
    CHECK(quatvk_test::rotationDistance(mul(b, a), {0, 0, 0, 1}) == Approx(kPi).margin(1e-14));  // composition: 180
}

TEST_CASE("slerp cpu: shortest arc, 180 degrees, identical inputs, q and -q", "[cpu][slerp]") {
    Quatd q0 = axisAngle(1, 0, 0, 0.4), q1 = axisAngle(0, 1, 1, 2.0);
    // q1 and -q1 are the same rotation: the same result.
    for (double t : {0.2, 0.5, 0.9}) CHECK(maxDiff(slerp1(q0, q1, t), slerp1(q0, neg(q1), t)) < 1e-15);
    // dot < 0: the result at t = 1 is -q1.
    Quatd far = neg(mul(q0, axisAngle(0, 0, 1, 0.5)));
    REQUIRE(dot(q0, far) < 0);
    CHECK(maxDiff(slerp1(q0, far, 1.0), neg(far)) < 1e-15);
    // Exactly 180 degrees apart (dot = 0): q1 as given, never -q1 (also for a dot of -0.0).
    Quatd id{0, 0, 0, 1}, x{1, 0, 0, 0};
    CHECK(maxDiff(slerp1(id, x, 0.5), {std::sqrt(0.5), 0, 0, std::sqrt(0.5)}) < 1e-15);
    CHECK(maxDiff(slerp1(id, neg(x), 0.5), {-std::sqrt(0.5), 0, 0, std::sqrt(0.5)}) < 1e-15);
    CHECK(maxDiff(slerp1(id, x, 1.0), x) < 1e-15);
    // Identical inputs and q, -q: the constant.
    for (double t : {-1.0, 0.0, 0.3, 1.0, 2.0}) {
        CHECK(maxDiff(slerp1(q0, q0, t), q0) < 1e-15);
        CHECK(maxDiff(slerp1(q0, neg(q0), t), q0) < 1e-15);
    }
}

TEST_CASE("slerp cpu: tiny angles, t = 0 and 1, extrapolation, non-unit inputs", "[cpu][slerp]") {
    for (double angle : {1e-12, 1e-8, 1e-5, 1e-3}) {
        Quatd q0 = axisAngle(2, 1, 0, 1.0), q1 = mul(q0, axisAngle(0, 0, 1, angle));
        for (double t : {0.0, 0.3, 1.0, -2.0, 3.0}) {
            INFO("angle " << angle << " t " << t);
            CHECK(maxDiff(slerp1(q0, q1, t), mul(q0, axisAngle(0, 0, 1, t * angle))) < 1e-15);
        }
    }
    Quatd q0 = axisAngle(1, 1, 0, 0.8), q1 = axisAngle(-1, 0, 3, 1.9);
    CHECK(maxDiff(slerp1(q0, q1, 0.0), q0) == 0.0);
    CHECK(maxDiff(slerp1(q0, q1, 1.0), q1) < 1e-15);
    // Non-unit inputs are normalised: the same result, a unit quaternion.
    for (double t : {0.0, 0.4, 1.0, 1.5}) {
        Quatd r = slerp1(scaled(q0, 3.5), scaled(q1, 0.02), t);
        CHECK(maxDiff(r, slerp1(q0, q1, t)) < 1e-15);
        CHECK(norm(r) == Approx(1).margin(1e-15));
        CHECK(maxDiff(nlerp1(scaled(q0, 3.5), scaled(q1, 0.02), t), nlerp1(q0, q1, t)) < 1e-15);
    }
    // A zero quaternion gives NaNs (the CLI rejects it before).
    CHECK(std::isnan(slerp1({0, 0, 0, 0}, q1, 0.5).w));
}

TEST_CASE("slerp cpu: broadcast shapes and argument errors", "[cpu][slerp]") {
    auto a = quatvk_test::randomQuatsd(7, 3), b = quatvk_test::randomQuatsd(7, 4);
    std::vector<double> t{0.0, 0.1, 0.5, 0.6, 0.9, 1.0, 1.2};
    std::vector<Quatd> out(7);
    // One pair, many t.
    cpu::slerp<double>(std::span(a).first(1), std::span(b).first(1), t, out);
    for (std::size_t i = 0; i < 7; ++i) CHECK(maxDiff(out[i], slerp1(a[0], b[0], t[i])) == 0.0);
    // One t for all pairs.
    cpu::slerp<double>(a, b, std::span(t).subspan(2, 1), out);
    for (std::size_t i = 0; i < 7; ++i) CHECK(maxDiff(out[i], slerp1(a[i], b[i], 0.5)) == 0.0);
    // Float spans: double arithmetic, rounded once.
    std::vector<Quat> af(7), bf(7), of(7);
    std::vector<float> tf(t.begin(), t.end());
    for (std::size_t i = 0; i < 7; ++i) {
        af[i] = toF(a[i]);
        bf[i] = toF(b[i]);
    }
    cpu::slerp<float>(af, bf, tf, of);
    for (std::size_t i = 0; i < 7; ++i) CHECK(maxDiff(of[i], slerp1(toD(af[i]), toD(bf[i]), tf[i])) < 6e-8);
    // Sizes.
    std::vector<Quatd> small(3);
    CHECK_THROWS_WITH(cpu::slerp<double>(std::span(a).first(3), b, t, out),
                      Catch::Contains("q0") && Catch::Contains("3 elements"));
    CHECK_THROWS_AS(cpu::nlerp<double>(a, b, std::span(t).first(2), out), quatvk::InvalidArgument);
    CHECK_THROWS_AS(gpu::slerp(quatvk_test::gpu(), af, std::span(bf).first(2), tf, of), quatvk::InvalidArgument);
    std::vector<Quatd> none;
    cpu::slerp<double>(none, none, std::span<const double>(), none);  // N = 0
}

// ---- the polynomial ------------------------------------------------------------------------------------

TEST_CASE("slerp polynomial: the shipped coefficients approximate sin(t theta)/sin theta within 5.1e-8",
          "[cpu][slerp]") {
    // Reads the constants from shaders/slerp.glsl itself, evaluates the nested form in double on a
    // fine grid (tau in [0, 2], half angle in [0, pi/4]) and compares with the exact weights.
    std::ifstream in(std::string(QUATVK_SOURCE_DIR) + "/shaders/slerp.glsl");
    REQUIRE(in);
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string src = ss.str();
    std::map<std::string, double> c;
    std::regex re("const float QVK_SLERP_([AB][0-9]) = ([-0-9.e]+);");
    for (auto it = std::sregex_iterator(src.begin(), src.end(), re); it != std::sregex_iterator(); ++it)
        c[(*it)[1]] = double(float(std::stod((*it)[2])));
    REQUIRE(c.size() == 6);  // A1..A4, B3, B4; B1 = 4 A1 - 1 and B2 = 4 A2 are expressions
    c["B1"] = 4 * c["A1"] - 1;
    c["B2"] = 4 * c["A2"];
    auto F = [&](double tau, double u) {
        double t2 = tau * tau, acc = 1.0;
        for (int i = 4; i >= 1; --i)
            acc = 1.0 + u * (c["A" + std::to_string(i)] * t2 - c["B" + std::to_string(i)]) * acc;
        return tau * acc;
    };
    double w = 0;
    for (int it = 0; it <= 400; ++it)
        for (int ip = 0; ip <= 400; ++ip) {
            double tau = 2.0 * it / 400, phi = kPi / 4 * ip / 400, cphi = std::cos(phi);
            double exact = ip == 0 ? tau : std::sin(tau * phi) / std::sin(phi);
            w = std::max(w, std::fabs(F(tau, cphi - 1) - exact) / (2 * cphi));  // error of s0, s1
        }
    INFO("max approximation error of the weights " << w);
    CHECK(w < 5.1e-8);
    // The constraints: f(0, c) = 0 and f(2, c) = 2c exactly (t = 0 and t = 1 need no special case).
    for (double u : {-0.29, -0.1, -1e-4}) {
        CHECK(F(0, u) == 0.0);
        CHECK(F(2, u) == Approx(2 * (1 + u)).epsilon(1e-15));
    }
}

// ---- GPU vs CPU ------------------------------------------------------------------------------------------

TEST_CASE("slerp gpu: within 1e-6 of the reference on edge cases and random pairs, both kernels", "[gpu][slerp]") {
    auto& ctx = quatvk_test::gpu();
    quatvk::SlerpInputs in = quatvk::slerpValidationPairs(3000, 21);
    for (SlerpPath p : kPaths) {
        INFO(pathName(p));
        auto g = run(ctx, p, false, in.q0, in.q1, in.t);
        double e = worst(g, in.q0, in.q1, in.t);
        INFO("slerp max error " << e);
        CHECK(e <= quatvk::kSlerpTol);
        auto n = run(ctx, p, true, in.q0, in.q1, in.t);
        double en = worst(n, in.q0, in.q1, in.t, true);
        INFO("nlerp max error " << en);
        CHECK(en <= quatvk::kSlerpTol);
        // Extrapolation (the kernel with the extrapolation code).
        std::vector<float> te(in.t.size());
        for (std::size_t i = 0; i < te.size(); ++i) te[i] = float(-2.0 + 5.0 * double((i * 7919) % 1000) / 999.0);
        auto x = run(ctx, p, false, in.q0, in.q1, te);
        double ex = worst(x, in.q0, in.q1, te);
        INFO("extrapolation max error / max(1, |t|, |1 - t|) " << ex);
        CHECK(ex <= quatvk::kSlerpTol);
    }
}

TEST_CASE("slerp gpu: t = 0 and t = 1 within a few ulp, exactly 180 degrees, identical and opposite inputs",
          "[gpu][slerp]") {
    auto& ctx = quatvk_test::gpu();
    auto a = quatvk_test::randomQuats(300, 5), b = quatvk_test::randomQuats(300, 6);
    for (SlerpPath p : kPaths) {
        INFO(pathName(p));
        auto g0 = run(ctx, p, false, a, b, {0.0f});
        auto g1 = run(ctx, p, false, a, b, {1.0f});
        double e0 = 0, e1 = 0;
        for (std::size_t i = 0; i < a.size(); ++i) {
            Quatd q1 = dot(toD(a[i]), toD(b[i])) < 0 ? neg(toD(b[i])) : toD(b[i]);
            e0 = std::max(e0, maxDiff(g0[i], toD(a[i])));
            e1 = std::max(e1, maxDiff(g1[i], q1));
        }
        INFO("t = 0: " << e0 << ", t = 1: " << e1);
        CHECK(e0 <= 3e-7);
        CHECK(e1 <= 3e-7);
        // dot = 0 exactly in float: q1 as given (both arcs are valid; the choice is deterministic).
        std::vector<Quat> q0{{0, 0, 0, 1}, {0, 0, 0, 1}, {0.5f, 0.5f, 0.5f, 0.5f}};
        std::vector<Quat> q1{{1, 0, 0, 0}, {-1, 0, 0, 0}, {-0.5f, 0.5f, -0.5f, 0.5f}};
        auto h = run(ctx, p, false, q0, q1, {0.5f});
        for (std::size_t i = 0; i < q0.size(); ++i) CHECK(maxDiff(h[i], slerp1(toD(q0[i]), toD(q1[i]), 0.5)) < 2e-7);
        CHECK(h[1].x < 0);  // towards (-1, 0, 0, 0), not (1, 0, 0, 0)
        // Identical inputs and q, -q.
        std::vector<Quat> same{a[0], a[1]}, opp{a[0], {-a[1].x, -a[1].y, -a[1].z, -a[1].w}};
        auto s = run(ctx, p, false, same, opp, {0.3f});
        CHECK(maxDiff(s[0], toD(a[0])) < 2e-7);
        CHECK(maxDiff(s[1], toD(a[1])) < 2e-7);
    }
}

TEST_CASE("slerp gpu: constant angular speed and the 60/120 degree blend", "[gpu][slerp]") {
    auto& ctx = quatvk_test::gpu();
    Quatd q0 = axisAngle(1, 2, 3, 0.3), q1 = mul(q0, axisAngle(-1, 0.5, 2, 2.8));
    std::vector<float> t;
    for (int k = 0; k <= 10; ++k) t.push_back(float(k / 10.0));
    for (SlerpPath p : kPaths) {
        auto g = run(ctx, p, false, {toF(q0)}, {toF(q1)}, t);
        for (int k = 0; k < 10; ++k)
            CHECK(quatvk_test::rotationDistance(toD(g[k]), toD(g[k + 1])) == Approx(0.28).margin(4e-6));
        auto m = run(ctx, p, false, {toF(axisAngle(0, 0, 1, kPi / 3))}, {toF(axisAngle(0, 0, 1, 2 * kPi / 3))}, {0.5f});
        CHECK(maxDiff(m[0], axisAngle(0, 0, 1, kPi / 2)) < 3e-7);
    }
}

TEST_CASE("slerp gpu: N = 0, 1, 257 and every broadcast shape, both kernels", "[gpu][slerp]") {
    auto& ctx = quatvk_test::gpu();
    auto a = quatvk_test::randomQuats(257, 8), b = quatvk_test::randomQuats(257, 9);
    std::vector<float> t(257);
    for (std::size_t i = 0; i < t.size(); ++i) t[i] = float(i) / 256.0f;
    for (SlerpPath p : kPaths) {
        INFO(pathName(p));
        CHECK(run(ctx, p, false, {}, {}, {}).empty());
        auto one = run(ctx, p, false, {a[3]}, {b[3]}, {0.4f});
        REQUIRE(one.size() == 1);
        CHECK(worst(one, {a[3]}, {b[3]}, {0.4f}) <= quatvk::kSlerpTol);
        auto full = run(ctx, p, false, a, b, t);  // 257 = 64 groups of 4 + 1 (the tail in push constants)
        CHECK(worst(full, a, b, t) <= quatvk::kSlerpTol);
        std::vector<Quat> a1{a[0]}, b1{b[0]};
        std::vector<float> t1{0.7f};
        CHECK(worst(run(ctx, p, false, a1, b, t), a1, b, t) <= quatvk::kSlerpTol);
        CHECK(worst(run(ctx, p, false, a, b1, t), a, b1, t) <= quatvk::kSlerpTol);
        CHECK(worst(run(ctx, p, false, a, b, t1), a, b, t1) <= quatvk::kSlerpTol);
        CHECK(worst(run(ctx, p, false, a1, b1, t), a1, b1, t) <= quatvk::kSlerpTol);  // one pair, many t
        CHECK(worst(run(ctx, p, true, a1, b, t1), a1, b, t1, true) <= quatvk::kSlerpTol);
    }
}

TEST_CASE("slerp gpu: chunking with a small binding limit and batch budget, staging, both kernels", "[gpu][slerp]") {
    quatvk::ContextOptions o;
    o.maxBindingBytes = 4096;  // 256 quaternions per binding
    o.maxBatchBytes = 40000;   // several batches
    quatvk::Context small = quatvk_test::makeContext(o);
    quatvk::ContextOptions s;
    s.forceStaging = true;
    quatvk::Context staged = quatvk_test::makeContext(s);
    auto a = quatvk_test::randomQuats(3001, 13), b = quatvk_test::randomQuats(3001, 14);
    std::vector<float> t(3001);
    for (std::size_t i = 0; i < t.size(); ++i) t[i] = float((i * 37) % 101) / 100.0f;
    t[1234] = 1.5f;  // one chunk needs the extrapolation kernel
    for (quatvk::Context* ctx : {&small, &staged})
        for (SlerpPath p : kPaths) {
            INFO(pathName(p) << (ctx == &staged ? ", staging" : ", small limits"));
            CHECK(worst(run(*ctx, p, false, a, b, t), a, b, t) <= quatvk::kSlerpTol);
            CHECK(worst(run(*ctx, p, true, a, b, t), a, b, t, true) <= quatvk::kSlerpTol);
            std::vector<Quat> a1{a[0]};
            CHECK(worst(run(*ctx, p, false, a1, b, t), a1, b, t) <= quatvk::kSlerpTol);
            gpu::SlerpWorkspace ws(*ctx);
            CHECK(worst(run(*ctx, p, false, a, b, t, &ws), a, b, t) <= quatvk::kSlerpTol);
        }
    CHECK_FALSE(staged.directMapping());
}

TEST_CASE("slerp gpu: a workspace reuses its buffers, grows, and gives the same results", "[gpu][slerp]") {
    auto& ctx = quatvk_test::gpu();
    gpu::SlerpWorkspace ws(ctx);
    auto a = quatvk_test::randomQuats(5000, 15), b = quatvk_test::randomQuats(5000, 16);
    std::vector<float> t(5000, 0.35f);
    std::vector<Quat> ref(5000), got(5000);
    gpu::slerp(ctx, a, b, t, ref);
    ws.slerp(std::span(a).first(100), std::span(b).first(100), std::span(t).first(100), std::span(got).first(100));
    const std::size_t small = ws.bytes();
    CHECK(small > 0);
    ws.slerp(a, b, t, got);  // grows
    CHECK(ws.bytes() > small);
    const std::size_t big = ws.bytes();
    ws.slerp(a, b, t, got);  // reuses
    CHECK(ws.bytes() == big);
    for (std::size_t i = 0; i < a.size(); ++i) REQUIRE(maxDiff(got[i], toD(ref[i])) == 0.0);  // bit for bit
    ws.nlerp(a, b, t, got);
    CHECK(worst(got, a, b, t, true) <= quatvk::kSlerpTol);
    CHECK(ws.bytes() == big);
    quatvk::Context other = quatvk_test::makeContext({});
    CHECK_THROWS_AS(quatvk::ops::slerpPairs(other, SlerpPath::automatic, false, a, b, t, got, &ws),
                    quatvk::InvalidArgument);
}

TEST_CASE("slerp gpu: a NaN or too large t is an InvalidArgument naming it, zero quaternions give NaN",
          "[gpu][slerp]") {
    auto& ctx = quatvk_test::gpu();
    std::vector<Quat> a{{0, 0, 0, 1}, {0, 0, 0, 0}}, b{{0, 1, 0, 0}, {0, 1, 0, 0}};
    std::vector<float> t{0.25f, 0.5f};
    for (SlerpPath p : kPaths) {
        auto g = run(ctx, p, false, a, b, t);
        CHECK(!std::isnan(g[0].w));
        CHECK(std::isnan(g[1].w));
        for (float bad :
             {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(), -1e30f, 65537.0f}) {
            std::vector<float> tb{0.5f, bad};
            for (bool nl : {false, true}) {
                INFO("t " << bad << " nlerp " << nl);
                CHECK_THROWS_WITH(run(ctx, p, nl, a, b, tb), Catch::Contains("t[1]"));
                std::vector<Quat> o(2);
                if (nl) CHECK_THROWS_WITH(quatvk::cpu::nlerp<float>(a, b, tb, o), Catch::Contains("t[1]"));
                else CHECK_THROWS_WITH(quatvk::cpu::slerp<float>(a, b, tb, o), Catch::Contains("t[1]"));
            }
        }
    }
}
