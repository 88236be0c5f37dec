// The quatvk tool: convert, compose, rotate, validate, devices, demo — outputs, exit codes, messages.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <sstream>

#include "support.hpp"

using quatvk_test::numbers;
using quatvk_test::runCli;
using quatvk_test::tempDir;
using quatvk_test::writeFile;

TEST_CASE("cli: convert rotvec -> quat -> matrix -> euler with --check", "[cli][gpu]") {
    auto r = runCli("convert --from rotvec --to quat --check", "0 0 1.5707963267948966\n3.14159265 0 0\n");
    REQUIRE(r.rc == 0);
    auto q = numbers(r.out);
    REQUIRE(q.size() == 8);
    CHECK(q[2] == Approx(std::sqrt(0.5)).margin(1e-6));
    CHECK(q[3] == Approx(std::sqrt(0.5)).margin(1e-6));
    CHECK(std::fabs(q[4]) == Approx(1).margin(1e-6));
    CHECK(q[7] >= 0);
    CHECK_THAT(r.err, Catch::Contains("check: quaternion components max error"));

    // Matrix output is 9 numbers per row, row-major: Rz(90) = [0 -1 0; 1 0 0; 0 0 1].
    auto m = runCli("convert --from quat --to matrix", "0,0,0.70710678,0.70710678\n");
    REQUIRE(m.rc == 0);
    auto v = numbers(m.out);
    REQUIRE(v.size() == 9);
    CHECK(v[1] == Approx(-1).margin(1e-6));
    CHECK(v[3] == Approx(1).margin(1e-6));
    CHECK(v[8] == Approx(1).margin(1e-6));

    // Euler in degrees, intrinsic ZYX (yaw, pitch, roll).
    auto e = runCli("convert --from euler --to euler --seq ZYX --degrees --check", "30 20 10\n");
    REQUIRE(e.rc == 0);
    auto ang = numbers(e.out);
    REQUIRE(ang.size() == 3);
    CHECK(ang[0] == Approx(30).margin(1e-4));
    CHECK(ang[1] == Approx(20).margin(1e-4));
    CHECK(ang[2] == Approx(10).margin(1e-4));
}

TEST_CASE("cli: --device cpu gives the reference result, gimbal lock warns", "[cli][gpu]") {
    auto r = runCli("convert --from euler --to euler --seq xyz --device cpu", "0.3 1.5707963267948966 0.2\n");
    REQUIRE(r.rc == 0);
    auto a = numbers(r.out);
    REQUIRE(a.size() == 3);
    CHECK(a[2] == 0.0);
    CHECK_THAT(r.err, Catch::Contains("gimbal lock") && Catch::Contains("<stdin>:1"));
}

TEST_CASE("cli: files in and out, .npy output, header line, comments", "[cli][gpu]") {
    std::string dir = tempDir("convert");
    writeFile(dir, "q.csv", "# two rotations\nx,y,z,w\n0 0 0 1\n1 0 0 0\n");
    auto r = runCli("convert --from quat --to axis-angle -i q.csv -o out.csv", "", dir);
    REQUIRE(r.rc == 0);
    auto v = numbers(quatvk_test::readFile(dir + "/out.csv"));
    REQUIRE(v.size() == 8);
    CHECK(v[0] == 1.0);  // identity: axis (1,0,0), angle 0
    CHECK(v[3] == 0.0);
    CHECK(v[7] == Approx(3.14159265).margin(1e-6));
    auto n = runCli("convert --from quat --to rotvec -i q.csv -o out.npy", "", dir);
    REQUIRE(n.rc == 0);
    std::string npy = quatvk_test::readFile(dir + "/out.npy");
    CHECK(npy.substr(1, 5) == "NUMPY");
    CHECK_THAT(npy, Catch::Contains("(2, 3)"));
}

