// quatvk sample --kind pose (translation columns beside the rotation, poses out) against closed
// forms with --check, and quatvk compose --kind pose|matrix4|exp|dualquat (rigid composition);
// bad input: exit 2, a message naming file, line and column, no output file.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "quatvk/pose.hpp"
#include "support.hpp"

using quatvk::DualQuatd;
using quatvk::ExpCoordsd;
using quatvk::Mat4d;
using quatvk::Posed;
using quatvk_test::checkRejected;
using quatvk_test::numbers;
using quatvk_test::runCli;
using quatvk_test::tempDir;
using quatvk_test::writeFile;
namespace cpu = quatvk::cpu;

namespace {

/// glTF's CUBICSPLINE for one component (glTF 2.0, Appendix C).
double hermite(double v0, double b0, double v1, double a1, double d, double u) {
    const double u2 = u * u, u3 = u2 * u;
    return (2 * u3 - 3 * u2 + 1) * v0 + d * (u3 - 2 * u2 + u) * b0 + (-2 * u3 + 3 * u2) * v1 + d * (u3 - u2) * a1;
}

std::string fmt(double x) {
    char b[40];
    std::snprintf(b, sizeof b, "%.17g", x);
    return b;
}

}  // namespace

TEST_CASE("cli sample --kind pose: linear, step and cubicspline translations against closed forms, with --check",
          "[cli][gpu][tracks]") {
    const std::string dir = tempDir("sample_pose");
    // Track 7: keys at 600, 601, 603 (rotation about z 0, 90, 180 degrees); track 2: one key.
    writeFile(dir, "k.csv",
              "7,600, 0,0,0,1, 1,2,3\n7,601, 0,0,0.7071067812,0.7071067812, 3,-2,5\n7,603, 0,0,1,0, -1,0,1\n"
              "2,5, 1,0,0,0, 9,8,7\n");
    writeFile(dir, "t.csv", "7,600.25\n2,1e6\n7,601\n7,602.5\n7,603\n7,599.5\n");
    auto lin = runCli("sample --tracks --kind pose --keys k.csv --times t.csv --extrapolate clamp --device cpu --check",
                      "", dir);
    INFO(lin.err);
    REQUIRE(lin.rc == 0);
    std::vector<double> v = numbers(lin.out);
    REQUIRE(v.size() == 42);
    const double want[6][3] = {{1.5, 1, 3.5}, {9, 8, 7}, {3, -2, 5}, {0, -0.5, 2}, {-1, 0, 1}, {1, 2, 3}};
    for (int r = 0; r < 6; ++r)
        for (int c = 0; c < 3; ++c) CHECK(v[7 * r + 4 + c] == Approx(want[r][c]).margin(2e-6));
    CHECK(v[7 * 2 + 2] == Approx(std::sqrt(0.5)).margin(1e-6));  // the rotation at 601: 90 degrees about z
    auto step = runCli(
        "sample --tracks --kind pose --translation-interp step --keys k.csv --times t.csv "
        "--extrapolate clamp --device cpu --check",
        "", dir);
    INFO(step.err);
    REQUIRE(step.rc == 0);
    v = numbers(step.out);
    REQUIRE(v.size() == 42);
    const double held[6][3] = {{1, 2, 3}, {9, 8, 7}, {3, -2, 5}, {3, -2, 5}, {-1, 0, 1}, {1, 2, 3}};
    for (int r = 0; r < 6; ++r)
        for (int c = 0; c < 3; ++c) CHECK(v[7 * r + 4 + c] == held[r][c]);
    // cubicspline: rows track,time,x,y,z,w,in_t(3),t(3),out_t(3); extend continues the end line.
    writeFile(dir, "c.csv",
              "600, 0,0,0,1, 0.5,0,-1, 1,2,3, 0,1,2\n601, 0,0,0,1, 1,1,0, 3,-2,5, -1,0.25,1\n"
              "603, 0,0,0,1, -2,0.5,0, -1,0,1, 0.5,0.5,0.5\n");
    writeFile(dir, "ct.csv", "600.25\n602.5\n603\n604\n");
    auto cub = runCli(
        "sample --kind pose --translation-interp cubicspline --keys c.csv --times ct.csv "
        "--extrapolate extend --check",
        "", dir);
    INFO(cub.err);
    REQUIRE(cub.rc == 0);
    v = numbers(cub.out);
    REQUIRE(v.size() == 28);
    const double v0[3] = {1, 2, 3}, b0[3] = {0, 1, 2}, v1[3] = {3, -2, 5}, a1[3] = {1, 1, 0};
    const double b1[3] = {-1, 0.25, 1}, v2[3] = {-1, 0, 1}, a2[3] = {-2, 0.5, 0};
    for (int c = 0; c < 3; ++c) {
        CHECK(v[4 + c] == Approx(hermite(v0[c], b0[c], v1[c], a1[c], 1, 0.25)).margin(1e-5));
        CHECK(v[7 + 4 + c] == Approx(hermite(v1[c], b1[c], v2[c], a2[c], 2, 0.75)).margin(1e-5));
        CHECK(v[14 + 4 + c] == Approx(v2[c]).margin(1e-5));
        CHECK(v[21 + 4 + c] == Approx(v2[c] + 0.5 * (v2[c] - v1[c])).margin(1e-5));  // u = 1.5
    }
    // --device cpu: the reference, within the tolerance of the device's result (the run above).
    auto cpu = runCli(
        "sample --kind pose --translation-interp cubicspline --keys c.csv --times ct.csv "
        "--extrapolate extend --device cpu",
        "", dir);
    REQUIRE(cpu.rc == 0);
    const std::vector<double> w = numbers(cpu.out);
    REQUIRE(w.size() == v.size());
    for (std::size_t i = 0; i < w.size(); ++i) CHECK(w[i] == Approx(v[i]).margin(1e-5));
}

