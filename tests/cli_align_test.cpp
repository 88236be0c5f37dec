// The quatvk tool: align and mean — outputs, flags, exit codes and the messages of bad input.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "support.hpp"

using quatvk_test::numbers;
using quatvk_test::runCli;
using quatvk_test::tempDir;
using quatvk_test::writeFile;

namespace {

/// Points a and b = Rz(90) a + (1, 2, 3), optionally with a leading group id (rows / per groups).
struct Files {
    std::string dir, a, b, ga, gb;
};

Files makeFiles() {
    Files f;
    f.dir = tempDir("align");
    std::string a, b, ga, gb;
    const double pts[8][3] = {{1, 0, 0},  {0, 2, 0},  {0, 0, 3},      {1, 1, 0},
                              {-1, 2, 1}, {2, -1, 1}, {0.5, 0.5, -2}, {-2, -1, -1}};
    for (int i = 0; i < 8; ++i) {
        const double* p = pts[i];
        char la[128], lb[128];
        std::snprintf(la, sizeof la, "%.17g,%.17g,%.17g\n", p[0], p[1], p[2]);
        std::snprintf(lb, sizeof lb, "%.17g,%.17g,%.17g\n", -p[1] + 1, p[0] + 2, p[2] + 3);
        a += la;
        b += lb;
        ga += std::to_string(i / 4 + 10) + "," + la;
        gb += std::to_string(i / 4 + 10) + "," + lb;
    }
    f.a = writeFile(f.dir, "a.csv", a);
    f.b = writeFile(f.dir, "b.csv", b);
    f.ga = writeFile(f.dir, "ga.csv", ga);
    f.gb = writeFile(f.dir, "gb.csv", gb);
    return f;
}

}  // namespace

TEST_CASE("cli: align recovers a known motion (CSV row, --check, --device cpu, --json, groups)", "[cli][gpu]") {
    Files f = makeFiles();
    for (const char* extra : {"--check", "--device cpu", "--scale --check"}) {
        auto r = runCli(std::string("align --src a.csv --dst b.csv ") + extra, "", f.dir);
        INFO(extra << ": " << r.err);
        REQUIRE(r.rc == 0);
        auto v = numbers(r.out);
        REQUIRE(v.size() == 10);  // qx,qy,qz,qw,tx,ty,tz,scale,rmsd,flags
        CHECK(v[2] == Approx(std::sqrt(0.5)).margin(1e-6));
        CHECK(v[3] == Approx(std::sqrt(0.5)).margin(1e-6));
        CHECK(v[4] == Approx(1).margin(1e-5));
        CHECK(v[5] == Approx(2).margin(1e-5));
        CHECK(v[6] == Approx(3).margin(1e-5));
        CHECK(v[7] == Approx(1).margin(1e-6));
        CHECK(v[8] < 1e-5);
        CHECK(v[9] == 0);
    }
    auto j = runCli("align --src ga.csv --dst gb.csv --groups --json -o out.json", "", f.dir);
    REQUIRE(j.rc == 0);
    std::string json = quatvk_test::readFile(f.dir + "/out.json");
    CHECK_THAT(json, Catch::Contains("\"group\": 10") && Catch::Contains("\"group\": 11") &&
                         Catch::Contains("\"matrix\"") && Catch::Contains("\"eigenvalues\"") &&
                         Catch::Contains("\"flags\": 0"));
    auto g = runCli("align --src ga.csv --dst gb.csv --groups", "", f.dir);
    REQUIRE(g.rc == 0);
    auto v = numbers(g.out);
    REQUIRE(v.size() == 20);
    CHECK(v[13] == Approx(std::sqrt(0.5)).margin(1e-6));
}

