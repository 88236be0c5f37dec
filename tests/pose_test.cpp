// Rigid transforms (quatvk/pose.hpp): the CPU reference against Eigen (Isometry3d, Quaterniond) and
// closed forms, round trips at 0, 1e-7, pi - 1e-6 and pi, q and -q, the value checks; the GPU
// against the CPU reference for N = 0, 1 and sizes off the workgroup, with broadcast inputs.
#include <catch2/catch.hpp>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "ops/elementwise.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/pose.hpp"
#include "quatvk/tolerances.hpp"
#include "support.hpp"

using namespace quatvk;

namespace {

constexpr double kPi = std::numbers::pi;
const double kNan = std::numeric_limits<double>::quiet_NaN();

Quatd unitAxisAngle(Eigen::Vector3d axis, double angle) {
    axis.normalize();
    const double s = std::sin(angle / 2);
    return {axis.x() * s, axis.y() * s, axis.z() * s, std::cos(angle / 2)};
}

/// Random poses (unit quaternions, translations in [-5, 5]^3) plus the edge angles.
std::vector<Posed> posesD(std::size_t n, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> g(0, 1);
    std::uniform_real_distribution<double> u(-5, 5);
    std::vector<Posed> p;
    for (double angle : {0.0, 1e-7, kPi - 1e-6, kPi})
        for (Eigen::Vector3d ax : {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(1, -2, 0.5)})
            p.push_back({unitAxisAngle(ax, angle), {u(rng), u(rng), u(rng)}});
    while (p.size() < n) {
        Eigen::Vector4d q(g(rng), g(rng), g(rng), g(rng));
        q.normalize();
        p.push_back({{q[0], q[1], q[2], q[3]}, {u(rng), u(rng), u(rng)}});
    }
    p.resize(n);
    return p;
}
std::vector<Pose> toF(const std::vector<Posed>& p) {
    std::vector<Pose> f(p.size());
    for (std::size_t i = 0; i < p.size(); ++i)
        f[i] = {{float(p[i].q.x), float(p[i].q.y), float(p[i].q.z), float(p[i].q.w)},
                {float(p[i].t.x), float(p[i].t.y), float(p[i].t.z)}};
    return f;
}
std::vector<Posed> toD(const std::vector<Pose>& p) {
    std::vector<Posed> d(p.size());
    for (std::size_t i = 0; i < p.size(); ++i)
        d[i] = {{p[i].q.x, p[i].q.y, p[i].q.z, p[i].q.w}, {p[i].t.x, p[i].t.y, p[i].t.z}};
    return d;
}

Eigen::Isometry3d iso(const Posed& p) {
    Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
    m.linear() = Eigen::Quaterniond(p.q.w, p.q.x, p.q.y, p.q.z).normalized().toRotationMatrix();
    m.translation() = Eigen::Vector3d(p.t.x, p.t.y, p.t.z);
    return m;
}
Eigen::Vector3d ev(const Vec3d& v) { return {v.x, v.y, v.z}; }
double diffV(const Vec3d& a, const Eigen::Vector3d& b) { return (ev(a) - b).cwiseAbs().maxCoeff(); }
/// The pose error against an Eigen isometry: matrices of both.
double diffIso(const Posed& p, const Eigen::Isometry3d& m) {
    return (iso(p).matrix() - m.matrix()).cwiseAbs().maxCoeff();
}

/// J_l(phi) from its closed form in axis and angle (Barfoot's form, not the library's):
/// sin(th)/th I + (1 - sin(th)/th) u u^T + (1 - cos(th))/th [u]x; the identity at 0.
Eigen::Matrix3d leftJacobian(const Eigen::Vector3d& phi) {
    const double th = phi.norm();
    if (th == 0) return Eigen::Matrix3d::Identity();
    const Eigen::Vector3d u = phi / th;
    Eigen::Matrix3d ux;
    ux << 0, -u.z(), u.y(), u.z(), 0, -u.x(), -u.y(), u.x(), 0;
    const double s = std::sin(th) / th;
    return s * Eigen::Matrix3d::Identity() + (1 - s) * u * u.transpose() + (1 - std::cos(th)) / th * ux;
}
/// J_l(phi) as the series sum_k [phi]x^k / (k + 1)! (converges at every angle; used for |phi| <= pi).
Eigen::Matrix3d leftJacobianSeries(const Eigen::Vector3d& phi) {
    Eigen::Matrix3d px;
    px << 0, -phi.z(), phi.y(), phi.z(), 0, -phi.x(), -phi.y(), phi.x(), 0;
    Eigen::Matrix3d term = Eigen::Matrix3d::Identity(), sum = Eigen::Matrix3d::Zero();
    for (int k = 0; k < 60; ++k) {
        sum += term;
        term = term * px / double(k + 2);
    }
    return sum;
}

template <class T, class U> double quatDiff(const QuatT<T>& a, const QuatT<U>& b) {
    const double p = std::max({std::fabs(a.x - b.x), std::fabs(a.y - b.y), std::fabs(a.z - b.z), std::fabs(a.w - b.w)});
    const double m = std::max({std::fabs(a.x + b.x), std::fabs(a.y + b.y), std::fabs(a.z + b.z), std::fabs(a.w + b.w)});
    return std::min(p, m);
}

}  // namespace

