// CPU reference: Euler sequences and Euler angle conversions (scipy semantics), checked against
// Eigen, closed forms derived by hand, round trips and gimbal lock in all 24 sequences.
#include <catch2/catch.hpp>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include "quatvk/cpu.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/tolerances.hpp"
#include "support.hpp"

using quatvk::EulerSeq;
using quatvk::Quat;
using quatvk::Quatd;
using quatvk::Vec3;
using quatvk::Vec3d;
namespace cpu = quatvk::cpu;
using quatvk_test::rotationDistance;

namespace {

using quatvk_test::kPi;
using quatvk_test::maxAbsDiff;

std::vector<EulerSeq> allSeqs() {
    std::size_t n = 0;
    const EulerSeq* s = EulerSeq::all(&n);
    return std::vector<EulerSeq>(s, s + n);
}

Quatd fromEulerOne(const Vec3d& a, const EulerSeq& seq) {
    std::vector<Vec3d> in{a};
    std::vector<Quatd> out(1);
    cpu::fromEuler<double>(in, seq, out);
    return out[0];
}

Vec3d toEulerOne(const Quatd& q, const EulerSeq& seq, bool* locked = nullptr) {
    std::vector<Quatd> in{q};
    std::vector<Vec3d> out(1);
    std::vector<std::uint8_t> g(1, 7);
    cpu::toEuler<double>(in, seq, out, g);
    if (locked) *locked = g[0] != 0;
    REQUIRE((g[0] == 0 || g[0] == 1));
    return out[0];
}

Eigen::Vector3d basis(int axis) { return Eigen::Vector3d::Unit(axis); }

/// Independent reference: the rotation matrix composed from elementary rotations with Eigen.
Eigen::Matrix3d eigenEuler(const Vec3d& a, const EulerSeq& s) {
    Eigen::Matrix3d r0 = Eigen::AngleAxisd(a.x, basis(s.axis[0])).toRotationMatrix();
    Eigen::Matrix3d r1 = Eigen::AngleAxisd(a.y, basis(s.axis[1])).toRotationMatrix();
    Eigen::Matrix3d r2 = Eigen::AngleAxisd(a.z, basis(s.axis[2])).toRotationMatrix();
    return s.intrinsic ? Eigen::Matrix3d(r0 * r1 * r2) : Eigen::Matrix3d(r2 * r1 * r0);
}

Eigen::Matrix3d eigenMatrix(const Quatd& q) {
    return Eigen::Quaterniond(q.w, q.x, q.y, q.z).normalized().toRotationMatrix();
}

/// |a - b| modulo 2 pi.
double angleDiff(double a, double b) {
    double d = std::fmod(std::fabs(a - b), 2 * kPi);
    return std::min(d, 2 * kPi - d);
}

/// The middle angle at which `seq` is locked: 0 and pi (proper Euler) or -pi/2 and pi/2 (Tait-Bryan).
std::vector<double> lockValues(const EulerSeq& s) {
    if (s.proper()) return {0.0, kPi};
    return {-kPi / 2, kPi / 2};
}

}  // namespace

TEST_CASE("EulerSeq: parse, name and all()", "[cpu]") {
    auto seqs = allSeqs();
    REQUIRE(seqs.size() == 24);
    std::set<std::string> names;
    int proper = 0, intrinsic = 0;
    for (const auto& s : seqs) {
        std::string n = s.name();
        names.insert(n);
        EulerSeq p = EulerSeq::parse(n);
        CHECK(p.name() == n);
        CHECK((p.axis[0] == s.axis[0] && p.axis[1] == s.axis[1] && p.axis[2] == s.axis[2]));
        CHECK(p.intrinsic == s.intrinsic);
        proper += s.proper();
        intrinsic += s.intrinsic;
    }
    CHECK(names.size() == 24);
    CHECK(proper == 12);
    CHECK(intrinsic == 12);

    EulerSeq e = EulerSeq::parse("zyx");
    CHECK((e.axis[0] == 2 && e.axis[1] == 1 && e.axis[2] == 0 && !e.intrinsic && !e.proper()));
    EulerSeq i = EulerSeq::parse("ZXZ");
    CHECK((i.axis[0] == 2 && i.axis[1] == 0 && i.axis[2] == 2 && i.intrinsic && i.proper()));
    CHECK(EulerSeq{}.name() == "xyz");
}

