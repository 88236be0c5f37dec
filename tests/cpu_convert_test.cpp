// CPU reference: quaternion <-> matrix, rotation vector and axis-angle conversions, checked against
// Eigen, closed forms and round trips.
#include <catch2/catch.hpp>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "quatvk/cpu.hpp"
#include "quatvk/errors.hpp"
#include "support.hpp"

using quatvk::AxisAngle;
using quatvk::AxisAngled;
using quatvk::Mat3;
using quatvk::Mat3d;
using quatvk::Quat;
using quatvk::Quatd;
using quatvk::Vec3;
using quatvk::Vec3d;
namespace cpu = quatvk::cpu;
using quatvk_test::rotationDistance;

namespace {

using quatvk_test::kPi;
using quatvk_test::maxAbsDiff;

Eigen::Quaterniond toEigen(const Quatd& q) { return Eigen::Quaterniond(q.w, q.x, q.y, q.z); }
Quatd fromEigen(const Eigen::Quaterniond& q) { return {q.x(), q.y(), q.z(), q.w()}; }

Mat3d fromEigen(const Eigen::Matrix3d& e) {
    Mat3d m{};
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) m(r, c) = e(r, c);
    return m;
}

double len(const Vec3d& v) { return std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z); }
Quatd neg(const Quatd& q) { return {-q.x, -q.y, -q.z, -q.w}; }

Quatd axisQuat(Vec3d axis, double angle) {
    double n = len(axis), s = std::sin(angle / 2) / n;
    return {axis.x * s, axis.y * s, axis.z * s, std::cos(angle / 2)};
}

Quatd matToQuat(const Mat3d& m) {
    std::vector<Mat3d> in{m};
    std::vector<Quatd> out(1);
    cpu::fromMatrix<double>(in, out);
    return out[0];
}
Mat3d quatToMat(const Quatd& q) {
    std::vector<Quatd> in{q};
    std::vector<Mat3d> out(1);
    cpu::toMatrix<double>(in, out);
    return out[0];
}
Vec3d quatToRotvec(const Quatd& q) {
    std::vector<Quatd> in{q};
    std::vector<Vec3d> out(1);
    cpu::toRotvec<double>(in, out);
    return out[0];
}
Quatd rotvecToQuat(const Vec3d& v) {
    std::vector<Vec3d> in{v};
    std::vector<Quatd> out(1);
    cpu::fromRotvec<double>(in, out);
    return out[0];
}
AxisAngled quatToAxisAngle(const Quatd& q) {
    std::vector<Quatd> in{q};
    std::vector<AxisAngled> out(1);
    cpu::toAxisAngle<double>(in, out);
    return out[0];
}
Quatd axisAngleToQuat(const AxisAngled& a) {
    std::vector<AxisAngled> in{a};
    std::vector<Quatd> out(1);
    cpu::fromAxisAngle<double>(in, out);
    return out[0];
}

/// The trace-only formula of the lecture (w from the trace, then divide by 4w): what fromMatrix
/// must NOT do. Used to show that the 180-degree cases below really are the hard ones.
Quatd traceOnly(const Mat3d& m) {
    double w = 0.5 * std::sqrt(std::max(0.0, 1.0 + m(0, 0) + m(1, 1) + m(2, 2)));
    return {(m(2, 1) - m(1, 2)) / (4 * w), (m(0, 2) - m(2, 0)) / (4 * w), (m(1, 0) - m(0, 1)) / (4 * w), w};
}

}  // namespace

TEST_CASE("toMatrix matches Eigen, also for non-unit q", "[cpu]") {
    auto q = quatvk_test::randomQuatsd(300, 21);
    std::vector<Quatd> scaled(q.size());
    for (std::size_t i = 0; i < q.size(); ++i) {
        double s = 0.3 + 0.01 * double(i);
        scaled[i] = {q[i].x * s, q[i].y * s, q[i].z * s, q[i].w * s};
    }
    std::vector<Mat3d> m(q.size()), ms(q.size());
    cpu::toMatrix<double>(q, m);
    cpu::toMatrix<double>(scaled, ms);
    for (std::size_t i = 0; i < q.size(); ++i) {
        INFO("index " << i);
        CHECK(maxAbsDiff(m[i], fromEigen(toEigen(q[i]).toRotationMatrix())) < 1e-14);
        CHECK(maxAbsDiff(ms[i], m[i]) < 1e-14);
        // orthonormal with determinant +1
        Eigen::Matrix3d e;
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) e(r, c) = ms[i](r, c);
        CHECK((e * e.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-14);
        CHECK(std::fabs(e.determinant() - 1.0) < 1e-14);
    }
}