TEST_CASE("cpu: poseApply, poseApplyInverse, poseCompose, poseInverse and 4x4 matrices against Eigen", "[cpu][pose]") {
    const auto a = posesD(200, 1), b = posesD(200, 2);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-20, 20);
    std::vector<Vec3d> p(a.size()), y(a.size()), yi(a.size());
    for (auto& e : p) e = {u(rng), u(rng), u(rng)};
    cpu::poseApply<double>(a, p, y);
    cpu::poseApplyInverse<double>(a, p, yi);
    std::vector<Posed> c(a.size()), inv(a.size()), back(a.size());
    cpu::poseCompose<double>(a, b, c);
    cpu::poseInverse<double>(a, inv);
    std::vector<Mat4d> m(a.size());
    cpu::poseToMatrix4<double>(a, m);
    cpu::poseFromMatrix4<double>(m, back);
    for (std::size_t i = 0; i < a.size(); ++i) {
        INFO(i);
        const Eigen::Isometry3d A = iso(a[i]), B = iso(b[i]);
        CHECK(diffV(y[i], A * ev(p[i])) < 1e-13);
        CHECK(diffV(yi[i], A.inverse() * ev(p[i])) < 1e-13);
        CHECK(diffIso(c[i], A * B) < 1e-13);
        CHECK(diffIso(inv[i], A.inverse()) < 1e-13);
        Eigen::Matrix4d mm;
        for (int k = 0; k < 16; ++k) mm(k / 4, k % 4) = m[i].m[k];
        CHECK((mm - A.matrix()).cwiseAbs().maxCoeff() < 1e-14);
        CHECK(back[i].q.w >= 0);
        CHECK(quatDiff(back[i].q, a[i].q) < 1e-13);
        CHECK(diffV(back[i].t, A.translation()) == 0);
    }
}

TEST_CASE("cpu: one pose broadcast to many points and poses, as rotate and multiply", "[cpu][pose]") {
    const auto a = posesD(7, 4), b = posesD(7, 5);
    std::vector<Vec3d> p = {{1, 2, 3}, {-4, 0, 1}, {0, 0, 0}, {9, -9, 2}, {1e3, 0, -1}, {0.5, 0.5, 0.5}, {3, 1, 4}};
    std::vector<Vec3d> one(p.size()), many(p.size());
    cpu::poseApply<double>(std::span(a).first(1), p, one);
    std::vector<Posed> rep(p.size(), a[0]);
    cpu::poseApply<double>(rep, p, many);
    for (std::size_t i = 0; i < p.size(); ++i) CHECK(diffV(one[i], ev(many[i])) == 0);
    std::vector<Posed> c1(b.size()), c2(b.size());
    cpu::poseCompose<double>(std::span(a).first(1), b, c1);
    cpu::poseCompose<double>(std::vector<Posed>(b.size(), a[0]), b, c2);
    for (std::size_t i = 0; i < b.size(); ++i) {
        CHECK(quatDiff(c1[i].q, c2[i].q) == 0);
        CHECK(diffV(c1[i].t, ev(c2[i].t)) == 0);
    }
    std::vector<Posed> c3(2);
    CHECK_THROWS_AS(cpu::poseCompose<double>(std::span(a).first(3), b, std::span(c3)), InvalidArgument);
    std::vector<Vec3d> o2(2);
    CHECK_THROWS_AS(cpu::poseApply<double>(std::span(a).first(2), p, std::span(o2)), InvalidArgument);
}

TEST_CASE("cpu: non-unit quaternions rotate as q/|q|, compose multiplies as given, inverse conjugates", "[cpu][pose]") {
    const Posed a{{0.2 * 3, -0.4 * 3, 0.1 * 3, 0.8 * 3}, {1, 2, 3}};  // |q| = 3 * 0.9220
    const Posed unit{{0.2, -0.4, 0.1, 0.8}, {1, 2, 3}};
    Vec3d p{4, -1, 2}, y, yu;
    cpu::poseApply<double>(std::span(&a, 1), std::span(&p, 1), std::span(&y, 1));
    cpu::poseApply<double>(std::span(&unit, 1), std::span(&p, 1), std::span(&yu, 1));
    CHECK(diffV(y, ev(yu)) < 1e-14);
    Posed c, inv;
    cpu::poseCompose<double>(std::span(&a, 1), std::span(&a, 1), std::span(&c, 1));
    CHECK(std::sqrt(c.q.x * c.q.x + c.q.y * c.q.y + c.q.z * c.q.z + c.q.w * c.q.w) == Approx(9 * 0.85).epsilon(1e-12));
    cpu::poseInverse<double>(std::span(&a, 1), std::span(&inv, 1));
    CHECK(inv.q.x == -a.q.x);
    CHECK(inv.q.w == a.q.w);
    CHECK(diffIso(inv, iso(unit).inverse()) < 1e-14);
}

