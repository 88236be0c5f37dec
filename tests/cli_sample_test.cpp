// quatvk sample: every mode through the CLI with --check, slerp --keys unchanged, the
// rotation spline with --rates against scipy's fixture, a long take at 1e5 s, bad input (exit 2,
// message naming file, line, track and time, no output file).
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <string>

#include "io/table.hpp"
#include "support.hpp"

using quatvk_test::numbers;
using quatvk_test::runCli;
using quatvk_test::tempDir;
using quatvk_test::writeFile;

namespace {

const std::string kFixtures = std::string(QUATVK_SOURCE_DIR) + "/tests/fixtures/";

double angleBetween(const double* a, const double* b) {
    double d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
    double na = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + a[3] * a[3]);
    double nb = std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2] + b[3] * b[3]);
    double c = std::min(1.0, std::fabs(d) / (na * nb));
    // 2 acos(c) loses accuracy near 0: use the sine of the half angle from the chord instead.
    double s2 = 0;
    const double sign = d < 0 ? -1 : 1;
    for (int i = 0; i < 4; ++i) s2 += (a[i] / na - sign * b[i] / nb) * (a[i] / na - sign * b[i] / nb);
    (void)c;
    return 4 * std::asin(std::min(1.0, std::sqrt(s2) / 2));
}

}  // namespace

TEST_CASE("cli sample: every mode with --check, slerp --keys is sample --interp slerp, --device cpu",
          "[cli][gpu][tracks]") {
    std::string dir = tempDir("sample");
    writeFile(dir, "k.csv", "600, 0,0,0,1\n600.001, 0,0,0.7071067812,0.7071067812\n600.003, 0,0,1,0\n");
    writeFile(dir, "t.csv", "600.002\n600\n600.001\n600.003\n600.0005\n");
    writeFile(dir, "far.csv", "599.9995\n600.004\n");
    auto old = runCli("slerp --keys k.csv --times t.csv", "", dir);
    auto now = runCli("sample --keys k.csv --times t.csv --check", "", dir);
    INFO(now.err);
    REQUIRE(old.rc == 0);
    REQUIRE(now.rc == 0);
    CHECK(old.out == now.out);
    auto v = numbers(now.out);
    REQUIRE(v.size() == 20);
    CHECK(v[2] == Approx(std::sin(3 * 3.14159265358979 / 8)).margin(1e-6));  // 135 deg about z at 600.002
    CHECK(v[18] == Approx(std::sin(3.14159265358979 / 8)).margin(1e-6));     // 45 deg at 600.0005 (0.5 ms)
    for (const char* m : {"slerp", "nlerp", "step"})
        for (const char* e : {"clamp", "extend"}) {
            auto r =
                runCli(std::string("sample --keys k.csv --times far.csv --check --interp ") + m + " --extrapolate " + e,
                       "", dir);
            INFO(m << " " << e << ": " << r.err);
            CHECK(r.rc == 0);
            CHECK(numbers(r.out).size() == 8);
        }
    auto step = numbers(runCli("sample --keys k.csv --times t.csv --interp step --device cpu", "", dir).out);
    REQUIRE(step.size() == 20);
    CHECK(step[2] == Approx(std::sqrt(0.5)).margin(1e-7));  // 600.002: the key at 600.001
    CHECK(step[3] == Approx(std::sqrt(0.5)).margin(1e-7));
    CHECK(step[18] == 0.0);  // 600.0005: the first key
    CHECK(step[19] == 1.0);
    auto ext = numbers(runCli("sample --keys k.csv --times far.csv --extrapolate extend --device cpu", "", dir).out);
    REQUIRE(ext.size() == 8);
    CHECK(ext[2] == Approx(-std::sin(3.14159265358979 / 8)).margin(1e-7));  // 0.5 ms before: -45 deg
    // cubicspline: 13 columns; zero tangents give the keys at key times.
    writeFile(dir, "c.csv",
              "0, 0,0,0,0, 0,0,0,1, 0,0,0,0\n1, 0,0,0,0, 0,0,0.7071067812,0.7071067812, 0,0,0,0\n"
              "2, 0,0,0,0, 0,0,1,0, 0,0,0,0\n");
    writeFile(dir, "ct.csv", "0\n1\n2\n0.5\n");
    auto c = runCli("sample --keys c.csv --times ct.csv --interp cubicspline --check", "", dir);
    INFO(c.err);
    REQUIRE(c.rc == 0);
    auto cv = numbers(c.out);
    REQUIRE(cv.size() == 16);
    CHECK(cv[3] == Approx(1).margin(1e-6));
    CHECK(cv[6] == Approx(std::sqrt(0.5)).margin(1e-6));
    CHECK(cv[10] == Approx(1).margin(1e-6));
    CHECK(cv[14] == Approx(std::sin(3.14159265358979 / 8)).margin(1e-6));  // symmetric: the midpoint
}