TEST_CASE("toMatrix: textbook matrices about x, y, z", "[cpu]") {
    for (double t : {0.0, 0.3, -1.1, kPi / 2, 2.5, kPi}) {
        INFO("theta " << t);
        const double c = std::cos(t), s = std::sin(t);
        Mat3d rx{{1, 0, 0, 0, c, -s, 0, s, c}};
        Mat3d ry{{c, 0, s, 0, 1, 0, -s, 0, c}};
        Mat3d rz{{c, -s, 0, s, c, 0, 0, 0, 1}};
        CHECK(maxAbsDiff(quatToMat(axisQuat({1, 0, 0}, t)), rx) < 1e-15);
        CHECK(maxAbsDiff(quatToMat(axisQuat({0, 1, 0}, t)), ry) < 1e-15);
        CHECK(maxAbsDiff(quatToMat(axisQuat({0, 0, 1}, t)), rz) < 1e-15);
        // q and -q give the same matrix
        CHECK(maxAbsDiff(quatToMat(neg(axisQuat({0, 0, 1}, t))), rz) < 1e-15);
    }
    // Rz(90 deg) maps (1, 0, 0) to (0, 1, 0): first column is (0, 1, 0).
    Mat3d m = quatToMat(axisQuat({0, 0, 1}, kPi / 2));
    CHECK(std::fabs(m(0, 0)) < 1e-15);
    CHECK(std::fabs(m(1, 0) - 1.0) < 1e-15);
    CHECK(std::fabs(m(2, 0)) < 1e-15);
}

TEST_CASE("fromMatrix round trip and agreement with Eigen", "[cpu]") {
    auto q = quatvk_test::randomQuatsd(500, 22);
    std::vector<Mat3d> m(q.size());
    std::vector<Quatd> back(q.size());
    cpu::toMatrix<double>(q, m);
    cpu::fromMatrix<double>(m, back);
    for (std::size_t i = 0; i < q.size(); ++i) {
        INFO("index " << i);
        CHECK(back[i].w >= 0.0);
        CHECK(rotationDistance(q[i], back[i]) < 1e-14);
        CHECK(maxAbsDiff(back[i], cpu::canonical(q[i])) < 1e-14);
        Eigen::Matrix3d e;
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) e(r, c) = m[i](r, c);
        CHECK(rotationDistance(back[i], fromEigen(Eigen::Quaterniond(e))) < 1e-14);
    }
}

TEST_CASE("fromMatrix near 0 and 180 degrees, where the trace-only formula fails", "[cpu]") {
    const std::vector<Vec3d> axes{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}, {1, -1, 0}, {-0.3, 0.4, 2}};
    for (const Vec3d& axis : axes) {
        for (double angle : {0.0, 1e-9, kPi - 1e-9, kPi - 1e-6, kPi}) {
            INFO("axis " << axis.x << " " << axis.y << " " << axis.z << " angle " << angle);
            Quatd q = axisQuat(axis, angle);
            Mat3d m = quatToMat(q);
            Quatd r = matToQuat(m);
            CHECK(rotationDistance(q, r) < 1e-14);
            CHECK(r.w >= 0.0);
            CHECK(std::fabs(r.x * r.x + r.y * r.y + r.z * r.z + r.w * r.w - 1.0) < 1e-15);
            // the matrix of the result reproduces the input matrix
            CHECK(maxAbsDiff(quatToMat(r), m) < 1e-15);
        }
    }
    // exactly 180 degrees about a diagonal axis: the trace formula gives garbage (0/0 or a large
    // error), Shepperd's method is exact.
    Quatd q = axisQuat({1, 1, 1}, kPi);
    Mat3d m = quatToMat(q);
    Quatd naive = traceOnly(m);
    bool naiveBad = !std::isfinite(naive.x) || rotationDistance(q, naive) > 1e-3;
    CHECK(naiveBad);
    CHECK(rotationDistance(q, matToQuat(m)) < 1e-15);
    // w == 0 exactly: canonical tie-break makes the first non-zero component positive
    Mat3d flip{{-1, 0, 0, 0, -1, 0, 0, 0, 1}};  // Rz(180)
    Quatd r = matToQuat(flip);
    CHECK(maxAbsDiff(r, Quatd{0, 0, 1, 0}) < 1e-16);
}