TEST_CASE(
    "cpu: exponential coordinates against the Jacobian's closed form and series, round trips at 0, 1e-7, "
    "pi - 1e-6 and pi",
    "[cpu][pose]") {
    const auto poses = posesD(300, 6);
    std::vector<ExpCoordsd> e(poses.size());
    std::vector<Posed> back(poses.size());
    cpu::poseToExpCoords<double>(poses, e);
    cpu::poseFromExpCoords<double>(e, back);
    for (std::size_t i = 0; i < poses.size(); ++i) {
        INFO(i);
        const Eigen::Vector3d phi = ev(e[i].rotvec), v = ev(e[i].v), t = ev(poses[i].t);
        CHECK(phi.norm() <= kPi + 1e-15);
        // The rotation vector is toRotvec's; t = J_l(phi) v by the closed form and by the series.
        Quatd fromPhi;
        cpu::fromRotvec<double>(std::span(&e[i].rotvec, 1), std::span(&fromPhi, 1));
        CHECK(quatDiff(fromPhi, poses[i].q) < 1e-13);
        if (phi.norm() > 1e-3)  // the closed form cancels below (1 - cos)
            CHECK((leftJacobian(phi) * v - t).cwiseAbs().maxCoeff() < 1e-12);
        CHECK((leftJacobianSeries(phi) * v - t).cwiseAbs().maxCoeff() < 1e-12);
        CHECK(quatDiff(back[i].q, poses[i].q) < 1e-13);
        CHECK(diffV(back[i].t, t) < 1e-12);
    }
    // Closed forms: a pure translation has v = t; a translation along the axis is unchanged; at pi
    // about z, t = (2, 0, 0) gives v = (1, -pi/2, 0)... checked as J v = t with J from the series.
    Posed pure{{0, 0, 0, 1}, {1, -2, 3}};
    ExpCoordsd x;
    cpu::poseToExpCoords<double>(std::span(&pure, 1), std::span(&x, 1));
    CHECK(diffV(x.v, Eigen::Vector3d(1, -2, 3)) == 0);
    CHECK(diffV(x.rotvec, Eigen::Vector3d::Zero()) == 0);
    for (double th : {1e-7, 0.3, kPi - 1e-6, kPi}) {
        Posed along{unitAxisAngle({0, 0, 1}, th), {0, 0, 2.5}};
        cpu::poseToExpCoords<double>(std::span(&along, 1), std::span(&x, 1));
        CHECK(diffV(x.v, Eigen::Vector3d(0, 0, 2.5)) < 1e-15);
        // Perpendicular: J_l^-1 (2, 0, 0) = (1 - (th/2) cot(th/2)) * ... against Eigen's inverse of the series.
        Posed perp{unitAxisAngle({0, 0, 1}, th), {2, 0, 0}};
        cpu::poseToExpCoords<double>(std::span(&perp, 1), std::span(&x, 1));
        const Eigen::Vector3d want = leftJacobianSeries(Eigen::Vector3d(0, 0, th)).inverse() * Eigen::Vector3d(2, 0, 0);
        CHECK(diffV(x.v, want) < 1e-13);
        CHECK(x.rotvec.z == Approx(th).epsilon(1e-15));
    }
}

TEST_CASE("cpu: poseFromExpCoords of long rotation vectors keeps the unreduced angle in J_l", "[cpu][pose]") {
    for (double th : {4.0, 10.0, 100.0, 1e4}) {
        const Eigen::Vector3d phi = Eigen::Vector3d(1, 2, -2).normalized() * th, v(0.5, -1, 2);
        ExpCoordsd e{{phi.x(), phi.y(), phi.z()}, {v.x(), v.y(), v.z()}};
        Posed p;
        cpu::poseFromExpCoords<double>(std::span(&e, 1), std::span(&p, 1));
        INFO(th);
        CHECK(diffV(p.t, leftJacobian(phi) * v) < 1e-12 * std::max(1.0, th));
        if (th < 20) CHECK(diffV(p.t, leftJacobianSeries(phi) * v) < 1e-9);
        Quatd q;
        cpu::fromRotvec<double>(std::span(&e.rotvec, 1), std::span(&q, 1));
        CHECK(quatDiff(p.q, q) == 0);
    }
}

