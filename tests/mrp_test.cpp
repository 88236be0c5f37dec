// Modified Rodrigues parameters (toMrp, fromMrp): the CPU reference against closed forms, the GPU
// against the CPU reference, and `quatvk convert --from mrp / --to mrp`.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/tolerances.hpp"
#include "support.hpp"

using namespace quatvk;
using quatvk_test::numbers;
using quatvk_test::runCli;

namespace {

constexpr double kPi = std::numbers::pi;

Vec3d mrpOf(const Quatd& q) {
    Vec3d p;
    cpu::toMrp<double>(std::span(&q, 1), std::span(&p, 1));
    return p;
}
Quatd quatOf(const Vec3d& p) {
    Quatd q;
    cpu::fromMrp<double>(std::span(&p, 1), std::span(&q, 1));
    return q;
}
/// The unit quaternion of angle a (rad) about the unit axis (x, y, z).
Quatd about(double x, double y, double z, double a) {
    const double s = std::sin(a / 2);
    return {x * s, y * s, z * s, std::cos(a / 2)};
}
double diff(const Vec3d& a, const Vec3d& b) {
    return std::max({std::fabs(a.x - b.x), std::fabs(a.y - b.y), std::fabs(a.z - b.z)});
}
double diff(const Quatd& a, const Quatd& b) {
    return std::max({std::fabs(a.x - b.x), std::fabs(a.y - b.y), std::fabs(a.z - b.z), std::fabs(a.w - b.w)});
}

}  // namespace

TEST_CASE("cpu: MRP closed forms at 0 and 1e-7 rad and 90 and 180 degrees and |p| = 1", "[cpu][mrp]") {
    CHECK(diff(mrpOf({0, 0, 0, 1}), {0, 0, 0}) == 0);
    CHECK(diff(mrpOf({0, 0, 0, -1}), {0, 0, 0}) == 0);
    // 1e-7 rad about x: p = tan(2.5e-8), relative accuracy kept (no 1 - cos cancellation).
    const Vec3d tiny = mrpOf(about(1, 0, 0, 1e-7));
    CHECK(tiny.x == Approx(std::tan(2.5e-8)).epsilon(1e-14));
    CHECK(tiny.y == 0);
    CHECK(tiny.z == 0);
    const Quatd qt = quatOf({2.5e-8, 0, 0});
    CHECK(qt.x == Approx(std::sin(5e-8)).epsilon(1e-14));
    CHECK(qt.w == Approx(std::cos(5e-8)).epsilon(1e-15));
    // 90 degrees about z: p = tan(pi / 8) z.
    CHECK(diff(mrpOf(about(0, 0, 1, kPi / 2)), {0, 0, std::tan(kPi / 8)}) <= 1e-15);
    CHECK(diff(quatOf({0, 0, std::tan(kPi / 8)}), about(0, 0, 1, kPi / 2)) <= 1e-15);
    // 180 degrees about y: |p| = 1; the boundary back to the quaternion (0, 1, 0, 0).
    CHECK(diff(mrpOf({0, 1, 0, 0}), {0, 1, 0}) <= 1e-15);
    CHECK(diff(quatOf({0, 0, 1}), {0, 0, 1, 0}) <= 1e-15);
    const double r = 1 / std::sqrt(3.0);
    CHECK(diff(quatOf({r, -r, r}), {r, -r, r, 0}) <= 1e-15);
    // Just short of 180 degrees: w = 1e-9, |p| = 1 - 1e-9 to double accuracy.
    const Vec3d near = mrpOf({0, 0, std::sqrt(1 - 1e-18), 1e-9});
    CHECK(near.z == Approx(1 - 1e-9).epsilon(1e-15));
}

TEST_CASE("cpu: MRP of q and -q agree and fromMrp(toMrp(q)) is the canonical q even beyond 180 degrees", "[cpu][mrp]") {
    for (const Quatd& q : quatvk_test::randomQuatsd(200, 41)) {
        const Vec3d p = mrpOf(q), pn = mrpOf({-q.x, -q.y, -q.z, -q.w});
        CHECK(diff(p, pn) == 0);
        CHECK(std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z) <= 1 + 1e-15);
        CHECK(diff(quatOf(p), cpu::canonical(q)) <= 1e-14);
        // A non-unit quaternion: the MRP of its rotation.
        CHECK(diff(mrpOf({3 * q.x, 3 * q.y, 3 * q.z, 3 * q.w}), p) <= 1e-15);
        // The shadow parameters -p / |p|^2 (|.| >= 1) give the same rotation.
        const double n2 = p.x * p.x + p.y * p.y + p.z * p.z;
        if (n2 > 1e-6) CHECK(diff(quatOf({-p.x / n2, -p.y / n2, -p.z / n2}), cpu::canonical(q)) <= 1e-12);
    }
    // 270 degrees about x: p = tan(67.5 deg) x, the rotation by -90 degrees.
    CHECK(diff(quatOf({std::tan(3 * kPi / 8), 0, 0}), cpu::canonical(about(1, 0, 0, -kPi / 2))) <= 1e-15);
    CHECK(diff(mrpOf(quatOf({std::tan(3 * kPi / 8), 0, 0})), {-std::tan(kPi / 8), 0, 0}) <= 1e-15);
    // |p| -> infinity: 360 degrees, the identity (to double rounding of the half angle near pi).
    CHECK(diff(quatOf({1e30, -2e30, 0}), {0, 0, 0, 1}) <= 1e-15);
    CHECK(diff(quatOf({3e38, 3e38, 3e38}), {0, 0, 0, 1}) <= 1e-15);
}