TEST_CASE("toRotvec matches Eigen's angle-axis, in [0, pi]", "[cpu]") {
    auto q = quatvk_test::randomQuatsd(300, 23);
    std::vector<Vec3d> v(q.size());
    cpu::toRotvec<double>(q, v);
    for (std::size_t i = 0; i < q.size(); ++i) {
        INFO("index " << i);
        Eigen::AngleAxisd aa(toEigen(cpu::canonical(q[i])));
        Eigen::Vector3d e = aa.axis() * aa.angle();
        CHECK(maxAbsDiff(v[i], Vec3d{e.x(), e.y(), e.z()}) < 1e-13);
        CHECK(len(v[i]) <= kPi);
    }
    SECTION("q and -q give the same rotation vector") {
        for (std::size_t i = 0; i < q.size(); ++i) CHECK(maxAbsDiff(quatToRotvec(neg(q[i])), v[i]) == 0.0);
    }
}

TEST_CASE("rotation vector: round trip, tiny angles exact, 0 and pi defined", "[cpu]") {
    auto q = quatvk_test::randomQuatsd(300, 24);
    std::vector<Vec3d> v(q.size());
    std::vector<Quatd> back(q.size());
    cpu::toRotvec<double>(q, v);
    cpu::fromRotvec<double>(v, back);
    for (std::size_t i = 0; i < q.size(); ++i) {
        INFO("index " << i);
        CHECK(back[i].w >= 0.0);
        CHECK(rotationDistance(q[i], back[i]) < 1e-14);
    }

    // identity <-> zero vector
    Vec3d z = quatToRotvec(Quatd::identity());
    CHECK((z.x == 0.0 && z.y == 0.0 && z.z == 0.0));
    Quatd id = rotvecToQuat({0, 0, 0});
    CHECK(maxAbsDiff(id, Quatd::identity()) == 0.0);

    // tiny angles: exact to double precision in both directions (relative error ~1 ulp)
    for (double t : {1e-300, 1e-150, 1e-20, 1e-10, 1e-5, 9e-4, 1.1e-3}) {
        INFO("theta " << t);
        Vec3d rv{t * 0.6, -t * 0.8, 0.0};
        Quatd qq = rotvecToQuat(rv);
        // q = (sin(t/2) u, cos(t/2))
        CHECK(std::fabs(qq.x - 0.6 * std::sin(t / 2)) <= 4e-16 * std::fabs(qq.x));
        CHECK(std::fabs(qq.y + 0.8 * std::sin(t / 2)) <= 4e-16 * std::fabs(qq.y));
        CHECK(std::fabs(qq.w - std::cos(t / 2)) <= 2e-16);
        Vec3d back1 = quatToRotvec(axisQuat({0.6, -0.8, 0}, t));
        CHECK(std::fabs(back1.x - rv.x) <= 4e-16 * std::fabs(rv.x));
        CHECK(std::fabs(back1.y - rv.y) <= 4e-16 * std::fabs(rv.y));
        CHECK(back1.z == 0.0);
    }

    // pi: the rotation vector has length pi, along the axis (canonical sign picks +axis here)
    for (const Vec3d& axis : std::vector<Vec3d>{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}}) {
        Quatd qp{axis.x / len(axis), axis.y / len(axis), axis.z / len(axis), 0.0};
        Vec3d rv = quatToRotvec(qp);
        CHECK(std::fabs(len(rv) - kPi) < 1e-15);
        CHECK(maxAbsDiff(rv, quatToRotvec(neg(qp))) == 0.0);
        CHECK(rotationDistance(rotvecToQuat(rv), qp) < 1e-15);
    }

    // |v| > pi: same rotation, canonical sign, and toRotvec brings it back into [0, pi]
    Vec3d big{0, 0, 1.5 * kPi};
    Quatd qb = rotvecToQuat(big);
    CHECK(qb.w >= 0.0);
    CHECK(rotationDistance(qb, axisQuat({0, 0, 1}, 1.5 * kPi)) < 1e-15);
    Vec3d rb = quatToRotvec(qb);
    CHECK(std::fabs(rb.z + 0.5 * kPi) < 1e-15);
}