TEST_CASE("cli sample --kind pose: bad input names file, line and column, exit 2, no output file",
          "[cli][gpu][tracks]") {
    const std::string dir = tempDir("sample_pose_bad");
    writeFile(dir, "k.csv", "0, 0,0,0,1, 1,2,3\n1, 0,0,0,1, 1e39,0,0\n");
    writeFile(dir, "ok.csv", "0, 0,0,0,1, 1,2,3\n1, 0,0,0,1, 2,2,3\n");
    writeFile(dir, "short.csv", "0, 0,0,0,1\n");
    writeFile(dir, "t.csv", "0.5\n");
    writeFile(dir, "far.csv", "0.5\n2\n");
    checkRejected("sample --kind pose --keys k.csv --times t.csv -o out.csv", "k.csv:2:6", dir);
    checkRejected("sample --kind pose --keys k.csv --times t.csv -o out.csv", "float32", dir);
    checkRejected("sample --kind pose --keys short.csv --times t.csv -o out.csv", "tx,ty,tz", dir);
    checkRejected("sample --kind pose --keys ok.csv --times far.csv --device cpu -o out.csv", "far.csv:2:1", dir);
    checkRejected("sample --translation-interp step --keys ok.csv --times t.csv -o out.csv", "--kind pose", dir);
    checkRejected("sample --kind pose --interp spline --keys ok.csv --times t.csv -o out.csv", "spline", dir);
    checkRejected("sample --kind posture --keys ok.csv --times t.csv -o out.csv", "rotation, pose", dir);
}

