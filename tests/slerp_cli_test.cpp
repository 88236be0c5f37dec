// quatvk slerp: pairs and keyframe tracks, --check, --device cpu, exit codes and messages.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <sstream>

#include "support.hpp"

using quatvk_test::numbers;
using quatvk_test::runCli;
using quatvk_test::tempDir;
using quatvk_test::writeFile;

TEST_CASE("cli slerp: pairs with --check, nlerp, --device cpu, shortest arc, extrapolation", "[cli][gpu][slerp]") {
    // Rz(60) -> Rz(120) at 0.5 is Rz(90); identity -> -Rz(90) takes the short way (to Rz(90));
    // identity -> Rx(180) at 0.5; Rz(0) -> Rz(90) at t = 2 is Rz(180).
    const std::string pairs =
        "x0,y0,z0,w0,x1,y1,z1,w1,t\n"
        "0 0 0.5 0.8660254038   0 0 0.8660254038 0.5   0.5\n"
        "0 0 0 1                0 0 -0.7071067812 -0.7071067812   0.5\n"
        "0 0 0 1                1 0 0 0   0.5\n"
        "0 0 0 2                0 0 0.7071067812 0.7071067812   2\n";
    for (const char* dev : {"", " --device cpu"}) {
        auto r = runCli(std::string("slerp --pairs - --check") + dev, pairs);
        INFO(r.err);
        REQUIRE(r.rc == 0);
        auto v = numbers(r.out);
        REQUIRE(v.size() == 16);
        const double h = std::sqrt(0.5), c = std::cos(3.14159265358979 / 8), s = std::sin(3.14159265358979 / 8);
        CHECK(v[2] == Approx(h).margin(1e-6));
        CHECK(v[3] == Approx(h).margin(1e-6));
        CHECK(v[6] == Approx(s).margin(1e-6));
        CHECK(v[7] == Approx(c).margin(1e-6));
        CHECK(v[8] == Approx(h).margin(1e-6));
        CHECK(v[11] == Approx(h).margin(1e-6));
        CHECK(v[14] == Approx(1).margin(1e-6));
        CHECK(std::fabs(v[15]) < 1e-6);
        CHECK_THAT(r.err, Catch::Contains("check: quaternion components max error"));
    }
    auto n = runCli("slerp --pairs - --nlerp --check", "0 0 0 1  0 0 1 0  0.25\n");
    REQUIRE(n.rc == 0);
    auto v = numbers(n.out);
    REQUIRE(v.size() == 4);
    CHECK(v[2] == Approx(0.25 / std::sqrt(0.25 * 0.25 + 0.75 * 0.75)).margin(1e-6));  // not sin(22.5 deg)
    for (const char* in : {"", "# only a comment\n"}) {  // empty input is bad input, as for every other command
        auto empty = runCli("slerp --pairs -", in);
        CHECK(empty.rc == 2);
        CHECK(empty.out.empty());
        CHECK_THAT(empty.err, Catch::Contains("no rows"));
    }
}

TEST_CASE("cli slerp: keyframes, tracks in T's order, clamp, .npy output", "[cli][gpu][slerp]") {
    std::string dir = tempDir("slerp");
    writeFile(dir, "k.csv", "time,x,y,z,w\n0, 0,0,0,1\n1, 0,0,0.7071067812,0.7071067812\n3, 0,0,1,0\n");
    writeFile(dir, "t.csv", "2\n0\n1\n3\n");
    auto r = runCli("slerp --keys k.csv --times t.csv --check", "", dir);
    INFO(r.err);
    REQUIRE(r.rc == 0);
    auto v = numbers(r.out);
    REQUIRE(v.size() == 16);
    CHECK(v[2] == Approx(std::sin(3 * 3.14159265358979 / 8)).margin(1e-6));  // t = 2: 135 degrees about z
    CHECK(v[7] == Approx(1).margin(1e-6));                                   // t = 0: identity
    CHECK(v[14] == Approx(1).margin(1e-6));                                  // t = 3: the last key

    // Tracks: ids in K contiguous (in any order of ids), T in any order; a one-key track is constant.
    writeFile(dir, "kt.csv", "7, 0, 1,0,0,0\n3, 0, 0,0,0,1\n3, 2, 0,0,1,0\n");
    writeFile(dir, "tt.csv", "3,1\n7,100\n3,0\n");
    auto t = runCli("slerp --tracks --keys kt.csv --times tt.csv --check -o out.npy", "", dir);
    INFO(t.err);
    REQUIRE(t.rc == 0);
    CHECK(std::filesystem::file_size(dir + "/out.npy") == 128 + 3 * 4 * 4);
    auto c = runCli("slerp --tracks --keys kt.csv --times tt.csv --device cpu", "", dir);
    REQUIRE(c.rc == 0);
    auto w = numbers(c.out);
    REQUIRE(w.size() == 12);
    CHECK(w[2] == Approx(std::sqrt(0.5)).margin(1e-6));  // track 3 at 1: 90 degrees about z
    CHECK(w[4] == Approx(1).margin(1e-6));               // track 7: constant
    CHECK(w[11] == Approx(1).margin(1e-6));              // track 3 at 0: identity

    writeFile(dir, "far.csv", "-1\n4\n");
    auto bad = runCli("slerp --keys k.csv --times far.csv -o out.csv", "", dir);
    CHECK(bad.rc == 2);
    CHECK_THAT(bad.err, Catch::Contains("far.csv:1:1") && Catch::Contains("time -1 is outside the key range [0, 3]") &&
                            Catch::Contains("--clamp"));
    CHECK_FALSE(std::filesystem::exists(dir + "/out.csv"));
    auto cl = runCli("slerp --keys k.csv --times far.csv --clamp --check", "", dir);
    REQUIRE(cl.rc == 0);
    auto x = numbers(cl.out);
    REQUIRE(x.size() == 8);
    CHECK(x[3] == Approx(1).margin(1e-6));
    CHECK(x[6] == Approx(1).margin(1e-6));
}