TEST_CASE("cli: bad input names file, line and column, exit 2, no output file", "[cli][gpu]") {
    std::string dir = tempDir("bad");
    writeFile(dir, "cols.csv", "0 0 0 1\n0 0 1\n");
    writeFile(dir, "text.csv", "0 0 0 1\n0 abc 0 1\n");
    writeFile(dir, "nan.csv", "0 0 0 1\nnan 0 0 1\n");
    writeFile(dir, "zero.csv", "0 0 0 1\n0 0 0 0\n");
    writeFile(dir, "empty.csv", "# nothing\n");
    writeFile(dir, "refl.csv", "1 0 0 0 1 0 0 0 -1\n");
    struct Case {
        std::string args, message;
    };
    const Case cases[] = {
        {"convert --from quat --to matrix -i cols.csv -o out.csv", "cols.csv:2"},
        {"convert --from quat --to matrix -i text.csv -o out.csv", "text.csv:2:2"},
        {"convert --from quat --to matrix -i nan.csv -o out.csv", "nan.csv:2:1"},
        {"convert --from quat --to matrix -i zero.csv -o out.csv", "zero.csv:2"},
        {"convert --from quat --to matrix -i empty.csv -o out.csv", "no rows"},
        {"convert --from matrix --to quat -i refl.csv -o out.csv", "determinant"},
        {"convert --from quat --to matrix -i missing.csv -o out.csv", "missing.csv"},
    };
    for (const auto& c : cases) quatvk_test::checkRejected(c.args, c.message, dir);
}

TEST_CASE("cli: usage errors exit 2 and say what is wrong", "[cli]") {
    struct Case {
        std::string args, message;
    };
    const Case cases[] = {
        {"convert --from quat", "missing required option --to"},
        {"convert --from quaternion --to matrix", "unknown kind 'quaternion'"},
        {"convert --from euler --to quat", "--seq"},
        {"convert --from euler --seq xyx2 --to quat", "xyx2"},
        {"convert --from quat --to matrix --bogus", "--bogus"},
        {"frobnicate", "unknown command"},
        {"compose -a - -b -", "both be stdin"},
    };
    for (const auto& c : cases) {
        auto r = runCli(c.args);
        INFO(c.args << "\nstderr: " << r.err);
        CHECK(r.rc == 2);
        CHECK_THAT(r.err, Catch::Contains(c.message));
    }
    auto h = runCli("convert --help");
    CHECK(h.rc == 0);
    CHECK_THAT(h.out, Catch::Contains("--from") && Catch::Contains("--seq"));
}

TEST_CASE("cli: compose and rotate with broadcasting, row-count mismatch", "[cli][gpu]") {
    std::string dir = tempDir("compose");
    writeFile(dir, "a.csv", "0 0 0.70710678 0.70710678\n");           // Rz(90)
    writeFile(dir, "b.csv", "0.70710678 0 0 0.70710678\n0 0 0 1\n");  // Rx(90), identity
    writeFile(dir, "p.csv", "0 1 0\n1 0 0\n");
    auto c = runCli("compose -a a.csv -b b.csv -o ab.csv --check", "", dir);
    REQUIRE(c.rc == 0);
    auto r = runCli("rotate --quat ab.csv --points p.csv --check", "", dir);
    REQUIRE(r.rc == 0);
    auto v = numbers(r.out);
    REQUIRE(v.size() == 6);
    // Rz(90) Rx(90) (0,1,0) = Rz(90) (0,0,1) = (0,0,1); Rz(90) I (1,0,0) = (0,1,0).
    CHECK(v[2] == Approx(1).margin(1e-6));
    CHECK(v[4] == Approx(1).margin(1e-6));
    writeFile(dir, "three.csv", "0 0 0 1\n0 0 0 1\n0 0 0 1\n");
    auto bad = runCli("rotate --quat three.csv --points p.csv -o out.csv", "", dir);
    CHECK(bad.rc == 2);
    CHECK_THAT(bad.err, Catch::Contains("three.csv has 3 rows"));
    CHECK_FALSE(std::filesystem::exists(dir + "/out.csv"));
}

TEST_CASE("cli: validate, devices and demo", "[cli][gpu]") {
    auto v = runCli("validate --n 300");
    CHECK(v.rc == 0);
    CHECK_THAT(v.out, Catch::Contains("toEuler (24 sequences)") && Catch::Contains("all operations within tolerance"));
    auto j = runCli("validate --n 50 --json");
    CHECK(j.rc == 0);
    CHECK_THAT(j.out, Catch::Contains("\"pass\": true"));
    auto d = runCli("devices --json");
    CHECK(d.rc == 0);
    CHECK_THAT(d.out, Catch::Contains("\"chosen\": true"));
    auto nodev = runCli("devices", "", "");
    CHECK(nodev.rc == 0);
    auto demo = runCli("demo --seconds 0.5 --performers 1 --out " + tempDir("cli-demo") +
                       "/out");  // the full check: demo_cli_test.cpp
    CHECK(demo.rc == 0);
    CHECK_THAT(demo.out, Catch::Contains("all stages ok"));
}