TEST_CASE("EulerSeq: bad sequences throw InvalidArgument naming them", "[cpu]") {
    for (const char* bad :
         {"", "x", "xy", "xyzx", "xxy", "xyy", "yyy", "xYz", "Xyz", "abc", "xy ", "XXZ", "x-z", "wxy"}) {
        INFO("sequence '" << bad << "'");
        std::string msg;
        try {
            EulerSeq::parse(bad);
        } catch (const quatvk::InvalidArgument& ex) {
            msg = ex.what();
        }
        CHECK_THAT(msg, Catch::Matchers::Contains("\"" + std::string(bad) + "\""));
        CHECK_THAT(msg, Catch::Matchers::Contains("x, y, z"));
    }
    // a hand-made invalid sequence is refused by the conversions too
    EulerSeq broken;
    broken.axis[1] = 0;  // "xxz"
    std::vector<Quatd> q(1);
    std::vector<Vec3d> a(1);
    CHECK_THROWS_AS(cpu::toEuler<double>(q, broken, a), quatvk::InvalidArgument);
    CHECK_THROWS_AS(cpu::fromEuler<double>(a, broken, q), quatvk::InvalidArgument);
}

TEST_CASE("fromEuler matches Eigen compositions in all 24 sequences", "[cpu]") {
    const std::vector<Vec3d> angles{
        {0.1, 0.2, 0.3}, {-2.0, 1.1, 2.9}, {3.0, -0.4, -1.7}, {0.0, 0.0, 0.0}, {7.0, -5.0, 4.0}};
    for (const auto& s : allSeqs()) {
        for (const auto& a : angles) {
            INFO(s.name() << " angles " << a.x << " " << a.y << " " << a.z);
            Quatd q = fromEulerOne(a, s);
            CHECK(q.w >= 0.0);
            CHECK((eigenMatrix(q) - eigenEuler(a, s)).cwiseAbs().maxCoeff() < 1e-14);
        }
    }
}