TEST_CASE("cpu: dual quaternions: 1/2 t q, q and -q, any scale, zero real part refused", "[cpu][pose]") {
    const auto poses = posesD(100, 7);
    std::vector<DualQuatd> d(poses.size());
    std::vector<Posed> back(poses.size());
    cpu::poseToDualQuat<double>(poses, d);
    cpu::poseFromDualQuat<double>(d, back);
    for (std::size_t i = 0; i < poses.size(); ++i) {
        INFO(i);
        const Eigen::Quaterniond r(d[i].real.w, d[i].real.x, d[i].real.y, d[i].real.z);
        CHECK(d[i].real.w >= 0);
        CHECK(std::fabs(r.norm() - 1) < 1e-15);
        // d = 1/2 (t, 0) r, so 2 d conj(r) = (t, 0) (Eigen's Hamilton product).
        const Eigen::Quaterniond du(d[i].dual.w, d[i].dual.x, d[i].dual.y, d[i].dual.z);
        const Eigen::Quaterniond tq = du * r.conjugate();
        CHECK((2 * tq.vec() - ev(poses[i].t)).cwiseAbs().maxCoeff() < 1e-13);
        CHECK(std::fabs(tq.w()) < 1e-14);
        CHECK(quatDiff(back[i].q, poses[i].q) < 1e-14);
        CHECK(diffV(back[i].t, ev(poses[i].t)) < 1e-13);
        // -(r, d) and k (r, d) are the same transform.
        DualQuatd neg{{-d[i].real.x, -d[i].real.y, -d[i].real.z, -d[i].real.w},
                      {-d[i].dual.x, -d[i].dual.y, -d[i].dual.z, -d[i].dual.w}};
        DualQuatd big{{3 * d[i].real.x, 3 * d[i].real.y, 3 * d[i].real.z, 3 * d[i].real.w},
                      {3 * d[i].dual.x, 3 * d[i].dual.y, 3 * d[i].dual.z, 3 * d[i].dual.w}};
        Posed pn, pb;
        cpu::poseFromDualQuat<double>(std::span(&neg, 1), std::span(&pn, 1));
        cpu::poseFromDualQuat<double>(std::span(&big, 1), std::span(&pb, 1));
        CHECK(quatDiff(pn.q, back[i].q) == 0);
        CHECK(pn.q.w >= 0);
        CHECK(diffV(pn.t, ev(back[i].t)) < 1e-14);
        CHECK(diffV(pb.t, ev(back[i].t)) < 1e-13);
    }
    // q and -q give the same dual quaternion (the canonical real part).
    Posed p{{0.1, 0.2, -0.3, -0.9}, {1, 2, 3}}, pm{{-0.1, -0.2, 0.3, 0.9}, {1, 2, 3}};
    DualQuatd a, b;
    cpu::poseToDualQuat<double>(std::span(&p, 1), std::span(&a, 1));
    cpu::poseToDualQuat<double>(std::span(&pm, 1), std::span(&b, 1));
    CHECK(quatDiff(a.dual, b.dual) == 0);
    CHECK(a.dual.x == b.dual.x);
    std::vector<DualQuat> bad = {
        {{0, 0, 0, 1}, {0, 0, 0, 0}}, {{0, 0, 0, 1}, {1, 0, 0, 0}}, {{0, 0, 0, 0}, {1, 0, 0, 0}}};
    std::vector<Pose> out(3, Pose::identity());
    REQUIRE_THROWS_WITH(cpu::poseFromDualQuat<float>(bad, out), Catch::Contains("`d[2]`") && Catch::Contains("zero"));
    CHECK(out[0].q.w == 1);  // nothing written
    CHECK(out[0].t.x == 0);
}

TEST_CASE("cpu: poseFromMatrix4 refuses a bad last row, det <= 0 and non-finite entries, naming the index",
          "[cpu][pose]") {
    const auto poses = posesD(4, 8);
    std::vector<Mat4d> m(4);
    cpu::poseToMatrix4<double>(poses, m);
    std::vector<Posed> out(4);
    REQUIRE_NOTHROW(cpu::poseFromMatrix4<double>(m, out));
    auto refused = [&](std::vector<Mat4d> bad, const std::string& what) {
        std::vector<Posed> o(4, Posed::identity());
        REQUIRE_THROWS_WITH(cpu::poseFromMatrix4<double>(bad, o), Catch::Contains("`m[2]`") && Catch::Contains(what));
        CHECK(o[0].q.w == 1);
    };
    auto b = m;
    b[2].m[14] = 1e-9;
    refused(b, "last row");
    b = m;
    b[2].m[15] = 2;
    refused(b, "last row");
    b = m;
    for (int c = 0; c < 3; ++c) b[2].m[4 * c] = -b[2].m[4 * c];  // a reflection
    refused(b, "determinant");
    b = m;
    for (int k : {0, 1, 2, 4, 5, 6, 8, 9, 10}) b[2].m[k] = 0;
    refused(b, "determinant");
    b = m;
    b[2].m[7] = kNan;
    refused(b, "non-finite");
    b = m;
    b[2].m[1] = std::numeric_limits<double>::infinity();
    refused(b, "non-finite");
    // A scaled, sheared rotation with det > 0 is accepted: the rotation scipy's from_matrix gives.
    b = m;
    for (int k : {0, 1, 2, 4, 5, 6, 8, 9, 10}) b[1].m[k] *= 2.5;
    std::vector<Posed> o(4);
    cpu::poseFromMatrix4<double>(b, o);
    CHECK(quatDiff(o[1].q, poses[1].q) < 1e-13);
}

TEST_CASE("cpu: non-finite pose input gives NaN and sizes are checked", "[cpu][pose]") {
    std::vector<Pose> p = {{{0, 0, 0, 1}, {float(kNan), 0, 0}}, {{0, 0, 0, 1}, {1, 2, 3}}};
    std::vector<Pose> o(2);
    cpu::poseInverse<float>(p, o);
    CHECK(std::isnan(o[0].q.x));
    CHECK(std::isnan(o[0].t.z));
    CHECK(o[1].t.x == -1);
    std::vector<Mat4> m(2);
    cpu::poseToMatrix4<float>(p, m);
    CHECK(std::isnan(m[0].m[15]));
    std::vector<Pose> one(1);
    CHECK_THROWS_AS(cpu::poseInverse<float>(p, one), InvalidArgument);
}

// ---- GPU against the CPU reference -------------------------------------------------------------------