TEST_CASE("cli compose --kind pose|matrix4|exp|dualquat: rigid composition with --check, broadcasting, bad rows",
          "[cli][gpu]") {
    const std::string dir = tempDir("compose_rigid");
    // a: 90 degrees about z with t = (1, 2, 3), and the identity with t = (0, 0, 5); b: one row, t = (1, 0, 0).
    writeFile(dir, "a.csv", "0,0,0.7071067812,0.7071067812, 1,2,3\n0,0,0,2, 0,0,5\n");
    writeFile(dir, "b.csv", "0,0,0,1, 1,0,0\n");
    auto r = runCli("compose --kind pose -a a.csv -b b.csv --check", "", dir);
    INFO(r.err);
    REQUIRE(r.rc == 0);
    const std::vector<double> p = numbers(r.out);
    REQUIRE(p.size() == 14);
    const double want[14] = {0, 0, std::sqrt(0.5), std::sqrt(0.5), 1, 3, 3, 0, 0, 0, 1, 1, 0, 5};
    for (int i = 0; i < 14; ++i) CHECK(p[i] == Approx(want[i]).margin(1e-6));
    // b * a: the one row on the left: t = t_b + t_a, rotation a's.
    auto ba = runCli("compose --kind pose -a b.csv -b a.csv --device cpu", "", dir);
    REQUIRE(ba.rc == 0);
    const std::vector<double> q = numbers(ba.out);
    REQUIRE(q.size() == 14);
    CHECK(q[4] == Approx(2).margin(1e-6));
    CHECK(q[5] == Approx(2).margin(1e-6));
    CHECK(q[13] == Approx(5).margin(1e-6));
    // The other kinds (the CPU reference: the device's conversions have their own tests): inputs
    // converted from the poses here, the composition converted back is the same pose.
    const std::vector<Posed> pa{{{0, 0, std::sqrt(0.5), std::sqrt(0.5)}, {1, 2, 3}}, {{0, 0, 0, 1}, {0, 0, 5}}},
        pb{{{0, 0, 0, 1}, {1, 0, 0}}};
    auto rows = [](const auto& items) {
        std::string text;
        for (const auto& it : items) {
            const double* d = reinterpret_cast<const double*>(&it);
            for (std::size_t i = 0; i < sizeof(it) / sizeof(double); ++i) text += (i ? "," : "") + fmt(d[i]);
            text += "\n";
        }
        return text;
    };
    auto check = [&](const char* kind, const std::string& a, const std::string& b, auto back) {
        INFO(kind);
        writeFile(dir, "ka.csv", a);
        writeFile(dir, "kb.csv", b);
        auto c = runCli(std::string("compose --kind ") + kind + " -a ka.csv -b kb.csv --device cpu --check", "", dir);
        INFO(c.err);
        REQUIRE(c.rc == 0);
        const std::vector<Posed> x = back(numbers(c.out));
        REQUIRE(x.size() == 2);
        for (int i = 0; i < 14; ++i) CHECK((&x[i / 7].q.x)[i % 7] == Approx(want[i]).margin(2e-6));
    };
    {
        std::vector<Mat4d> ma(2), mb(1);
        cpu::poseToMatrix4<double>(pa, ma);
        cpu::poseToMatrix4<double>(pb, mb);
        check("matrix4", rows(ma), rows(mb), [](const std::vector<double>& v) {
            std::vector<Mat4d> m(v.size() / 16);
            std::copy(v.begin(), v.end(), &m[0].m[0]);
            std::vector<Posed> p(m.size());
            cpu::poseFromMatrix4<double>(m, p);
            return p;
        });
        std::vector<ExpCoordsd> ea(2), eb(1);
        cpu::poseToExpCoords<double>(pa, ea);
        cpu::poseToExpCoords<double>(pb, eb);
        check("exp", rows(ea), rows(eb), [](const std::vector<double>& v) {
            std::vector<ExpCoordsd> e(v.size() / 6);
            std::copy(v.begin(), v.end(), &e[0].rotvec.x);
            std::vector<Posed> p(e.size());
            cpu::poseFromExpCoords<double>(e, p);
            return p;
        });
        std::vector<DualQuatd> da(2), db(1);
        cpu::poseToDualQuat<double>(pa, da);
        cpu::poseToDualQuat<double>(pb, db);
        check("dualquat", rows(da), rows(db), [](const std::vector<double>& v) {
            std::vector<DualQuatd> d(v.size() / 8);
            std::copy(v.begin(), v.end(), &d[0].real.x);
            std::vector<Posed> p(d.size());
            cpu::poseFromDualQuat<double>(d, p);
            return p;
        });
    }
    writeFile(dir, "zero.csv", "0,0,0,1, 1,2,3\n0,0,0,0, 1,2,3\n");
    writeFile(dir, "m4.csv", "1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,1,1\n");
    writeFile(dir, "three.csv", "0,0,0,1, 1,2,3\n0,0,0,1, 1,2,3\n0,0,0,1, 1,2,3\n");
    checkRejected("compose --kind pose -a zero.csv -b b.csv -o out.csv", "zero.csv:2", dir);
    checkRejected("compose --kind matrix4 -a m4.csv -b m4.csv -o out.csv", "0 0 0 1", dir);
    checkRejected("compose --kind pose -a a.csv -b three.csv -o out.csv", "three.csv has 3", dir);
    checkRejected("compose --kind pose -a a.csv -b m4.csv -o out.csv", "m4.csv:1", dir);
    checkRejected("compose --kind euler -a a.csv -b b.csv -o out.csv", "rigid transform", dir);
}