TEST_CASE("cli slerp: bad input names file, line and column, exit 2, no output file", "[cli][gpu][slerp]") {
    std::string dir = tempDir("slerpbad");
    writeFile(dir, "zero.csv", "0 0 0 1  0 0 1 0  0.5\n0 0 0 1  0 0 0 0  0.5\n");
    writeFile(dir, "cols.csv", "0 0 0 1  0 0 1 0\n");
    writeFile(dir, "k.csv", "0, 0,0,0,1\n1, 0,0,1,0\n");
    writeFile(dir, "same.csv", "0, 0,0,0,1\n1, 0,0,1,0\n1, 0,1,0,0\n");
    writeFile(dir, "kt.csv", "1, 0, 0,0,0,1\n2, 0, 0,0,1,0\n1, 1, 0,1,0,0\n");
    writeFile(dir, "kt2.csv", "1, 0, 0,0,0,1\n1, 1, 0,0,1,0\n");
    writeFile(dir, "kt3.csv", "1.5, 0, 0,0,0,1\n");
    writeFile(dir, "t.csv", "0.5\n");
    writeFile(dir, "tt.csv", "1, 0.5\n4, 0.5\n");
    writeFile(dir, "tt2.csv", "1, 0.5\n1, 1.5\n");
    struct Case {
        std::string args, message;
    };
    const Case cases[] = {
        {"slerp --pairs zero.csv -o out.csv", "zero.csv:2:5: quaternion q1"},
        {"slerp --pairs cols.csv -o out.csv", "cols.csv:1"},
        {"slerp --keys same.csv --times t.csv -o out.csv",
         "same.csv:3:1: key time 1 is not after the previous key's 1"},
        {"slerp --tracks --keys kt.csv --times tt.csv -o out.csv", "kt.csv:3:1: track 1 appears again after track 2"},
        {"slerp --tracks --keys kt2.csv --times tt.csv -o out.csv", "tt.csv:2:1: track 4 has no keys"},
        {"slerp --tracks --keys kt2.csv --times tt2.csv -o out.csv",
         "tt2.csv:2:2: time 1.5 is outside the key range [0, 1] of track 1"},
        {"slerp --tracks --keys kt3.csv --times tt.csv -o out.csv", "kt3.csv:1:1: track id 1.5 is not an integer"},
        {"slerp --keys k.csv --times tt.csv -o out.csv", "tt.csv:1"},  // two columns without --tracks
        {"slerp --pairs zero.csv --keys k.csv -o out.csv", "either --pairs"},
        {"slerp -o out.csv", "missing input"},
        {"slerp --pairs cols.csv --clamp -o out.csv", "--clamp"},
        {"slerp --keys k.csv -o out.csv", "--times"},
        {"slerp --keys - --times - -o out.csv", "both be stdin"},
    };
    for (const auto& c : cases) quatvk_test::checkRejected(c.args, c.message, dir);
    auto h = runCli("slerp --help");
    CHECK(h.rc == 0);
    CHECK_THAT(h.out, Catch::Contains("--pairs") && Catch::Contains("--clamp") && Catch::Contains("normalised"));
    auto d = runCli("slerp --pairs - --device no-such-gpu", "0 0 0 1 0 0 1 0 0.5\n");
    CHECK(d.rc == 3);
}