TEST_CASE("cli: no matching device is a device error (exit 3) that lists the devices", "[cli][gpu]") {
    auto r = runCli("convert --from quat --to matrix --device no-such-gpu", "0 0 0 1\n");
    CHECK(r.rc == 3);
    CHECK_THAT(r.err, Catch::Contains("no-such-gpu") && Catch::Contains("llvmpipe"));
}

TEST_CASE("cli: without any Vulkan driver the error says how to install lavapipe (exit 3)", "[cli]") {
    auto r = runCli("convert --from quat --to matrix", "0 0 0 1\n", "");
    REQUIRE(r.rc == 0);  // sanity: works with the driver
    auto none = quatvk_test::runCliEnv(
        "QUATVK_VALIDATION=0 VK_ICD_FILENAMES=/nonexistent/icd.json VK_DRIVER_FILES=/nonexistent/icd.json",
        "convert --from quat --to matrix", "0 0 0 1\n");
    CHECK(none.rc == 3);
    CHECK_THAT(none.err, Catch::Contains("mesa-vulkan-drivers"));
    CHECK(none.out.empty());
}

TEST_CASE("cli convert --device auto: --check says where the calls ran", "[cli][gpu]") {
    const std::string in = "0,0,0,1\n0.5,0.5,0.5,0.5\n";
    auto a = quatvk_test::runCli("convert --from quat --to matrix --device auto --check", in);
    CHECK(a.rc == 0);
    // lavapipe (a CPU device): the built-in crossover keeps element-wise calls on the host.
    CHECK_THAT(a.err, Catch::Contains("ok; ran on: "));
    CHECK_THAT(a.err, Catch::Contains("(auto policy)"));
    auto d = quatvk_test::runCli("convert --from quat --to matrix --check", in);
    CHECK(d.rc == 0);
    CHECK_THAT(d.err, Catch::Contains("ok; ran on: device "));
    CHECK(d.out == a.out);
    auto c = quatvk_test::runCli("convert --from quat --to matrix --device cpu --check", in);
    CHECK_THAT(c.err, Catch::Contains("ok; ran on: CPU reference"));
    auto e = quatvk_test::runCliEnv("QUATVK_DEVICE=auto", "convert --from quat --to matrix --check", in);
    CHECK_THAT(e.err, Catch::Contains("(auto policy)"));
}

TEST_CASE("cli convert: quaternions of any scale and either sign give the rotation of q/|q|", "[cli][gpu]") {
    // To matrices, rotation vectors, axis-angle and Euler angles the quaternions go as they are
    // (each gives the rotation of q/|q|, the same for q and -q: the half-turn row 1,0,0,0 at
    // negative scales checks that toEuler gives pi, not -pi); quaternions out take the normalised
    // w >= 0 form. Every result must match the unit, w >= 0 form of each row.
    const double rows[][4] = {
        {0.1, -0.2, 0.3, 0.9},  {0.5, 0.5, -0.5, 0.5}, {0.0, 0.0, 0.7071067811865476, 0.7071067811865476},
        {0.3, 0.1, -0.6, -0.2}, {1.0, 0.0, 0.0, 0.0},  {0.0, 0.6, 0.0, 0.8}};
    // 1e-30 and 1e30 as well: the CLI refuses only a zero norm, as the library and the Python
    // module (a threshold |q|^2 <= 1e-30 would refuse valid input).
    const double scales[] = {1e-30, -1e-20, 1e-7, -1e-7, 1.0, -1.0, 3e5, -3e5, 1e30};
    std::ostringstream raw, unit;
    raw.precision(9);
    unit.precision(17);
    for (const auto& q : rows) {
        const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        const double s = q[3] < 0 ? -1.0 / n : 1.0 / n;
        for (double k : scales) {
            raw << q[0] * k << ',' << q[1] * k << ',' << q[2] * k << ',' << q[3] * k << '\n';
            unit << q[0] * s << ',' << q[1] * s << ',' << q[2] * s << ',' << q[3] * s << '\n';
        }
    }
    for (const char* to : {"matrix", "rotvec", "axis-angle", "euler --seq xyz", "euler --seq ZXZ", "quat"}) {
        INFO(to);
        auto a = runCli(std::string("convert --from quat --check --to ") + to, raw.str());
        auto b = runCli(std::string("convert --from quat --to ") + to, unit.str());
        REQUIRE(a.rc == 0);
        REQUIRE(b.rc == 0);
        CHECK_THAT(a.err, Catch::Contains("check:"));
        const auto va = numbers(a.out), vb = numbers(b.out);
        REQUIRE(va.size() == vb.size());
        REQUIRE(!va.empty());
        for (std::size_t i = 0; i < va.size(); ++i) {
            INFO("value " << i);
            CHECK(va[i] == Approx(vb[i]).margin(2e-6));
        }
    }
}