TEST_CASE("Euler closed forms (scipy values derived by hand)", "[cpu]") {
    const EulerSeq xyz = EulerSeq::parse("xyz"), XYZ = EulerSeq::parse("XYZ"), ZYX = EulerSeq::parse("ZYX");
    const double a = 0.7;
    // extrinsic "xyz" (a, 0, 0) -> rotation about x: (sin(a/2), 0, 0, cos(a/2))
    CHECK(maxAbsDiff(fromEulerOne({a, 0, 0}, xyz), Quatd{std::sin(a / 2), 0, 0, std::cos(a / 2)}) < 1e-16);
    CHECK(maxAbsDiff(fromEulerOne({0, a, 0}, xyz), Quatd{0, std::sin(a / 2), 0, std::cos(a / 2)}) < 1e-16);
    CHECK(maxAbsDiff(fromEulerOne({0, 0, a}, XYZ), Quatd{0, 0, std::sin(a / 2), std::cos(a / 2)}) < 1e-16);

    // roll r, pitch p, yaw y: extrinsic "xyz" (r, p, y) = intrinsic "ZYX" (y, p, r) = Rz(y) Ry(p) Rx(r),
    // whose quaternion is the textbook aerospace formula.
    const double r = 0.3, p = -0.5, y = 1.2;
    const double cr = std::cos(r / 2), sr = std::sin(r / 2), cp = std::cos(p / 2), sp = std::sin(p / 2);
    const double cy = std::cos(y / 2), sy = std::sin(y / 2);
    const Quatd rpy{sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy,
                    cr * cp * cy + sr * sp * sy};
    CHECK(maxAbsDiff(fromEulerOne({r, p, y}, xyz), rpy) < 1e-15);
    CHECK(maxAbsDiff(fromEulerOne({y, p, r}, ZYX), rpy) < 1e-15);
    Vec3d e1 = toEulerOne(rpy, xyz), e2 = toEulerOne(rpy, ZYX);
    CHECK((std::fabs(e1.x - r) < 1e-15 && std::fabs(e1.y - p) < 1e-15 && std::fabs(e1.z - y) < 1e-15));
    CHECK((std::fabs(e2.x - y) < 1e-15 && std::fabs(e2.y - p) < 1e-15 && std::fabs(e2.z - r) < 1e-15));

    // Ry(t) = Rz(pi/2) Rx(t) Rz(-pi/2): extrinsic "zxz" angles (-pi/2, t, pi/2)
    const double t = 0.7;
    Vec3d z = toEulerOne(Quatd{0, std::sin(t / 2), 0, std::cos(t / 2)}, EulerSeq::parse("zxz"));
    CHECK((std::fabs(z.x + kPi / 2) < 1e-15 && std::fabs(z.y - t) < 1e-15 && std::fabs(z.z - kPi / 2) < 1e-15));
    // Rz(c) alone in extrinsic "zyz": gimbal lock at 0, (c, 0, 0)
    bool locked = false;
    Vec3d zz = toEulerOne(Quatd{0, 0, std::sin(0.4), std::cos(0.4)}, EulerSeq::parse("zyz"), &locked);
    CHECK(locked);
    CHECK((std::fabs(zz.x - 0.8) < 1e-15 && zz.y == 0.0 && zz.z == 0.0));

    // Gimbal lock in "xyz" at pitch pi/2: Rz(c) Ry(pi/2) Rx(a) = Ry(pi/2) Rx(a - c), so scipy gives
    // (a - c, pi/2, 0); intrinsic "XYZ": Rx(a) Ry(pi/2) Rz(c) = Rx(a + c) Ry(pi/2) -> (a + c, pi/2, 0).
    Vec3d g1 = toEulerOne(fromEulerOne({0.3, kPi / 2, 0.2}, xyz), xyz, &locked);
    CHECK(locked);
    CHECK((std::fabs(g1.x - 0.1) < 1e-14 && std::fabs(g1.y - kPi / 2) < 1e-14 && g1.z == 0.0));
    Vec3d g2 = toEulerOne(fromEulerOne({0.3, kPi / 2, 0.2}, XYZ), XYZ, &locked);
    CHECK(locked);
    CHECK((std::fabs(g2.x - 0.5) < 1e-14 && std::fabs(g2.y - kPi / 2) < 1e-14 && g2.z == 0.0));
}

TEST_CASE("intrinsic = extrinsic with the sequence and the angles reversed", "[cpu]") {
    auto q = quatvk_test::randomQuatsd(100, 31);
    for (const auto& s : allSeqs()) {
        if (s.intrinsic) continue;
        EulerSeq rev = s;
        rev.intrinsic = true;
        std::swap(rev.axis[0], rev.axis[2]);
        for (std::size_t i = 0; i < q.size(); ++i) {
            INFO(s.name() << " vs " << rev.name() << " index " << i);
            Vec3d e = toEulerOne(q[i], s), r = toEulerOne(q[i], rev);
            CHECK(std::fabs(e.x - r.z) < 1e-13);
            CHECK(std::fabs(e.y - r.y) < 1e-13);
            CHECK(std::fabs(e.z - r.x) < 1e-13);
            CHECK(rotationDistance(fromEulerOne(e, s), fromEulerOne({e.z, e.y, e.x}, rev)) < 1e-14);
        }
    }
}

