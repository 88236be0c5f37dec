// CPU reference: quaternion algebra, checked against Eigen and closed forms.
#include <catch2/catch.hpp>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <span>
#include <string>
#include <vector>

#include "quatvk/cpu.hpp"
#include "quatvk/errors.hpp"
#include "support.hpp"

using quatvk::Quat;
using quatvk::Quatd;
using quatvk::Vec3;
using quatvk::Vec3d;
namespace cpu = quatvk::cpu;

namespace {

Eigen::Quaterniond toEigen(const Quatd& q) { return Eigen::Quaterniond(q.w, q.x, q.y, q.z); }

using quatvk_test::maxAbsDiff;
double maxAbsDiff(const Quatd& a, const Eigen::Quaterniond& b) {
    return maxAbsDiff(a, Quatd{b.x(), b.y(), b.z(), b.w()});
}
double maxAbsDiff(const Vec3d& a, const Eigen::Vector3d& b) {
    return std::max({std::fabs(a.x - b.x()), std::fabs(a.y - b.y()), std::fabs(a.z - b.z())});
}
double norm(const Quatd& q) { return std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w); }

/// Random quaternions of random norm in [0.25, 4].
std::vector<Quatd> randomScaled(std::size_t n, unsigned seed) {
    auto q = quatvk_test::randomQuatsd(n, seed);
    for (std::size_t i = 0; i < n; ++i) {
        double s = std::pow(2.0, -2.0 + 4.0 * double(i % 17) / 16.0);
        q[i] = {q[i].x * s, q[i].y * s, q[i].z * s, q[i].w * s};
    }
    return q;
}

std::vector<Vec3d> randomPoints(std::size_t n, unsigned seed) {
    auto q = quatvk_test::randomQuatsd(n, seed);  // any deterministic numbers will do
    std::vector<Vec3d> p(n);
    for (std::size_t i = 0; i < n; ++i) p[i] = {3.0 * q[i].x, -2.0 * q[i].y, 5.0 * q[i].z};
    return p;
}

template <class F> std::string messageOf(F&& f) {
    try {
        f();
    } catch (const quatvk::InvalidArgument& e) {
        return e.what();
    }
    return "(nothing thrown)";
}

}  // namespace

TEST_CASE("normalize gives unit quaternions in the same direction", "[cpu]") {
    auto q = randomScaled(200, 1);
    std::vector<Quatd> out(q.size());
    cpu::normalize<double>(q, out);
    for (std::size_t i = 0; i < q.size(); ++i) {
        INFO("index " << i);
        CHECK(std::fabs(norm(out[i]) - 1.0) < 1e-15);
        double n = norm(q[i]);
        CHECK(maxAbsDiff(out[i], Quatd{q[i].x / n, q[i].y / n, q[i].z / n, q[i].w / n}) < 1e-15);
        CHECK(maxAbsDiff(out[i], toEigen(q[i]).normalized()) < 1e-15);
    }
    SECTION("a zero quaternion gives NaNs") {
        std::vector<Quatd> z{{0, 0, 0, 0}}, zo(1);
        cpu::normalize<double>(z, zo);
        CHECK(std::isnan(zo[0].w));
    }
}

TEST_CASE("conjugate and inverse", "[cpu]") {
    auto q = randomScaled(100, 2);
    std::vector<Quatd> c(q.size()), inv(q.size()), prod(q.size());
    cpu::conjugate<double>(q, c);
    cpu::inverse<double>(q, inv);
    cpu::multiply<double>(q, inv, prod);
    for (std::size_t i = 0; i < q.size(); ++i) {
        INFO("index " << i);
        CHECK(c[i].x == -q[i].x);
        CHECK(c[i].y == -q[i].y);
        CHECK(c[i].z == -q[i].z);
        CHECK(c[i].w == q[i].w);
        CHECK(maxAbsDiff(inv[i], toEigen(q[i]).inverse()) < 1e-14);
        CHECK(maxAbsDiff(prod[i], Quatd::identity()) < 1e-14);
    }
    SECTION("the inverse of a unit quaternion is its conjugate") {
        auto u = quatvk_test::randomQuatsd(50, 3);
        std::vector<Quatd> ui(u.size()), uc(u.size());
        cpu::inverse<double>(u, ui);
        cpu::conjugate<double>(u, uc);
        for (std::size_t i = 0; i < u.size(); ++i) CHECK(maxAbsDiff(ui[i], uc[i]) < 1e-15);
    }
}

