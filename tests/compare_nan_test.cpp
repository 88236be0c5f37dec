// compare:: error measures count a NaN anywhere (result or reference) as out of tolerance: every
// measure returns NaN, which RowTracker (validate) and the CLI's Checker (--check) treat as a
// failure. std::max(e, NaN) returns e, which hid NaN results before.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/slerp.hpp"

using namespace quatvk;

namespace {
const float kNanF = std::numeric_limits<float>::quiet_NaN();
const double kNanD = std::numeric_limits<double>::quiet_NaN();
}  // namespace

TEST_CASE("compare: a NaN in any component of the result or the reference is out of tolerance", "[cpu][compare]") {
    for (int k = 0; k < 4; ++k) {
        INFO("component " << k);
        Quat g{0, 0, 0, 1};
        Quatd r{0, 0, 0, 1};
        CHECK(compare::quat(g, r, true) == 0);
        (&g.x)[k] = kNanF;
        CHECK(std::isnan(compare::quat(g, r, true)));
        CHECK(std::isnan(compare::quat(g, r, false)));
        Quat g2{0, 0, 0, 1};
        Quatd r2{0, 0, 0, 1};
        (&r2.x)[k] = kNanD;
        CHECK(std::isnan(compare::quat(g2, r2, true)));
        // Near w = 0 the -q alternative is tried: it must not hide the NaN either.
        Quat g3{1, 0, 0, 0};
        Quatd r3{1, 0, 0, 0};
        (&g3.x)[k] = kNanF;
        CHECK(std::isnan(compare::quat(g3, r3, true)));
        // SLERP / NLERP measures.
        Quat s{0, 0, 0, 1};
        (&s.x)[k] = kNanF;
        CHECK(std::isnan(compare::slerp(s, {0, 0, 0, 1}, {0, 0, 0, 1}, 0.5)));
        CHECK(std::isnan(compare::nlerp(s, {0, 0, 0, 1}, {0, 0, 0, 1}, 0.5)));
        CHECK(std::isnan(compare::slerp(s, {0, 0, 0, 1}, {1, 0, 0, 0}, 0.5)));  // dot 0: other arc tried
        CHECK(std::isnan(compare::nlerp(s, {0, 0, 0, 1}, {1, 0, 0, 0}, 0.5)));
        AxisAngle a{1, 0, 0, 0.5f};
        (&a.x)[k] = kNanF;
        CHECK(std::isnan(compare::axisAngle(a, {1, 0, 0, 0.5})));
        AxisAngle api{1, 0, 0, 3.14159265f};
        (&api.x)[k] = kNanF;
        CHECK(std::isnan(compare::axisAngle(api, {1, 0, 0, 3.14159265358979})));
    }
    for (int k = 0; k < 9; ++k) {
        INFO("matrix entry " << k);
        Mat3 g{};
        Mat3d r{};
        for (int i = 0; i < 3; ++i) g.m[4 * i] = 1, r.m[4 * i] = 1;
        CHECK(compare::matrix(g, r) == 0);
        g.m[k] = kNanF;
        CHECK(std::isnan(compare::matrix(g, r)));
        g.m[k] = r.m[k] == 1 ? 1.0f : 0.0f;
        r.m[k] = kNanD;
        CHECK(std::isnan(compare::matrix(g, r)));
    }
    EulerSeq seq = EulerSeq::parse("xyz");
    for (int k = 0; k < 3; ++k) {
        INFO("vector component " << k);
        Vec3 v{0.1f, 0.2f, 0.3f};
        Vec3d vd{0.1, 0.2, 0.3};
        (&v.x)[k] = kNanF;
        CHECK(std::isnan(compare::rotvec(v, vd)));
        CHECK(std::isnan(compare::point(v, vd)));
        CHECK(std::isnan(compare::euler(v, false, vd, false, seq)));
        CHECK(std::isnan(compare::euler(v, true, vd, false, seq)));  // gimbal path: rotation distance
        Vec3 pi{3.14159265f, 0, 0};
        (&pi.x)[k] = kNanF;
        CHECK(std::isnan(compare::rotvec(pi, {3.14159265358979, 0, 0})));  // angle pi: -v tried
        Vec3 ok{0.1f, 0.2f, 0.3f};
        Vec3d bad = vd;
        (&bad.x)[k] = kNanD;
        CHECK(std::isnan(compare::point(ok, bad)));
        CHECK(std::isnan(compare::rotvec(ok, bad)));
    }
}

TEST_CASE("compare: rotationAngle is the sign-insensitive angle of a^-1 b, alignRotation divides by the allowance",
          "[cpu][compare]") {
    const double a = 0.3;
    const Quatd id{0, 0, 0, 1}, q{std::sin(a / 2), 0, 0, std::cos(a / 2)}, nq{-q.x, -q.y, -q.z, -q.w};
    CHECK(compare::rotationAngle(id, id) == 0);
    CHECK(compare::rotationAngle(q, nq) == 0);
    CHECK(std::fabs(compare::rotationAngle(id, q) - a) < 1e-15);
    CHECK(std::fabs(compare::rotationAngle(id, nq) - a) < 1e-15);
    const Quatd tiny{1e-9, 0, 0, 1};  // angle 2e-9: acos would give 0 or 2.1e-8
    CHECK(std::fabs(compare::rotationAngle(id, tiny) - 2e-9) < 1e-20);
    CHECK(std::isnan(compare::rotationAngle(id, {kNanD, 0, 0, 1})));
    // Allowance max(1, kAlignWellConditionedGap / relgap): 1 at relgap >= 1/4, 25 at relgap 0.01.
    const double wellConditioned[4] = {4, 2, 1, 0}, poor[4] = {1, 0.99, 0, 0};
    CHECK(compare::alignAllowance(nullptr) == 1);
    CHECK(compare::alignAllowance(wellConditioned) == 1);
    CHECK(std::fabs(compare::alignAllowance(poor) - 25) < 1e-9);
    // The gap relative to the norm max |lambda_i|: |lambda3| where a reflection fits better.
    const double reflectionFitsBetter[4] = {1, 0.5, -0.6, -2.5};
    CHECK(std::fabs(compare::alignAllowance(reflectionFitsBetter) - 1.25) < 1e-12);
    CHECK(std::fabs(compare::alignRotation(id, q, poor) - a / 25) < 1e-12);
    CHECK(compare::alignRotation(id, q, nullptr) == compare::rotationAngle(id, q));
}