namespace {

/// Runs every pose operation on the GPU and on the CPU reference (double) for n poses; checks each
/// with the catalog's metric and bound.
void gpuAgainstCpu(std::size_t n, unsigned seed) {
    Context& ctx = quatvk_test::gpu();
    const std::vector<Pose> a = toF(posesD(n, seed)), b = toF(posesD(n, seed + 1));
    const std::vector<Posed> ad = toD(a), bd = toD(b);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-30, 30);
    std::vector<Vec3> p(n);
    std::vector<Vec3d> pd(n);
    for (std::size_t i = 0; i < n; ++i) {
        p[i] = {float(u(rng)), float(u(rng)), float(u(rng))};
        pd[i] = {p[i].x, p[i].y, p[i].z};
    }
    INFO("n = " << n);
    for (int bc = 0; bc < 2; ++bc) {
        if (bc && n == 0) continue;
        INFO("broadcast " << bc);
        std::span<const Pose> pa = bc ? std::span<const Pose>(a).first(1) : std::span<const Pose>(a);
        std::span<const Posed> pad = bc ? std::span<const Posed>(ad).first(1) : std::span<const Posed>(ad);
        std::vector<Vec3> g(n);
        std::vector<Vec3d> c(n);
        gpu::poseApply(ctx, pa, p, g);
        cpu::poseApply<double>(pad, pd, c);
        for (std::size_t i = 0; i < n; ++i) CHECK(compare::point(g[i], c[i]) <= kPointRelTol);
        gpu::poseApplyInverse(ctx, pa, p, g);
        cpu::poseApplyInverse<double>(pad, pd, c);
        for (std::size_t i = 0; i < n; ++i) CHECK(compare::point(g[i], c[i]) <= kPointRelTol);
        std::vector<Pose> gc(n);
        std::vector<Posed> cc(n);
        gpu::poseCompose(ctx, pa, b, gc);
        cpu::poseCompose<double>(pad, bd, cc);
        for (std::size_t i = 0; i < n; ++i) CHECK(compare::pose(gc[i], cc[i]) <= kPoseTol);
        gpu::poseCompose(ctx, b, pa, gc);
        cpu::poseCompose<double>(bd, pad, cc);
        for (std::size_t i = 0; i < n; ++i) CHECK(compare::pose(gc[i], cc[i]) <= kPoseTol);
    }
    std::vector<Pose> gp(n);
    std::vector<Posed> cp(n);
    gpu::poseInverse(ctx, a, gp);
    cpu::poseInverse<double>(ad, cp);
    for (std::size_t i = 0; i < n; ++i) CHECK(compare::pose(gp[i], cp[i]) <= kPoseTol);

    std::vector<Mat4> gm(n);
    std::vector<Mat4d> cm(n);
    gpu::poseToMatrix4(ctx, a, gm);
    cpu::poseToMatrix4<double>(ad, cm);
    for (std::size_t i = 0; i < n; ++i) CHECK(compare::matrix4(gm[i], cm[i]) <= kPoseTol);
    std::vector<Mat4> fm(n);
    cpu::poseToMatrix4<float>(a, fm);
    std::vector<Mat4d> fmd(n);
    for (std::size_t i = 0; i < n; ++i)
        for (int k = 0; k < 16; ++k) fmd[i].m[k] = fm[i].m[k];
    gpu::poseFromMatrix4(ctx, fm, gp);
    cpu::poseFromMatrix4<double>(fmd, cp);
    for (std::size_t i = 0; i < n; ++i) {
        CHECK(compare::pose(gp[i], cp[i]) <= kPoseTol);
        CHECK(gp[i].q.w >= 0);
    }

    std::vector<ExpCoords> ge(n);
    std::vector<ExpCoordsd> ce(n);
    gpu::poseToExpCoords(ctx, a, ge);
    cpu::poseToExpCoords<double>(ad, ce);
    for (std::size_t i = 0; i < n; ++i) CHECK(compare::expCoords(ge[i], ce[i]) <= kExpCoordsTol);
    std::vector<ExpCoords> fe(n);
    cpu::poseToExpCoords<float>(a, fe);
    std::vector<ExpCoordsd> fed(n);
    for (std::size_t i = 0; i < n; ++i)
        fed[i] = {{fe[i].rotvec.x, fe[i].rotvec.y, fe[i].rotvec.z}, {fe[i].v.x, fe[i].v.y, fe[i].v.z}};
    gpu::poseFromExpCoords(ctx, fe, gp);
    cpu::poseFromExpCoords<double>(fed, cp);
    for (std::size_t i = 0; i < n; ++i) {
        CHECK(compare::pose(gp[i], cp[i]) <= kPoseTol);
        CHECK(gp[i].q.w >= 0);
    }