TEST_CASE("cli sample: spline --rates against scipy's RotationSpline, long take at 1e5 s against scipy's Slerp",
          "[cli][gpu][tracks]") {
    std::string dir = tempDir("sample_spline");
    for (const char* dev : {"", " --device cpu"}) {
        auto r = runCli("sample --tracks --keys " + kFixtures + "spline_keys.csv --times " + kFixtures +
                            "spline_times.csv --interp spline --rates --extrapolate extend --check -o out.csv" + dev,
                        "", dir);
        INFO(dev << ": " << r.err);
        REQUIRE(r.rc == 0);
        auto got = quatvk::cli::readTable(dir + "/out.csv", {{10}, false, false, "out"});
        auto want = quatvk::cli::readTable(kFixtures + "spline_expect.csv", {{10}, false, false, "expect"});
        REQUIRE(got.rows == want.rows);
        double rot = 0, rel = 0;
        for (std::size_t i = 0; i < got.rows; ++i) {
            rot = std::max(rot, angleBetween(&got.values[10 * i], &want.values[10 * i]));
            for (int v = 4; v < 10; v += 3) {  // rate, then acceleration: relative to the vector's length
                double n = 0, d = 0;
                for (int k = v; k < v + 3; ++k) {
                    const double g = got.at(i, std::size_t(k)), w = want.at(i, std::size_t(k));
                    n += w * w;
                    d = std::max(d, std::fabs(g - w));
                }
                rel = std::max(rel, d / (1e-6 + 1e-5 * std::sqrt(n)));
            }
        }
        INFO("rotation " << rot << " rad; rates/accelerations " << rel << " of the tolerance");
        CHECK(rot <= 1e-6);
        CHECK(rel <= 1.0);
    }
    auto r = runCli("sample --keys " + kFixtures + "slerp_long_1e5_keys.csv --times " + kFixtures +
                        "slerp_long_1e5_times.csv --check -o long.csv",
                    "", dir);
    INFO(r.err);
    REQUIRE(r.rc == 0);
    auto got = quatvk::cli::readTable(dir + "/long.csv", {{4}, false, false, "out"});
    auto want = quatvk::cli::readTable(kFixtures + "slerp_long_1e5_expect.csv", {{4}, false, false, "expect"});
    REQUIRE(got.rows == want.rows);
    double worst = 0;
    for (std::size_t i = 0; i < got.rows; ++i)
        worst = std::max(worst, angleBetween(&got.values[4 * i], &want.values[4 * i]));
    INFO("long take at 1e5 s: " << worst << " rad");
    CHECK(worst <= 1e-6);
}