TEST_CASE("toEuler: round trip, ranges, sign invariance in all 24 sequences", "[cpu]") {
    auto q = quatvk_test::randomQuatsd(500, 32);
    std::vector<Vec3d> e(q.size());
    std::vector<std::uint8_t> g(q.size(), 9);
    std::vector<Quatd> back(q.size()), negq(q.size());
    std::vector<Vec3d> en(q.size());
    for (std::size_t i = 0; i < q.size(); ++i) negq[i] = {-q[i].x, -q[i].y, -q[i].z, -q[i].w};
    for (const auto& s : allSeqs()) {
        cpu::toEuler<double>(q, s, e, g);
        cpu::fromEuler<double>(e, s, back);
        cpu::toEuler<double>(negq, s, en);
        const double lo = s.proper() ? 0.0 : -kPi / 2, hi = s.proper() ? kPi : kPi / 2;
        std::size_t bad = 0;
        for (std::size_t i = 0; i < q.size(); ++i) {
            bool ok = rotationDistance(q[i], back[i]) < 1e-13 && back[i].w >= 0.0 && g[i] == 0 &&
                      std::fabs(e[i].x) <= kPi && std::fabs(e[i].z) <= kPi && e[i].y >= lo && e[i].y <= hi &&
                      e[i].x == en[i].x && e[i].y == en[i].y && e[i].z == en[i].z;
            if (!ok) {
                ++bad;
                UNSCOPED_INFO(s.name() << " index " << i << ": angles " << e[i].x << " " << e[i].y << " " << e[i].z
                                       << " gimbal " << int(g[i]) << " distance " << rotationDistance(q[i], back[i]));
            }
        }
        CHECK(bad == 0);
    }
}

TEST_CASE("toEuler inverts fromEuler inside scipy's ranges", "[cpu]") {
    // Angles strictly inside the ranges and away from gimbal lock are unique, so the exact angles
    // must come back. This pins down the ranges and the angle order of every sequence.
    for (const auto& s : allSeqs()) {
        const double lo = s.proper() ? 0.0 : -kPi / 2, hi = s.proper() ? kPi : kPi / 2;
        std::size_t bad = 0;
        for (int n = 0; n < 200; ++n) {
            double u = std::sin(n * 12.9898) * 0.5 + 0.5, v = std::sin(n * 78.233) * 0.5 + 0.5,
                   w = std::sin(n * 37.719) * 0.5 + 0.5;
            Vec3d a{-kPi + 2 * kPi * u * 0.999 + 1e-3, lo + 0.01 + (hi - lo - 0.02) * v,
                    -kPi + 2 * kPi * w * 0.999 + 1e-3};
            bool locked = true;
            Vec3d b = toEulerOne(fromEulerOne(a, s), s, &locked);
            // the outer angles lose digits as the middle angle nears lock: 1e-11 is ample at 0.01 rad
            if (locked || std::fabs(a.x - b.x) > 1e-11 || std::fabs(a.y - b.y) > 1e-11 ||
                std::fabs(a.z - b.z) > 1e-11) {
                ++bad;
                UNSCOPED_INFO(s.name() << " in " << a.x << " " << a.y << " " << a.z << " out " << b.x << " " << b.y
                                       << " " << b.z);
            }
        }
        CHECK(bad == 0);
    }
}

TEST_CASE("gimbal lock in every sequence: flag, third angle 0, rotation kept", "[cpu]") {
    for (const auto& s : allSeqs()) {
        for (double lock : lockValues(s)) {
            for (double offset : {0.0, 0.3 * quatvk::kGimbalEps, -0.3 * quatvk::kGimbalEps}) {
                // the offset moves the middle angle into the range (inwards from the lock value)
                double mid = lock + (lock == lockValues(s)[0] ? std::fabs(offset) : -std::fabs(offset));
                for (const Vec3d& outer : std::vector<Vec3d>{{0.4, 0, -1.3}, {-2.5, 0, 2.9}, {3.1, 0, 0.0}}) {
                    Vec3d a{outer.x, mid, outer.z};
                    INFO(s.name() << " angles " << a.x << " " << a.y << " " << a.z);
                    Quatd q = fromEulerOne(a, s);
                    bool locked = false;
                    Vec3d b = toEulerOne(q, s, &locked);
                    CHECK(locked);
                    CHECK(b.z == 0.0);
                    CHECK(std::fabs(b.y - mid) < 1e-9);
                    CHECK(std::fabs(b.x) <= kPi);
                    // the angles still describe the rotation (up to the offset of the middle angle)
                    double tol = offset == 0.0 ? 1e-14 : 4.0 * quatvk::kGimbalEps;
                    CHECK(rotationDistance(q, fromEulerOne(b, s)) < tol);
                }
            }
        }
    }
}