    std::vector<DualQuat> gd(n);
    std::vector<DualQuatd> cd(n);
    gpu::poseToDualQuat(ctx, a, gd);
    cpu::poseToDualQuat<double>(ad, cd);
    for (std::size_t i = 0; i < n; ++i) {
        CHECK(compare::dualQuat(gd[i], cd[i]) <= kPoseTol);
        CHECK(gd[i].real.w >= 0);
    }
    std::vector<DualQuat> fd(n);
    cpu::poseToDualQuat<float>(a, fd);
    std::vector<DualQuatd> fdd(n);
    for (std::size_t i = 0; i < n; ++i)
        fdd[i] = {{fd[i].real.x, fd[i].real.y, fd[i].real.z, fd[i].real.w},
                  {fd[i].dual.x, fd[i].dual.y, fd[i].dual.z, fd[i].dual.w}};
    gpu::poseFromDualQuat(ctx, fd, gp);
    cpu::poseFromDualQuat<double>(fdd, cp);
    for (std::size_t i = 0; i < n; ++i) CHECK(compare::pose(gp[i], cp[i]) <= kPoseTol);
}

}  // namespace

TEST_CASE("gpu: every pose operation against the CPU reference, N = 0, 1, 3, 63, 65, 257, one pose broadcast",
          "[gpu][pose]") {
    for (std::size_t n : {0, 1, 3, 63, 65, 257}) gpuAgainstCpu(n, unsigned(10 + n));
}

TEST_CASE("gpu: pose conversions of q and -q agree, edge angles round trip, non-finite gives NaN", "[gpu][pose]") {
    Context& ctx = quatvk_test::gpu();
    std::vector<Pose> p = toF(posesD(40, 20));
    std::vector<Pose> m(p.size());
    for (std::size_t i = 0; i < p.size(); ++i) m[i] = {{-p[i].q.x, -p[i].q.y, -p[i].q.z, -p[i].q.w}, p[i].t};
    std::vector<DualQuat> d1(p.size()), d2(p.size());
    gpu::poseToDualQuat(ctx, p, d1);
    gpu::poseToDualQuat(ctx, m, d2);
    std::vector<ExpCoords> e1(p.size()), e2(p.size());
    gpu::poseToExpCoords(ctx, p, e1);
    gpu::poseToExpCoords(ctx, m, e2);
    std::vector<Pose> back(p.size());
    gpu::poseFromExpCoords(ctx, e1, back);
    for (std::size_t i = 0; i < p.size(); ++i) {
        INFO(i);
        CHECK(quatDiff(d1[i].real, d2[i].real) <= 1e-7);
        CHECK(compare::expCoords(e2[i], {{e1[i].rotvec.x, e1[i].rotvec.y, e1[i].rotvec.z},
                                         {e1[i].v.x, e1[i].v.y, e1[i].v.z}}) <= kExpCoordsTol);
        // The rotation contract for the round trip: quaternion components within kQuatTol.
        CHECK(quatDiff(back[i].q, p[i].q) <= kQuatTol);
        Posed want = toD(std::vector<Pose>{p[i]})[0];
        want.q = cpu::canonical(want.q);  // the conversion's sign
        CHECK(compare::pose(back[i], want) <= kPoseTol);
    }
    std::vector<Pose> bad = {{{0, 0, 0, 1}, {std::numeric_limits<float>::infinity(), 0, 0}},
                             {{float(kNan), 0, 0, 1}, {0, 0, 0}}};
    std::vector<Vec3> pts = {{1, 2, 3}, {1, 2, 3}}, y(2);
    gpu::poseApply(ctx, bad, pts, y);
    CHECK(std::isnan(y[0].x));
    CHECK(std::isnan(y[1].z));
    std::vector<Mat4> mm(2);
    gpu::poseToMatrix4(ctx, bad, mm);
    for (int k = 0; k < 16; ++k) CHECK(std::isnan(mm[0].m[k]));
}

TEST_CASE("gpu: poseFromExpCoords of rotation vectors beyond 16 rad (the host's double) agrees with the CPU",
          "[gpu][pose]") {
    Context& ctx = quatvk_test::gpu();
    std::vector<ExpCoords> e;
    for (float th : {15.9f, 16.1f, 100.0f, 3e4f, 1e30f})
        e.push_back({{0.6f * th, -0.8f * th, 0.0f}, {1.0f, 2.0f, -0.5f}});
    std::vector<Pose> g(e.size());
    std::vector<Posed> c(e.size());
    std::vector<ExpCoordsd> ed(e.size());
    for (std::size_t i = 0; i < e.size(); ++i)
        ed[i] = {{e[i].rotvec.x, e[i].rotvec.y, e[i].rotvec.z}, {e[i].v.x, e[i].v.y, e[i].v.z}};
    gpu::poseFromExpCoords(ctx, e, g);
    cpu::poseFromExpCoords<double>(ed, c);
    for (std::size_t i = 0; i < e.size(); ++i) {
        INFO(i);
        CHECK(compare::pose(g[i], c[i]) <= kPoseTol);
    }
}