TEST_CASE("multiply matches Eigen's Hamilton product", "[cpu]") {
    auto a = randomScaled(300, 4), b = randomScaled(300, 5);
    std::vector<Quatd> out(a.size());
    cpu::multiply<double>(a, b, out);
    for (std::size_t i = 0; i < a.size(); ++i) {
        INFO("index " << i);
        CHECK(maxAbsDiff(out[i], toEigen(a[i]) * toEigen(b[i])) < 1e-14);
    }
}

TEST_CASE("multiply: basis products and order of application", "[cpu]") {
    const Quatd i{1, 0, 0, 0}, j{0, 1, 0, 0}, k{0, 0, 1, 0};
    std::vector<Quatd> out(1);
    cpu::multiply<double>(std::vector<Quatd>{i}, std::vector<Quatd>{j}, out);
    CHECK(maxAbsDiff(out[0], k) == 0.0);  // ij = k
    cpu::multiply<double>(std::vector<Quatd>{j}, std::vector<Quatd>{i}, out);
    CHECK(maxAbsDiff(out[0], Quatd{0, 0, -1, 0}) == 0.0);  // ji = -k
    cpu::multiply<double>(std::vector<Quatd>{k}, std::vector<Quatd>{k}, out);
    CHECK(maxAbsDiff(out[0], Quatd{0, 0, 0, -1}) == 0.0);  // kk = -1

    // a*b applies b first: rotate(a*b, p) == rotate(a, rotate(b, p)).
    auto a = quatvk_test::randomQuatsd(50, 6), b = quatvk_test::randomQuatsd(50, 7);
    auto p = randomPoints(50, 8);
    std::vector<Quatd> ab(50);
    std::vector<Vec3d> r1(50), r2(50), r3(50);
    cpu::multiply<double>(a, b, ab);
    cpu::rotate<double>(ab, p, r1);
    cpu::rotate<double>(b, p, r2);
    cpu::rotate<double>(a, r2, r3);
    for (std::size_t n = 0; n < 50; ++n) {
        INFO("index " << n);
        CHECK(std::fabs(r1[n].x - r3[n].x) < 1e-13);
        CHECK(std::fabs(r1[n].y - r3[n].y) < 1e-13);
        CHECK(std::fabs(r1[n].z - r3[n].z) < 1e-13);
    }
}

TEST_CASE("multiply broadcasts an operand of size 1", "[cpu]") {
    auto a = quatvk_test::randomQuatsd(1, 9);
    auto b = quatvk_test::randomQuatsd(40, 10);
    std::vector<Quatd> left(40), right(40), both(40);
    cpu::multiply<double>(a, b, left);
    cpu::multiply<double>(b, a, right);
    cpu::multiply<double>(a, a, both);
    for (std::size_t i = 0; i < 40; ++i) {
        INFO("index " << i);
        CHECK(maxAbsDiff(left[i], toEigen(a[0]) * toEigen(b[i])) < 1e-15);
        CHECK(maxAbsDiff(right[i], toEigen(b[i]) * toEigen(a[0])) < 1e-15);
        CHECK(maxAbsDiff(both[i], toEigen(a[0]) * toEigen(a[0])) < 1e-15);
    }
    SECTION("in place, with the broadcast operand read before it is overwritten") {
        // out aliases both operands; the size-1 operand is the first element of out
        std::vector<Quatd> expectA(40), expectB(40);
        const std::vector<Quatd> first{b[0]};
        cpu::multiply<double>(first, b, expectA);
        cpu::multiply<double>(b, first, expectB);
        std::vector<Quatd> buf = b;
        cpu::multiply<double>(std::span<const Quatd>(buf.data(), 1), buf, buf);
        for (std::size_t i = 0; i < 40; ++i) CHECK(maxAbsDiff(buf[i], expectA[i]) == 0.0);
        buf = b;
        cpu::multiply<double>(buf, std::span<const Quatd>(buf.data(), 1), buf);
        for (std::size_t i = 0; i < 40; ++i) CHECK(maxAbsDiff(buf[i], expectB[i]) == 0.0);
    }
}