TEST_CASE("cli sample: bad input names file, line, track and time, exit 2, no output file", "[cli][gpu][tracks]") {
    std::string dir = tempDir("sample_bad");
    writeFile(dir, "k.csv", "0, 0,0,0,1\n1, 0,0,1,0\n");
    writeFile(dir, "unsorted.csv", "0, 0,0,0,1\n2, 0,0,1,0\n1, 0,1,0,0\n");
    writeFile(dir, "dup.csv", "1, 0, 0,0,0,1\n1, 0.5, 0,0,1,0\n1, 0.5, 0,1,0,0\n");
    writeFile(dir, "nan.csv", "0, 0,0,0,1\nnan, 0,0,1,0\n");
    writeFile(dir, "one.csv", "1, 0, 0,0,0,1\n2, 0, 0,0,0,1\n2, 1, 0,0,1,0\n");
    writeFile(dir, "t.csv", "0.5\n");
    writeFile(dir, "far.csv", "0.5\n1.25\n");
    writeFile(dir, "tt.csv", "1, 0.25\n5, 0.5\n");
    writeFile(dir, "tt1.csv", "1, 0.25\n");
    writeFile(dir, "tnan.csv", "0.5\nnan\n");
    writeFile(dir, "toofar.csv", "0.5\n65538\n");
    struct Case {
        std::string args, message;
    };
    const Case cases[] = {
        {"sample --keys unsorted.csv --times t.csv -o out.csv",
         "unsorted.csv:3:1: key time 1 is not after the previous key's 2"},
        {"sample --tracks --keys dup.csv --times tt1.csv -o out.csv",
         "dup.csv:3:2: key time 0.5 is not after the previous key's 0.5 (dup.csv:2) of track 1"},
        {"sample --keys nan.csv --times t.csv -o out.csv", "nan.csv:2:1"},
        {"sample --keys k.csv --times tnan.csv -o out.csv", "tnan.csv:2:1"},
        {"sample --keys k.csv --times far.csv -o out.csv",
         "far.csv:2:1: time 1.25 is outside the key range [0, 1] (k.csv:1-2); --extrapolate"},
        {"sample --keys k.csv --times far.csv --interp cubicspline -o out.csv", "k.csv:1"},  // 5 columns, 13 needed
        {"sample --tracks --keys one.csv --times tt.csv -o out.csv", "tt.csv:2:1: track 5 has no keys"},
        {"sample --tracks --keys one.csv --times tt1.csv --interp spline -o out.csv", "one.csv:1: track 1 has one key"},
        {"sample --keys k.csv --times far.csv --interp spline -o out.csv", "far.csv:2:1: time 1.25 is outside"},
        {"sample --keys k.csv --times toofar.csv --extrapolate extend -o out.csv",
         "toofar.csv:2:1: time 65538 lies 65538 end intervals outside the key range [0, 1] (k.csv:1-2); --extrapolate "
         "extend reaches 65536"},
        {"sample --keys k.csv --times toofar.csv --extrapolate extend --device cpu -o out.csv",
         "toofar.csv:2:1: time 65538 lies"},
        {"sample --keys k.csv --times t.csv --interp bezier -o out.csv", "unknown mode 'bezier'"},
        {"sample --keys k.csv --times t.csv --extrapolate wrap -o out.csv", "unknown value 'wrap'"},
        {"sample --keys k.csv --times t.csv --rates -o out.csv", "--rates goes with --interp spline"},
        {"sample --keys - --times - -o out.csv", "both be stdin"},
    };
    for (const auto& c : cases) quatvk_test::checkRejected(c.args, c.message, dir);
    auto h = runCli("sample --help");
    CHECK(h.rc == 0);
    CHECK_THAT(h.out, Catch::Contains("cubicspline") && Catch::Contains("--rates"));
}

TEST_CASE("cli sample: spline --rates --check passes where the acceleration is 0 and the rate is fast",
          "[cli][gpu][tracks]") {
    // A two-key track turns 2.65 rad in 0.05 s, at a constant 53 rad/s (acceleration 0): the GPU's
    // float32 acceleration is ~1e-7 |rate|^2, not 0, which the check's bound allows (the bound
    // against |acceleration| alone reported 82 of these 101 rows, 44 times over).
    const std::string dir = quatvk_test::tempDir("sample_fast");
    quatvk_test::writeFile(dir, "k.csv", "0,0,0,0,1\n0.05,0.9,0.3,-0.2,0.2449490\n");
    std::string t;
    for (int i = 0; i <= 100; ++i) t += std::to_string(0.0005 * i) + "\n";
    quatvk_test::writeFile(dir, "t.csv", t);
    auto r = runCli("sample --keys k.csv --times t.csv --interp spline --rates --check", "", dir);
    INFO(r.err);
    CHECK(r.rc == 0);
    CHECK_THAT(r.err, Catch::Contains("rates and accelerations"));
    const auto v = numbers(r.out);
    REQUIRE(v.size() == 101 * 10);
    for (std::size_t i = 0; i < 101; ++i)
        CHECK(std::sqrt(v[10 * i + 4] * v[10 * i + 4] + v[10 * i + 5] * v[10 * i + 5] + v[10 * i + 6] * v[10 * i + 6]) >
              50.0);
}