TEST_CASE("gimbal threshold: just outside kGimbalEps is not locked", "[cpu]") {
    for (const auto& s : allSeqs()) {
        for (double lock : lockValues(s)) {
            double mid = lock + (lock == lockValues(s)[0] ? 3.0 : -3.0) * quatvk::kGimbalEps;
            Vec3d a{0.4, mid, -1.3};
            INFO(s.name() << " middle " << mid);
            Quatd q = fromEulerOne(a, s);
            bool locked = true;
            Vec3d b = toEulerOne(q, s, &locked);
            CHECK_FALSE(locked);
            CHECK(b.z != 0.0);
            CHECK(rotationDistance(q, fromEulerOne(b, s)) < 1e-12);
        }
    }
}

TEST_CASE("toEuler: gimbal may be empty, sizes must match, N = 0 works", "[cpu]") {
    const EulerSeq s = EulerSeq::parse("ZXY");
    auto q = quatvk_test::randomQuatsd(5, 33);
    std::vector<Vec3d> a(5), a4(4), e0;
    std::vector<std::uint8_t> g4(4), g0;
    std::vector<Quatd> q0, q4(4);
    CHECK_NOTHROW(cpu::toEuler<double>(q, s, a));
    CHECK_NOTHROW(cpu::toEuler<double>(q, s, a, g0));
    CHECK_THROWS_AS(cpu::toEuler<double>(q, s, a4), quatvk::InvalidArgument);
    CHECK_THROWS_AS(cpu::toEuler<double>(q, s, a, g4), quatvk::InvalidArgument);
    CHECK_THROWS_AS(cpu::fromEuler<double>(a, s, q4), quatvk::InvalidArgument);
    try {
        cpu::toEuler<double>(q, s, a, g4);
    } catch (const quatvk::InvalidArgument& ex) {
        CHECK_THAT(std::string(ex.what()), Catch::Matchers::Contains("`gimbal`") && Catch::Matchers::Contains("4") &&
                                               Catch::Matchers::Contains("5"));
    }
    CHECK_NOTHROW(cpu::toEuler<double>(q0, s, e0, g0));
    CHECK_NOTHROW(cpu::fromEuler<double>(e0, s, q0));
}

TEST_CASE("Euler: float instantiation agrees with double", "[cpu]") {
    auto qf = quatvk_test::randomQuats(200, 34);
    std::vector<Quatd> qd(qf.size());
    for (std::size_t i = 0; i < qf.size(); ++i) qd[i] = {qf[i].x, qf[i].y, qf[i].z, qf[i].w};
    std::vector<Vec3> ef(qf.size());
    std::vector<Vec3d> ed(qf.size());
    std::vector<std::uint8_t> gf(qf.size()), gd(qf.size());
    std::vector<Quat> bf(qf.size());
    std::vector<Quatd> bd(qf.size());
    for (const auto& s : allSeqs()) {
        cpu::toEuler<float>(qf, s, ef, gf);
        cpu::toEuler<double>(qd, s, ed, gd);
        cpu::fromEuler<float>(ef, s, bf);
        cpu::fromEuler<double>(ed, s, bd);
        std::size_t bad = 0;
        for (std::size_t i = 0; i < qf.size(); ++i) {
            bool ok = gf[i] == gd[i] && angleDiff(ef[i].x, ed[i].x) <= 1e-6 && std::fabs(ef[i].y - ed[i].y) <= 1e-6 &&
                      angleDiff(ef[i].z, ed[i].z) <= 1e-6 &&
                      maxAbsDiff(Quatd{bf[i].x, bf[i].y, bf[i].z, bf[i].w}, bd[i]) <= 1e-6;
            bad += !ok;
        }
        INFO(s.name());
        CHECK(bad == 0);
    }
}