TEST_CASE("cpu: MRP of non-finite input or a zero quaternion is NaN and sizes are checked", "[cpu][mrp]") {
    const double inf = std::numeric_limits<double>::infinity(), nan = std::nan("");
    CHECK(std::isnan(quatOf({inf, 0, 0}).w));
    CHECK(std::isnan(quatOf({0, nan, 0}).x));
    CHECK(std::isnan(mrpOf({0, 0, 0, 0}).x));
    CHECK(std::isnan(mrpOf({0, 0, nan, 1}).z));
    std::vector<Quat> q(3);
    std::vector<Vec3> p(2);
    CHECK_THROWS_AS(cpu::toMrp<float>(q, p), InvalidArgument);
    CHECK_THROWS_WITH(cpu::fromMrp<float>(p, q), Catch::Contains("cpu::fromMrp"));
}

namespace {

/// Quaternions that stress toMrp: random ones, of either sign and any scale, and w near 0 and 1.
std::vector<Quat> mrpQuats(std::size_t n, unsigned seed) {
    std::vector<Quat> q = quatvk_test::randomQuats(n, seed);
    const Quat special[] = {{0, 0, 0, 1},
                            {0, 0, 0, -1},
                            {1, 0, 0, 0},
                            {-1, 0, 0, 0},
                            {0, 0.6f, -0.8f, 0},
                            {0, 0, 1, 1e-7f},
                            {0, 0, 1, -1e-7f},
                            {1e-7f, 0, 0, 1},
                            {0.5f, 0.5f, 0.5f, 0.5f},
                            {3e30f, 1e30f, 0, 2e30f},
                            {3e-30f, 0, 1e-30f, -2e-30f}};
    for (std::size_t i = 0; i < n && i < std::size(special); ++i) q[i * 7 % n] = special[i];
    for (std::size_t i = 1; i < n; i += 3) q[i] = {-q[i].x, -q[i].y, -q[i].z, -q[i].w};
    return q;
}

/// MRPs for fromMrp: |p| from 1e-8 to 1e30, near the |p| = 1 boundary, beyond it.
std::vector<Vec3> mrps(std::size_t n, unsigned seed) {
    std::vector<Quat> q = quatvk_test::randomQuats(n, seed);
    std::vector<Vec3> p(n);
    const float scales[] = {1e-8f, 0.01f, 0.5f, 0.999f, 1.0f, 1.001f, 2.0f, 50.0f, 1e6f, 1e30f};
    for (std::size_t i = 0; i < n; ++i) {
        const float l = std::sqrt(q[i].x * q[i].x + q[i].y * q[i].y + q[i].z * q[i].z);
        const float k = scales[i % std::size(scales)] / (l > 0 ? l : 1);
        p[i] = {q[i].x * k, q[i].y * k, q[i].z * k};
    }
    return p;
}

}  // namespace

TEST_CASE("gpu: toMrp and fromMrp against the CPU reference for N = 0 or 1 or not a multiple of the group",
          "[gpu][mrp]") {
    Context& ctx = quatvk_test::gpu();
    for (std::size_t n : {0, 1, 3, 5, 255, 256, 257, 1000}) {
        INFO("n = " << n);
        const std::vector<Quat> q = mrpQuats(n, unsigned(n + 3));
        std::vector<Vec3> p(n);
        gpu::toMrp(ctx, q, p);
        double worst = 0;
        for (std::size_t i = 0; i < n; ++i) {
            const Quatd d = quatvk_test::toD(q[i]);
            const Vec3d ref = mrpOf(d);
            INFO("q[" << i << "] = " << q[i].x << " " << q[i].y << " " << q[i].z << " " << q[i].w);
            CHECK(compare::point(p[i], ref) <= kMrpTol);
            worst = std::max(worst, compare::point(p[i], ref));
        }
        const std::vector<Vec3> v = mrps(n, unsigned(n + 5));
        std::vector<Quat> out(n);
        gpu::fromMrp(ctx, v, out);
        for (std::size_t i = 0; i < n; ++i) {
            const Quatd ref = quatOf({v[i].x, v[i].y, v[i].z});
            INFO("p[" << i << "] = " << v[i].x << " " << v[i].y << " " << v[i].z);
            CHECK(compare::quat(out[i], ref, true) <= kQuatTol);
            CHECK(out[i].w >= 0);
        }
    }
}