TEST_CASE("gpu: poseFromMatrix4 and poseFromDualQuat refuse bad elements naming the index, nothing written",
          "[gpu][pose]") {
    Context& ctx = quatvk_test::gpu();
    std::vector<Mat4> m(70);
    cpu::poseToMatrix4<float>(toF(posesD(70, 30)), m);
    std::vector<Pose> out(70, Pose::identity());
    m[66].m[12] = 1;
    REQUIRE_THROWS_WITH(gpu::poseFromMatrix4(ctx, m, out), Catch::Contains("poseFromMatrix4") &&
                                                               Catch::Contains("`m[66]`") &&
                                                               Catch::Contains("last row"));
    m[66].m[12] = 0;
    for (int c = 0; c < 3; ++c) m[65].m[4 * c + 1] = -m[65].m[4 * c + 1];
    REQUIRE_THROWS_WITH(gpu::poseFromMatrix4(ctx, m, out),
                        Catch::Contains("`m[65]`") && Catch::Contains("determinant"));
    m[65] = m[64];
    m[3].m[5] = float(kNan);
    REQUIRE_THROWS_WITH(gpu::poseFromMatrix4(ctx, m, out), Catch::Contains("`m[3]`") && Catch::Contains("non-finite"));
    for (const Pose& o : out) CHECK(o.q.w == 1);
    std::vector<DualQuat> d(5, DualQuat{{0, 0, 0, 1}, {0, 0, 0, 0}});
    d[4].real.w = 0;
    std::vector<Pose> od(5, Pose::identity());
    REQUIRE_THROWS_WITH(gpu::poseFromDualQuat(ctx, d, od), Catch::Contains("`d[4]`") && Catch::Contains("zero real"));
}

// ---- quatvk convert --from / --to pose, matrix4, exp, dualquat -------------------------------------------

TEST_CASE("cli: convert among pose, matrix4, exp and dualquat with --check", "[cli][gpu][pose]") {
    using quatvk_test::numbers;
    using quatvk_test::runCli;
    // 90 degrees about z, translation (1, 2, 3); a pose with -q (the same transform, w < 0).
    const double h = std::sqrt(0.5);
    const std::string poses = "0,0," + std::to_string(h) + "," + std::to_string(h) + ",1,2,3\n0,0,-" +
                              std::to_string(h) + ",-" + std::to_string(h) + ",1,2,3\n";
    auto m = runCli("convert --from pose --to matrix4 --check", poses);
    REQUIRE(m.rc == 0);
    CHECK_THAT(m.err, Catch::Contains("check: 4x4 matrix entries max error"));
    auto v = numbers(m.out);
    REQUIRE(v.size() == 32);
    const double want[16] = {0, -1, 0, 1, 1, 0, 0, 2, 0, 0, 1, 3, 0, 0, 0, 1};
    for (int k = 0; k < 32; ++k) CHECK(v[k] == Approx(want[k % 16]).margin(1e-6));

    auto e = runCli("convert --from pose --to exp --check --device cpu", poses);
    REQUIRE(e.rc == 0);
    auto ev6 = numbers(e.out);
    REQUIRE(ev6.size() == 12);
    CHECK(ev6[2] == Approx(kPi / 2).margin(1e-6));
    // v = J_l^-1 t, and t = J_l v (the closed form): check t back through the exp kind.
    auto back = runCli("convert --from exp --to pose --check", e.out);
    REQUIRE(back.rc == 0);
    auto p = numbers(back.out);
    REQUIRE(p.size() == 14);
    for (int k = 0; k < 14; ++k) CHECK(p[k] == Approx(std::vector<double>{0, 0, h, h, 1, 2, 3}[k % 7]).margin(2e-6));

    auto d = runCli("convert --from matrix4 --to dualquat --check", m.out);
    REQUIRE(d.rc == 0);
    auto dq = numbers(d.out);
    REQUIRE(dq.size() == 16);
    // dual = 1/2 (t, 0) q: with q = (0, 0, h, h), t = (1, 2, 3): 1/2 (h (1 + 2), h (2 - 1), 3h, -3h).
    const double wantD[8] = {0, 0, h, h, 1.5 * h, 0.5 * h, 1.5 * h, -1.5 * h};
    for (int k = 0; k < 16; ++k) CHECK(dq[k] == Approx(wantD[k % 8]).margin(1e-6));
    auto pd = runCli("convert --from dualquat --to pose --check", d.out);
    REQUIRE(pd.rc == 0);
    CHECK(numbers(pd.out).size() == 14);

    auto badRow = runCli("convert --from matrix4 --to pose",
                         "1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1\n1,0,0,0,0,1,0,0,0,0,1,0,0,0,1,1\n");
    CHECK(badRow.rc == 2);
    CHECK_THAT(badRow.err, Catch::Contains("<stdin>:2") && Catch::Contains("last row"));
    CHECK(badRow.out.empty());
    auto refl = runCli("convert --from matrix4 --to pose", "-1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1\n");
    CHECK(refl.rc == 2);
    CHECK_THAT(refl.err, Catch::Contains("<stdin>:1") && Catch::Contains("determinant"));
    auto zero = runCli("convert --from dualquat --to pose", "0,0,0,0,1,0,0,0\n");
    CHECK(zero.rc == 2);
    CHECK_THAT(zero.err, Catch::Contains("<stdin>:1") && Catch::Contains("real part"));
    auto zq = runCli("convert --from pose --to exp", "0,0,0,1,1,2,3\n0,0,0,0,1,2,3\n");
    CHECK(zq.rc == 2);
    CHECK_THAT(zq.err, Catch::Contains("<stdin>:2") && Catch::Contains("zero"));
    auto mixed = runCli("convert --from pose --to quat", "0,0,0,1,1,2,3\n");
    CHECK(mixed.rc == 2);
    CHECK_THAT(mixed.err, Catch::Contains("convert only among themselves"));
    auto cols = runCli("convert --from pose --to matrix4", "0,0,0,1\n");
    CHECK(cols.rc == 2);
    CHECK_THAT(cols.err, Catch::Contains("poses"));
}