TEST_CASE("cli: align flags small and degenerate groups, weights", "[cli][gpu]") {
    std::string dir = tempDir("align_flags");
    // group 1: two points (too few, degenerate); group 2: collinear; group 3: a sound triangle.
    writeFile(dir, "a.csv", "1,0,0,0\n1,1,0,0\n2,0,0,0\n2,1,0,0\n2,2,0,0\n3,0,0,0\n3,1,0,0\n3,0,1,0\n");
    writeFile(dir, "b.csv", "1,0,0,0\n1,0,1,0\n2,0,0,0\n2,0,1,0\n2,0,2,0\n3,0,0,0\n3,0,1,0\n3,-1,0,0\n");
    auto r = runCli("align --src a.csv --dst b.csv --groups", "", dir);
    REQUIRE(r.rc == 0);
    auto v = numbers(r.out);
    REQUIRE(v.size() == 30);
    CHECK(v[9] == 3);   // too few points + degenerate
    CHECK(v[19] == 2);  // collinear
    CHECK(v[29] == 0);
    CHECK(v[22] == Approx(std::sqrt(0.5)).margin(1e-6));  // the smallest rotation that fits the line: Rz(90)
    CHECK_THAT(r.err, Catch::Contains("2 problem(s) flagged"));
    // Zero weights on a whole group: flagged 4 (and 1: no point with positive weight).
    writeFile(dir, "w.csv", "1\n1\n1\n1\n1\n0\n0\n0\n");
    auto w = runCli("align --src a.csv --dst b.csv --groups --weights w.csv", "", dir);
    REQUIRE(w.rc == 0);
    auto vw = numbers(w.out);
    REQUIRE(vw.size() == 30);
    CHECK((int(vw[29]) & 4) != 0);
}

TEST_CASE("cli: align and mean reject bad input naming file and row, write nothing", "[cli][gpu]") {
    Files f = makeFiles();
    writeFile(f.dir, "short.csv", "1,2,3\n4,5,6\n7,8,9\n");
    writeFile(f.dir, "nan.csv", "1,2,3\n4,nan,6\n7,8,9\n1,1,1\n2,2,2\n3,3,3\n4,4,4\n5,5,5\n");
    writeFile(f.dir, "w.csv", "1\n1\n1\n1\n-2\n1\n1\n1\n");
    writeFile(f.dir, "w7.csv", "1\n1\n1\n1\n1\n1\n1\n");
    writeFile(f.dir, "two.csv", "1,2,3\n4,5,6\n");
    writeFile(f.dir, "g1.csv", "1,0,0,0\n2,1,0,0\n1,2,0,0\n");
    writeFile(f.dir, "g2.csv", "1,0,0,0\n1,1,0,0\n1,2,0,0\n");
    writeFile(f.dir, "g3.csv", "1,0,0,0\n2,1,0,0\n2,2,0,0\n");
    writeFile(f.dir, "frac.csv", "1.5,0,0,0\n");
    writeFile(f.dir, "empty.csv", "");
    writeFile(f.dir, "comments.csv", "# id,x,y,z\n");
    struct Case {
        const char* args;
        const char* message;
    };
    const Case cases[] = {
        {"align --src a.csv --dst short.csv -o out.csv", "short.csv has 3 rows"},
        {"align --src a.csv --dst short.csv -o out.csv", "a.csv:4 has no partner"},
        {"align --src nan.csv --dst b.csv -o out.csv", "nan.csv:2:2"},
        {"align --src a.csv --dst b.csv --weights w.csv -o out.csv", "w.csv:5:1: negative weight -2"},
        {"align --src a.csv --dst b.csv --weights w7.csv -o out.csv", "w7.csv has 7 rows"},
        {"align --src two.csv --dst two.csv -o out.csv", "two.csv has 2 point(s); a rotation needs at least 3"},
        {"align --src g1.csv --dst g1.csv --groups -o out.csv", "g1.csv:3:1: group 1 appears again"},
        {"align --src g2.csv --dst g3.csv --groups -o out.csv", "g3.csv:2:1: group id 2 differs from 1"},
        {"align --src frac.csv --dst frac.csv --groups -o out.csv", "is not an integer"},
        // empty input is bad input with --groups too (it was exit 0 with no rows or an empty .npy / JSON)
        {"align --src empty.csv --dst empty.csv --groups -o out.csv", "empty.csv: no rows"},
        {"align --src comments.csv --dst comments.csv --groups --json -o out.json", "comments.csv: no rows"},
        {"align --src empty.csv --dst empty.csv --groups -o out.npy", "empty.csv: no rows"},
        {"mean -i empty.csv --groups -o out.csv", "empty.csv: no rows"},
    };
    for (const auto& c : cases) quatvk_test::checkRejected(c.args, c.message, f.dir);
    CHECK_FALSE(std::filesystem::exists(f.dir + "/out.npy"));
    CHECK_FALSE(std::filesystem::exists(f.dir + "/out.json"));
    auto m = runCli("mean", "0,0,0,1\n0,0,0,0\n");
    CHECK(m.rc == 2);
    CHECK_THAT(m.err, Catch::Contains("<stdin>:2") && Catch::Contains("zero or non-finite norm"));
    CHECK(runCli("align --src a.csv", "", f.dir).rc == 2);  // missing --dst
    auto h = runCli("align --help");
    CHECK(h.rc == 0);
    CHECK_THAT(h.out, Catch::Contains("qx,qy,qz,qw,tx,ty,tz,scale,rmsd,flags") && Catch::Contains("8  NaN"));
}