TEST_CASE("gpu: MRP of q and -q are the same bits and non-finite input gives NaN", "[gpu][mrp]") {
    Context& ctx = quatvk_test::gpu();
    std::vector<Quat> q = quatvk_test::randomQuats(300, 77), qn(q.size());
    for (std::size_t i = 0; i < q.size(); ++i) qn[i] = {-q[i].x, -q[i].y, -q[i].z, -q[i].w};
    std::vector<Vec3> a(q.size()), b(q.size());
    gpu::toMrp(ctx, q, a);
    gpu::toMrp(ctx, qn, b);
    for (std::size_t i = 0; i < q.size(); ++i) CHECK((a[i].x == b[i].x && a[i].y == b[i].y && a[i].z == b[i].z));
    const float inf = std::numeric_limits<float>::infinity();
    std::vector<Vec3> bad = {{inf, 0, 0}, {0, std::nanf(""), 0}, {0, 0, 1}};
    std::vector<Quat> out(bad.size());
    gpu::fromMrp(ctx, bad, out);
    CHECK(std::isnan(out[0].w));
    CHECK(std::isnan(out[1].x));
    CHECK(compare::quat(out[2], {0, 0, 1, 0}, true) <= kQuatTol);
    std::vector<Quat> badq = {{0, 0, 0, 0}, {std::nanf(""), 0, 0, 1}};
    std::vector<Vec3> pq(badq.size());
    gpu::toMrp(ctx, badq, pq);
    CHECK(std::isnan(pq[0].x));
    CHECK(std::isnan(pq[1].y));
}

TEST_CASE("cli: convert --from mrp / --to mrp with --check", "[cli][gpu][mrp]") {
    // 90 degrees about z, 180 about x, 270 about y (|p| > 1), the identity.
    const double t = std::tan(kPi / 8), t3 = std::tan(3 * kPi / 8);
    auto r = runCli("convert --from mrp --to quat --check",
                    "0,0," + std::to_string(t) + "\n1,0,0\n0," + std::to_string(t3) + ",0\n0,0,0\n");
    REQUIRE(r.rc == 0);
    CHECK_THAT(r.err, Catch::Contains("check: quaternion components max error"));
    auto q = numbers(r.out);
    REQUIRE(q.size() == 16);
    CHECK(q[2] == Approx(std::sqrt(0.5)).margin(1e-6));
    CHECK(q[3] == Approx(std::sqrt(0.5)).margin(1e-6));
    CHECK(q[4] == Approx(1).margin(1e-6));
    CHECK(q[9] == Approx(-std::sqrt(0.5)).margin(1e-6));  // -90 degrees about y, w >= 0
    CHECK(q[11] == Approx(std::sqrt(0.5)).margin(1e-6));
    CHECK(q[15] == 1);

    auto m = runCli("convert --from euler --seq xyz --degrees --to mrp --check", "270,0,0\n0,0,90\n");
    REQUIRE(m.rc == 0);
    CHECK_THAT(m.err, Catch::Contains("check: MRP components max error"));
    auto p = numbers(m.out);
    REQUIRE(p.size() == 6);
    CHECK(p[0] == Approx(-t).margin(1e-6));
    CHECK(p[5] == Approx(t).margin(1e-6));

    auto back = runCli("convert --from mrp --to mrp --check --device cpu", "0.1,0.2,0.3\n2,0,0\n");
    REQUIRE(back.rc == 0);
    auto b = numbers(back.out);
    REQUIRE(b.size() == 6);
    CHECK(b[2] == Approx(0.3).margin(1e-6));
    CHECK(b[3] == Approx(-0.5).margin(1e-6));  // the shadow of (2, 0, 0)

    auto nan = runCli("convert --from mrp --to quat", "0,0,0\n0,nan,0\n");
    CHECK(nan.rc == 2);
    CHECK_THAT(nan.err, Catch::Contains("<stdin>:2:2") && Catch::Contains("non-finite"));
    CHECK(nan.out.empty());
    auto cols = runCli("convert --from mrp --to quat", "1,2\n");
    CHECK(cols.rc == 2);
    CHECK_THAT(cols.err, Catch::Contains("modified Rodrigues parameters"));
    auto deg = runCli("convert --from mrp --to quat --degrees", "0,0,0\n");
    CHECK(deg.rc == 2);
    CHECK_THAT(deg.err, Catch::Contains("--degrees is only used with"));
    auto unknown = runCli("convert --from mrps --to quat", "0,0,0\n");
    CHECK(unknown.rc == 2);
    CHECK_THAT(unknown.err,
               Catch::Contains("(expected quat, matrix, rotvec, axis-angle, euler, mrp, pose, matrix4, exp or "
                               "dualquat)"));
}