TEST_CASE("cli: --sync and QUATVK_SYNC=1 write the same file as the default", "[cli][gpu]") {
    const std::string dir = tempDir("sync");
    writeFile(dir, "q.csv", "0.1,0.2,0.3,0.9\n0,0,1,0\n");
    auto plain = runCli("convert --from quat --to matrix -i q.csv -o a.npy", "", dir);
    auto sync = runCli("convert --from quat --to matrix --sync -i q.csv -o b.npy", "", dir);
    auto env = quatvk_test::runCliEnv("QUATVK_SYNC=1",
                                      "convert --from quat --to matrix -i " + dir + "/q.csv -o " + dir + "/c.npy");
    REQUIRE(plain.rc == 0);
    REQUIRE(sync.rc == 0);
    REQUIRE(env.rc == 0);
    const std::string a = quatvk_test::readFile(dir + "/a.npy");
    CHECK(a.size() > 2 * 36);
    CHECK(quatvk_test::readFile(dir + "/b.npy") == a);
    CHECK(quatvk_test::readFile(dir + "/c.npy") == a);
    // No temporaries left beside the outputs.
    for (const std::string& e : quatvk_test::dirEntries(dir)) CHECK(e.find(".tmp.") == std::string::npos);
    auto help = runCli("convert --help");
    CHECK_THAT(help.out, Catch::Contains("--sync"));
}

TEST_CASE("cli convert: --degrees reduces large angles modulo 360 before rounding to float32 radians", "[cli][gpu]") {
    // 100000.5 deg = 277 turns + 280.5 deg = -79.5 deg: the half angle's sine and cosine to 1e-7
    // (float(100000.5 * pi / 180) was 1.3e-5 rad off, and --check passed: both paths shared it).
    const double h = -79.5 * std::numbers::pi / 360.0;
    struct Case {
        const char* args;
        const char* row;
        std::vector<double> want;
    };
    const Case cases[] = {
        {"--from euler --seq xyz", "100000.5 0 0\n", {std::sin(h), 0, 0, std::cos(h)}},
        {"--from euler --seq ZYX", "0 0 -100000.5\n", {-std::sin(h), 0, 0, std::cos(h)}},
        {"--from axis-angle", "1 0 0 100000.5\n", {std::sin(h), 0, 0, std::cos(h)}},
        {"--from rotvec", "0 0 100000.5\n", {0, 0, std::sin(h), std::cos(h)}},
    };
    // --degrees where no angle goes in or out is refused, as --seq is.
    auto r = runCli("convert --from quat --to matrix --degrees", "0,0,0,1\n");
    CHECK(r.rc == 2);
    CHECK_THAT(r.err, Catch::Contains("--degrees is only used with Euler angles, rotation vectors or axis-angle"));
    for (const auto& c : cases) {
        for (const char* dev : {"", " --device cpu"}) {
            const std::string args = std::string("convert ") + c.args + " --to quat --degrees --check" + dev;
            INFO(args);
            auto r = runCli(args, c.row);
            REQUIRE(r.rc == 0);
            auto v = numbers(r.out);
            REQUIRE(v.size() == 4);
            const double sgn = v[3] * c.want[3] < 0 ? -1.0 : 1.0;
            for (int k = 0; k < 4; ++k) CHECK(v[k] == Approx(sgn * c.want[k]).margin(2e-7));
        }
    }
}