TEST_CASE("fromRotvec matches Eigen's AngleAxisd", "[cpu]") {
    std::vector<Vec3d> v;
    for (int i = 0; i < 50; ++i) v.push_back({std::sin(i * 1.3) * 2.0, std::cos(i * 0.7), 0.1 * i - 2.0});
    std::vector<Quatd> q(v.size());
    cpu::fromRotvec<double>(v, q);
    for (std::size_t i = 0; i < v.size(); ++i) {
        INFO("index " << i);
        Eigen::Vector3d e(v[i].x, v[i].y, v[i].z);
        Quatd ref = fromEigen(Eigen::Quaterniond(Eigen::AngleAxisd(e.norm(), e.normalized())));
        CHECK(rotationDistance(q[i], ref) < 1e-14);
        CHECK(q[i].w >= 0.0);
    }
}

TEST_CASE("axis-angle: identity, range, round trip, normalisation", "[cpu]") {
    AxisAngled id = quatToAxisAngle(Quatd::identity());
    CHECK((id.x == 1.0 && id.y == 0.0 && id.z == 0.0 && id.angle == 0.0));
    AxisAngled idn = quatToAxisAngle(Quatd{0, 0, 0, -1});  // -identity is the identity too
    CHECK((idn.x == 1.0 && idn.angle == 0.0));

    auto q = quatvk_test::randomQuatsd(300, 25);
    std::vector<AxisAngled> a(q.size());
    std::vector<Quatd> back(q.size());
    cpu::toAxisAngle<double>(q, a);
    cpu::fromAxisAngle<double>(a, back);
    for (std::size_t i = 0; i < q.size(); ++i) {
        INFO("index " << i);
        CHECK(a[i].angle >= 0.0);
        CHECK(a[i].angle <= kPi);
        CHECK(std::fabs(a[i].x * a[i].x + a[i].y * a[i].y + a[i].z * a[i].z - 1.0) < 1e-15);
        CHECK(rotationDistance(q[i], back[i]) < 1e-14);
        CHECK(back[i].w >= 0.0);
        Eigen::AngleAxisd e(toEigen(cpu::canonical(q[i])));
        CHECK(std::fabs(e.angle() - a[i].angle) < 1e-14);
        CHECK(std::fabs(e.axis().x() - a[i].x) < 1e-13);
        // q and -q: the same axis and angle
        AxisAngled an = quatToAxisAngle(neg(q[i]));
        CHECK((an.x == a[i].x && an.y == a[i].y && an.z == a[i].z && an.angle == a[i].angle));
    }

    // fromAxisAngle normalises the axis; a zero axis gives the identity
    Quatd r = axisAngleToQuat({0, 0, 5, kPi / 2});
    CHECK(maxAbsDiff(r, Quatd{0, 0, std::sqrt(0.5), std::sqrt(0.5)}) < 1e-15);
    Quatd z = axisAngleToQuat({0, 0, 0, 1.0});
    CHECK(maxAbsDiff(z, Quatd::identity()) == 0.0);
    // a negative angle: canonical sign keeps w >= 0, axis flips
    Quatd ng = axisAngleToQuat({1, 0, 0, -0.5});
    CHECK(maxAbsDiff(ng, Quatd{-std::sin(0.25), 0, 0, std::cos(0.25)}) < 1e-16);
    // 180 degrees: angle pi, canonical axis
    AxisAngled half = quatToAxisAngle(Quatd{0, -1, 0, 0});
    CHECK((half.y == 1.0 && std::fabs(half.angle - kPi) < 1e-15));
}

TEST_CASE("conversions: canonical sign w >= 0 on every quaternion output", "[cpu]") {
    auto q = quatvk_test::randomQuatsd(400, 26);
    std::vector<Mat3d> m(q.size());
    std::vector<Vec3d> v(q.size());
    std::vector<AxisAngled> a(q.size());
    std::vector<Quatd> o1(q.size()), o2(q.size()), o3(q.size());
    cpu::toMatrix<double>(q, m);
    cpu::fromMatrix<double>(m, o1);
    // rotation vectors and axis-angle pairs with angles beyond pi (w < 0 before the sign fix)
    for (std::size_t i = 0; i < q.size(); ++i) {
        double t = -7.0 + 14.0 * double(i) / double(q.size());
        v[i] = {q[i].x * t, q[i].y * t, q[i].z * t};
        a[i] = {q[i].x, q[i].y, q[i].z, t};
    }
    cpu::fromRotvec<double>(v, o2);
    cpu::fromAxisAngle<double>(a, o3);
    std::size_t bad = 0;
    for (std::size_t i = 0; i < q.size(); ++i) bad += (o1[i].w < 0) + (o2[i].w < 0) + (o3[i].w < 0);
    CHECK(bad == 0);
}