TEST_CASE("cli: mean of +-90 degrees about y is the identity, groups, sign invariance, --check", "[cli][gpu]") {
    auto r = runCli("mean --check", "0,0.70710678,0,0.70710678\n0,-0.70710678,0,0.70710678\n");
    REQUIRE(r.rc == 0);
    auto v = numbers(r.out);
    REQUIRE(v.size() == 4);
    CHECK(v[3] == Approx(1).margin(1e-6));
    CHECK_THAT(r.err, Catch::Contains("flags 2"));
    auto g = runCli("mean --groups", "5,0,0,0.3,1\n5,0,0,-0.3,-1\n5,0,0,0.3,-1\n7,0,0,-1,0\n");
    REQUIRE(g.rc == 0);
    auto m = numbers(g.out);
    REQUIRE(m.size() == 8);
    // Group 5: q, -q (the same rotation) and its inverse: the mean is the identity's neighbour on
    // the z axis, sign-invariant; w >= 0 always.
    CHECK(m[3] >= 0);
    CHECK(m[7] >= 0);
    CHECK(std::fabs(m[6]) == Approx(1).margin(1e-6));  // group 7: a half turn about z
    auto w = runCli("mean --device cpu", "0,0,0.38268343,0.92387953\n0,0,-0.38268343,-0.92387953\n");
    REQUIRE(w.rc == 0);
    auto wv = numbers(w.out);
    REQUIRE(wv.size() == 4);
    CHECK(wv[2] == Approx(0.38268343).margin(1e-6));
}

TEST_CASE("cli: align -w with one dominant weight (1e6, 1e10) gives the rotation of the double reference",
          "[cli][gpu]") {
    std::string dir = tempDir("align_heavy");
    std::string a, b;
    std::uint64_t s = 12345;
    auto next = [&s] {  // a small deterministic generator in [-1, 1)
        s = s * 6364136223846793005ull + 1442695040888963407ull;
        return double(s >> 11) / double(1ull << 52) - 1.0;
    };
    for (int i = 0; i < 1000; ++i) {
        const double p[3] = {0.5 + next(), 0.7 * next(), 0.4 * next() - 0.3};
        char la[128], lb[128];
        std::snprintf(la, sizeof la, "%.9g,%.9g,%.9g\n", p[0], p[1], p[2]);
        std::snprintf(lb, sizeof lb, "%.9g,%.9g,%.9g\n", -p[1] + 1, p[0] + 2, p[2] + 3);  // Rz(90) a + (1, 2, 3)
        a += la;
        b += lb;
    }
    writeFile(dir, "a.csv", a);
    writeFile(dir, "b.csv", b);
    for (const char* heavy : {"1e6", "1e10"}) {
        std::string w;
        for (int i = 0; i < 1000; ++i) w += i == 617 ? std::string(heavy) + "\n" : "1\n";
        writeFile(dir, "w.csv", w);
        for (const char* extra : {"", "--check", "--device cpu"}) {
            auto r = runCli(std::string("align --src a.csv --dst b.csv -w w.csv ") + extra, "", dir);
            INFO(heavy << " " << extra << ": " << r.err);
            REQUIRE(r.rc == 0);
            auto v = numbers(r.out);
            REQUIRE(v.size() == 10);
            // Rz(90): (0, 0, sqrt 1/2, sqrt 1/2), within the float inputs' rounding.
            CHECK(std::fabs(v[0]) < 1e-6);
            CHECK(std::fabs(v[1]) < 1e-6);
            CHECK(v[2] == Approx(std::sqrt(0.5)).margin(1e-6));
            CHECK(v[3] == Approx(std::sqrt(0.5)).margin(1e-6));
            CHECK(v[9] == 0);
        }
    }
}