TEST_CASE("gpu: pose kernels give the same bytes fast and plain, in small chunks and batches, staged",
          "[gpu][pose][fastpath]") {
    ContextOptions so;
    so.maxBindingBytes = 2048;  // chunk boundaries at a few dozen items (Mat4: 32 per chunk)
    so.maxBatchBytes = 16384;   // and several batches
    Context small = quatvk_test::makeContext(so);
    ContextOptions st;
    st.forceStaging = true;
    Context staged = quatvk_test::makeContext(st);
    Context& direct = quatvk_test::gpu();
    auto& impl = quatvk::detail::implOf(direct);
    const bool haveInt64 = impl.dev.shaderInt64, haveScalar = impl.dev.scalarBlockLayout;
    for (std::size_t n : {5, 257, 1001}) {
        const std::vector<Pose> a = toF(posesD(n, unsigned(40 + n))), b = toF(posesD(n, unsigned(41 + n)));
        std::vector<Vec3> p(n);
        for (std::size_t i = 0; i < n; ++i) p[i] = {float(i % 7) - 3, float(i % 5) * 0.5f, -float(i % 3)};
        auto run = [&](Context& ctx) {
            std::vector<Vec3> y(n), yb(n);
            std::vector<Pose> c(n), cb(n), fe(n);
            std::vector<Mat4> m(n);
            std::vector<ExpCoords> e(n);
            std::vector<DualQuat> d(n);
            gpu::poseApply(ctx, a, p, y);
            gpu::poseApplyInverse(ctx, std::span<const Pose>(a).first(1), p, yb);
            gpu::poseCompose(ctx, a, b, c);
            gpu::poseCompose(ctx, a, std::span<const Pose>(b).first(1), cb);
            gpu::poseToMatrix4(ctx, a, m);
            gpu::poseToExpCoords(ctx, a, e);
            gpu::poseFromExpCoords(ctx, e, fe);
            gpu::poseToDualQuat(ctx, a, d);
            std::string bytes;
            auto add = [&](const auto& v) {
                bytes.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(v[0]));
            };
            add(y), add(yb), add(c), add(cb), add(m), add(e), add(fe), add(d);
            return bytes;
        };
        INFO("n = " << n);
        const std::string ref = run(direct);
        CHECK(run(small) == ref);
        CHECK(run(staged) == ref);
        impl.dev.shaderInt64 = false;  // the plain variant
        const std::string plain = run(direct);
        impl.dev.shaderInt64 = haveInt64;
        impl.dev.scalarBlockLayout = haveScalar;
        CHECK(plain == ref);
    }
}

TEST_CASE("cli: rotate --pose applies rigid transforms, one pose or one per point, with --check", "[cli][gpu][pose]") {
    using quatvk_test::numbers;
    using quatvk_test::runCli;
    const std::string dir = quatvk_test::tempDir("pose_rotate");
    const double h = std::sqrt(0.5);
    // 90 degrees about z, then (1, 2, 3): (1, 0, 0) -> (1, 3, 3); (0, 1, 0) -> (0, 2, 3).
    const std::string pose =
        quatvk_test::writeFile(dir, "pose.csv", "0,0," + std::to_string(h) + "," + std::to_string(h) + ",1,2,3\n");
    const std::string two = quatvk_test::writeFile(
        dir, "two.csv", "0,0," + std::to_string(h) + "," + std::to_string(h) + ",1,2,3\n0,0,0,1,0,0,0\n");
    auto r = runCli("rotate --pose " + pose + " --points - --check", "1,0,0\n0,1,0\n");
    REQUIRE(r.rc == 0);
    CHECK_THAT(r.err, Catch::Contains("check: points (relative)"));
    auto v = numbers(r.out);
    REQUIRE(v.size() == 6);
    const double want[6] = {1, 3, 3, 0, 2, 3};
    for (int k = 0; k < 6; ++k) CHECK(v[k] == Approx(want[k]).margin(1e-6));
    auto each = runCli("rotate --pose " + two + " --points - --device cpu", "1,0,0\n5,6,7\n");
    REQUIRE(each.rc == 0);
    auto w = numbers(each.out);
    REQUIRE(w.size() == 6);
    CHECK(w[3] == 5);
    CHECK(w[5] == 7);
    auto both = runCli("rotate --pose " + pose + " --quat " + pose + " --points -", "1,0,0\n");
    CHECK(both.rc == 2);
    CHECK_THAT(both.err, Catch::Contains("one of --quat and --pose"));
    const std::string zero = quatvk_test::writeFile(dir, "zero.csv", "0,0,0,0,1,2,3\n");
    auto z = runCli("rotate --pose " + zero + " --points -", "1,0,0\n");
    CHECK(z.rc == 2);
    CHECK_THAT(z.err, Catch::Contains("zero.csv:1") && Catch::Contains("zero"));
    auto rows = runCli("rotate --pose " + two + " --points -", "1,0,0\n1,0,0\n1,0,0\n");
    CHECK(rows.rc == 2);
    CHECK_THAT(rows.err, Catch::Contains("give one pose, or one per point"));
}