TEST_CASE("conversions: size mismatches throw, N = 0 works", "[cpu]") {
    std::vector<Quatd> q3(3), q2(2), q0;
    std::vector<Mat3d> m2(2), m0;
    std::vector<Vec3d> v2(2), v0;
    std::vector<AxisAngled> a2(2), a0;
    CHECK_THROWS_AS(cpu::toMatrix<double>(q3, m2), quatvk::InvalidArgument);
    CHECK_THROWS_AS(cpu::fromMatrix<double>(m2, q3), quatvk::InvalidArgument);
    CHECK_THROWS_AS(cpu::toRotvec<double>(q3, v2), quatvk::InvalidArgument);
    CHECK_THROWS_AS(cpu::fromRotvec<double>(v2, q3), quatvk::InvalidArgument);
    CHECK_THROWS_AS(cpu::toAxisAngle<double>(q3, a2), quatvk::InvalidArgument);
    CHECK_THROWS_AS(cpu::fromAxisAngle<double>(a2, q3), quatvk::InvalidArgument);
    try {
        cpu::toRotvec<double>(q3, v2);
    } catch (const quatvk::InvalidArgument& e) {
        CHECK_THAT(std::string(e.what()), Catch::Matchers::Contains("toRotvec") && Catch::Matchers::Contains("`out`") &&
                                              Catch::Matchers::Contains("2") && Catch::Matchers::Contains("3"));
    }
    CHECK_NOTHROW(cpu::toMatrix<double>(q0, m0));
    CHECK_NOTHROW(cpu::fromMatrix<double>(m0, q0));
    CHECK_NOTHROW(cpu::toRotvec<double>(q0, v0));
    CHECK_NOTHROW(cpu::fromRotvec<double>(v0, q0));
    CHECK_NOTHROW(cpu::toAxisAngle<double>(q0, a0));
    CHECK_NOTHROW(cpu::fromAxisAngle<double>(a0, q0));
}

TEST_CASE("conversions: float instantiation agrees with double", "[cpu]") {
    auto qf = quatvk_test::randomQuats(200, 27);
    std::vector<Quatd> qd(qf.size());
    for (std::size_t i = 0; i < qf.size(); ++i) qd[i] = {qf[i].x, qf[i].y, qf[i].z, qf[i].w};
    const std::size_t n = qf.size();

    std::vector<Mat3> mf(n);
    std::vector<Mat3d> md(n);
    cpu::toMatrix<float>(qf, mf);
    cpu::toMatrix<double>(qd, md);
    std::vector<Quat> bf(n);
    std::vector<Quatd> bd(n);
    cpu::fromMatrix<float>(mf, bf);
    cpu::fromMatrix<double>(md, bd);
    std::vector<Vec3> vf(n);
    std::vector<Vec3d> vd(n);
    cpu::toRotvec<float>(qf, vf);
    cpu::toRotvec<double>(qd, vd);
    std::vector<Quat> rf(n);
    std::vector<Quatd> rd(n);
    cpu::fromRotvec<float>(vf, rf);
    cpu::fromRotvec<double>(vd, rd);
    std::vector<AxisAngle> af(n);
    std::vector<AxisAngled> ad(n);
    cpu::toAxisAngle<float>(qf, af);
    cpu::toAxisAngle<double>(qd, ad);
    std::vector<Quat> xf(n);
    std::vector<Quatd> xd(n);
    cpu::fromAxisAngle<float>(af, xf);
    cpu::fromAxisAngle<double>(ad, xd);

    auto qclose = [](const Quat& f, const Quatd& d) { return maxAbsDiff(Quatd{f.x, f.y, f.z, f.w}, d) <= 1e-6; };
    for (std::size_t i = 0; i < n; ++i) {
        INFO("index " << i);
        double dm = 0;
        for (int k = 0; k < 9; ++k) dm = std::max(dm, std::fabs(double(mf[i].m[k]) - md[i].m[k]));
        CHECK(dm <= 1e-6);
        CHECK(qclose(bf[i], bd[i]));
        CHECK(maxAbsDiff(Vec3d{vf[i].x, vf[i].y, vf[i].z}, vd[i]) <= 1e-6);
        CHECK(qclose(rf[i], rd[i]));
        CHECK(std::fabs(af[i].angle - ad[i].angle) <= 1e-6);
        CHECK(maxAbsDiff(Vec3d{af[i].x, af[i].y, af[i].z}, Vec3d{ad[i].x, ad[i].y, ad[i].z}) <= 1e-6);
        CHECK(qclose(xf[i], xd[i]));
    }
}