TEST_CASE("cli sample: an empty or comments-only times file is exit 2, as for every data input", "[cli][gpu][tracks]") {
    std::string dir = tempDir("sample_empty");
    writeFile(dir, "k.csv", "0, 0,0,0,1\n1, 0,0,1,0\n");
    writeFile(dir, "kt.csv", "7, 0, 0,0,0,1\n7, 1, 0,0,1,0\n");
    writeFile(dir, "empty.csv", "");
    writeFile(dir, "comments.csv", "# query times\n# none yet\n\n");
    for (const std::string dev : {"", " --device cpu"})
        for (const std::string t : {"empty.csv", "comments.csv"})
            for (const std::string cmd :
                 {"sample --keys k.csv --times ", "sample --interp spline --keys k.csv --times ",
                  "slerp --keys k.csv --times ", "sample --tracks --keys kt.csv --times ",
                  "sample --extrapolate clamp --keys k.csv --times "}) {
                INFO(cmd << t << dev);
                auto r = runCli(cmd + t + " -o out.csv" + dev, "", dir);
                CHECK(r.rc == 2);
                CHECK_THAT(r.err, Catch::Contains(t + ": no rows"));
                CHECK_FALSE(std::filesystem::exists(dir + "/out.csv"));
            }
}

TEST_CASE("cli sample: --extrapolate clamp (and slerp --clamp) takes +-inf times, NaN is refused by line",
          "[cli][gpu][tracks]") {
    std::string dir = tempDir("sample_inf");
    writeFile(dir, "k.csv", "0, 0,0,0,1\n1, 0,0,1,0\n");
    writeFile(dir, "t.csv", "inf\n-inf\n0.5\n");
    writeFile(dir, "kt.csv", "7, 0, 0,0,0,1\n7, 1, 0,0,1,0\n");
    writeFile(dir, "tt.csv", "7, -inf\n7, inf\n");
    const double s = std::sqrt(0.5);
    for (const std::string dev : {"", " --device cpu", " --check"}) {
        for (const std::string cmd : {"sample --extrapolate clamp", "sample --interp nlerp --extrapolate clamp",
                                      "sample --interp spline --extrapolate clamp", "slerp --clamp"}) {
            INFO(cmd << dev);
            auto r = runCli(cmd + " --keys k.csv --times t.csv" + dev, "", dir);
            INFO(r.err);
            REQUIRE(r.rc == 0);
            auto v = numbers(r.out);
            REQUIRE(v.size() == 12);
            CHECK(std::fabs(v[2] - 1) < 1e-6);  // +inf: the last key (0,0,1,0)
            CHECK(std::fabs(v[3]) < 1e-6);
            CHECK(std::fabs(v[7] - 1) < 1e-6);   // -inf: the first key (0,0,0,1)
            CHECK(std::fabs(v[10] - s) < 1e-6);  // 0.5: half way
            CHECK(std::fabs(v[11] - s) < 1e-6);
        }
        auto r = runCli("sample --tracks --extrapolate clamp --keys kt.csv --times tt.csv" + dev, "", dir);
        INFO(r.err);
        REQUIRE(r.rc == 0);
        auto v = numbers(r.out);
        REQUIRE(v.size() == 8);
        CHECK(std::fabs(v[3] - 1) < 1e-6);
        CHECK(std::fabs(v[6] - 1) < 1e-6);
    }
    // NaN is no time, in any mode; an infinite track id is no id; without clamp infinity stays refused.
    writeFile(dir, "nan.csv", "0.5\nnan\n");
    writeFile(dir, "tinf.csv", "inf, 0.5\n");
    const std::pair<std::string, std::string> bad[] = {
        {"sample --extrapolate clamp --keys k.csv --times nan.csv",
         "nan.csv:2:1: non-finite value nan (NaN is not a time"},
        {"slerp --clamp --keys k.csv --times nan.csv", "nan.csv:2:1: non-finite value nan (NaN is not a time"},
        {"sample --tracks --extrapolate clamp --keys kt.csv --times tinf.csv",
         "tinf.csv:1:1: non-finite value inf (a track id"},
        {"sample --keys k.csv --times t.csv",
         "t.csv:1:1: non-finite value 'inf' (NaN and infinity are not allowed here)"},
        {"sample --extrapolate extend --keys k.csv --times t.csv", "t.csv:1:1: non-finite value 'inf'"},
    };
    for (const auto& [cmd, msg] : bad) {
        INFO(cmd);
        auto r = runCli(cmd + " -o out.csv", "", dir);
        CHECK(r.rc == 2);
        CHECK_THAT(r.err, Catch::Contains(msg));
        CHECK_FALSE(std::filesystem::exists(dir + "/out.csv"));
    }
}