TEST_CASE("rotate matches Eigen and the rotation matrix", "[cpu]") {
    auto q = randomScaled(200, 11);  // not unit: rotate normalises q first
    auto p = randomPoints(200, 12);
    std::vector<Vec3d> out(p.size());
    cpu::rotate<double>(q, p, out);
    for (std::size_t i = 0; i < q.size(); ++i) {
        INFO("index " << i);
        Eigen::Quaterniond e = toEigen(q[i]).normalized();
        Eigen::Vector3d v(p[i].x, p[i].y, p[i].z);
        CHECK(maxAbsDiff(out[i], e._transformVector(v)) < 1e-14);
        CHECK(maxAbsDiff(out[i], e.toRotationMatrix() * v) < 1e-14);
        // length is preserved
        double l0 = std::sqrt(v.squaredNorm());
        double l1 = std::sqrt(out[i].x * out[i].x + out[i].y * out[i].y + out[i].z * out[i].z);
        CHECK(std::fabs(l0 - l1) < 1e-14);
    }
}

TEST_CASE("rotate: Rz(90 deg) maps x to y, broadcast of one q", "[cpu]") {
    const double h = std::sqrt(0.5);
    std::vector<Quatd> rz{{0, 0, h, h}};
    std::vector<Vec3d> p{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, out(3);
    cpu::rotate<double>(rz, p, out);
    CHECK(std::fabs(out[0].x - 0.0) < 1e-15);
    CHECK(std::fabs(out[0].y - 1.0) < 1e-15);
    CHECK(std::fabs(out[0].z - 0.0) < 1e-15);
    CHECK(std::fabs(out[1].x + 1.0) < 1e-15);  // y -> -x
    CHECK(std::fabs(out[1].y - 0.0) < 1e-15);
    CHECK(std::fabs(out[2].z - 1.0) < 1e-15);  // z is fixed
    CHECK(std::fabs(out[2].x) < 1e-15);
}

TEST_CASE("canonical sign", "[cpu]") {
    using cpu::canonical;
    Quatd a = canonical(Quatd{0.1, -0.2, 0.3, 0.9});
    CHECK((a.x == 0.1 && a.y == -0.2 && a.z == 0.3 && a.w == 0.9));
    Quatd b = canonical(Quatd{0.1, -0.2, 0.3, -0.9});
    CHECK((b.x == -0.1 && b.y == 0.2 && b.z == -0.3 && b.w == 0.9));
    Quatd c = canonical(Quatd{-0.6, 0.8, 0, 0});  // w == 0: first non-zero positive
    CHECK((c.x == 0.6 && c.y == -0.8 && c.w == 0.0));
    Quatd d = canonical(Quatd{0, -0.6, 0.8, 0});
    CHECK((d.x == 0.0 && d.y == 0.6 && d.z == -0.8));
    Quatd e = canonical(Quatd{0, 0, -1, 0});
    CHECK(e.z == 1.0);
    Quatd f = canonical(Quatd{0, 0, 0, -1});  // no negative zeros from the flip
    CHECK((f.w == 1.0 && !std::signbit(f.x) && !std::signbit(f.y) && !std::signbit(f.z)));
    Quat g = canonical(Quat{0.5f, 0.5f, 0.5f, -0.5f});
    CHECK((g.x == -0.5f && g.w == 0.5f));
}

TEST_CASE("algebra: size mismatches throw InvalidArgument naming the argument", "[cpu]") {
    std::vector<Quatd> q3(3), q2(2), q1(1);
    std::vector<Vec3d> p3(3), p2(2);
    CHECK_THROWS_AS(cpu::normalize<double>(q3, q2), quatvk::InvalidArgument);
    CHECK_THROWS_AS(cpu::conjugate<double>(q3, q2), quatvk::InvalidArgument);
    CHECK_THROWS_AS(cpu::inverse<double>(q2, q3), quatvk::InvalidArgument);
    CHECK_THROWS_AS(cpu::multiply<double>(q2, q3, q3), quatvk::InvalidArgument);
    CHECK_THROWS_AS(cpu::multiply<double>(q3, q2, q3), quatvk::InvalidArgument);
    CHECK_THROWS_AS(cpu::multiply<double>(q3, q3, q2), quatvk::InvalidArgument);
    CHECK_THROWS_AS(cpu::rotate<double>(q2, p3, p3), quatvk::InvalidArgument);
    CHECK_THROWS_AS(cpu::rotate<double>(q3, p3, p2), quatvk::InvalidArgument);
    CHECK_NOTHROW(cpu::multiply<double>(q1, q3, q3));
    CHECK_NOTHROW(cpu::rotate<double>(q1, p3, p3));

    std::string m = messageOf([&] { cpu::multiply<double>(q2, q3, q3); });
    CHECK_THAT(m, Catch::Matchers::Contains("multiply") && Catch::Matchers::Contains("`a`") &&
                      Catch::Matchers::Contains("2") && Catch::Matchers::Contains("3"));
    m = messageOf([&] { cpu::rotate<double>(q3, p3, p2); });
    CHECK_THAT(m,
               Catch::Matchers::Contains("`out`") && Catch::Matchers::Contains("2") && Catch::Matchers::Contains("3"));
}

TEST_CASE("algebra: N = 0 works", "[cpu]") {
    std::vector<Quatd> e;
    std::vector<Vec3d> ev;
    std::vector<Quatd> one{Quatd::identity()};
    CHECK_NOTHROW(cpu::normalize<double>(e, e));
    CHECK_NOTHROW(cpu::conjugate<double>(e, e));
    CHECK_NOTHROW(cpu::inverse<double>(e, e));
    CHECK_NOTHROW(cpu::multiply<double>(e, e, e));
    CHECK_NOTHROW(cpu::multiply<double>(one, e, e));
    CHECK_NOTHROW(cpu::rotate<double>(e, ev, ev));
    CHECK_NOTHROW(cpu::rotate<double>(one, ev, ev));
    std::vector<Vec3d> p1(1), o1(1);
    CHECK_THROWS_AS(cpu::rotate<double>(e, p1, o1), quatvk::InvalidArgument);
}

TEST_CASE("algebra: float instantiation agrees with double", "[cpu]") {
    auto qf = quatvk_test::randomQuats(100, 13), bf = quatvk_test::randomQuats(100, 14);
    std::vector<Quatd> qd(100), bd(100);
    std::vector<Vec3> pf(100);
    std::vector<Vec3d> pd(100);
    for (std::size_t i = 0; i < 100; ++i) {
        qd[i] = {qf[i].x, qf[i].y, qf[i].z, qf[i].w};
        bd[i] = {bf[i].x, bf[i].y, bf[i].z, bf[i].w};
        pf[i] = {bf[i].x * 2.0f, bf[i].y, -bf[i].z};
        pd[i] = {pf[i].x, pf[i].y, pf[i].z};
    }
    std::vector<Quat> of(100);
    std::vector<Quatd> od(100);
    auto close = [](const Quat& f, const Quatd& d) { return maxAbsDiff(Quatd{f.x, f.y, f.z, f.w}, d) <= 1e-6; };
    cpu::normalize<float>(qf, of);
    cpu::normalize<double>(qd, od);
    for (std::size_t i = 0; i < 100; ++i) CHECK(close(of[i], od[i]));
    cpu::inverse<float>(qf, of);
    cpu::inverse<double>(qd, od);
    for (std::size_t i = 0; i < 100; ++i) CHECK(close(of[i], od[i]));
    cpu::conjugate<float>(qf, of);
    cpu::conjugate<double>(qd, od);
    for (std::size_t i = 0; i < 100; ++i) CHECK(close(of[i], od[i]));
    cpu::multiply<float>(qf, bf, of);
    cpu::multiply<double>(qd, bd, od);
    for (std::size_t i = 0; i < 100; ++i) CHECK(close(of[i], od[i]));
    std::vector<Vec3> rf(100);
    std::vector<Vec3d> rd(100);
    cpu::rotate<float>(qf, pf, rf);
    cpu::rotate<double>(qd, pd, rd);
    for (std::size_t i = 0; i < 100; ++i) {
        CHECK(std::fabs(rf[i].x - rd[i].x) <= 1e-6);
        CHECK(std::fabs(rf[i].y - rd[i].y) <= 1e-6);
        CHECK(std::fabs(rf[i].z - rd[i].z) <= 1e-6);
    }
}
