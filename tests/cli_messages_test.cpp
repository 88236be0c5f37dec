// Messages and contract points of the tool: .npy on stdin, binary
// garbage is not a header, singular and non-orthogonal matrices, one "quatvk CMD:" prefix,
// devices --json without a driver, QUATVK_DEVICE=cpu, .npy dtypes, mean --check conditioning,
// group ids beyond 2^53, compose --check on non-unit products.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "io/table.hpp"
#include "quatvk/align.hpp"
#include "quatvk/errors.hpp"
#include "support.hpp"

namespace fs = std::filesystem;
using quatvk_test::checkRejected;
using quatvk_test::numbers;
using quatvk_test::readFile;
using quatvk_test::runCli;
using quatvk_test::runCliEnv;
using quatvk_test::tempDir;
using quatvk_test::writeFile;

namespace {
const char* kNoDriver =
    "QUATVK_VALIDATION=0 VK_ICD_FILENAMES=/nonexistent/icd.json VK_DRIVER_FILES=/nonexistent/icd.json";
const std::string kMatrix = "1,0,0,0,1,0,0,0,1\n-1,0,0,0,-1,0,0,0,1\n";
}  // namespace

TEST_CASE("cli messages: a .npy file on stdin is read as .npy", "[cli]") {
    const std::string dir = tempDir("msg_npy_stdin");
    const std::vector<double> q{0, 0, 0, 1, 0, 0, 1, 0};
    quatvk::cli::writeTable(dir + "/q.npy", 2, 4, std::span<const double>(q));
    auto r = runCli("convert --from quat --to matrix --device cpu", readFile(dir + "/q.npy"));
    CHECK(r.rc == 0);
    CHECK(r.out == kMatrix);
    // A truncated one names <stdin>.
    auto bad = runCli("convert --from quat --to matrix --device cpu", readFile(dir + "/q.npy").substr(0, 100));
    CHECK(bad.rc == 2);
    CHECK_THAT(bad.err, Catch::Contains("<stdin>: truncated .npy file"));
}

TEST_CASE("cli messages: a first line of binary garbage is not a header", "[cli]") {
    const std::string dir = tempDir("msg_garbage");
    writeFile(dir, "g.csv", std::string("\x00\x01\x02,\xff\xfe,ab,cd\n0,0,0,1\n", 20));
    checkRejected("convert --from quat --to matrix --device cpu -i g.csv -o out.csv",
                  "g.csv:1:1: not a number: '\\x00\\x01\\x02' (and not a header line either", dir);
    writeFile(dir, "dash.csv", "-,-,-,-\n0,0,0,1\n");
    checkRejected("convert --from quat --to matrix --device cpu -i dash.csv -o out.csv",
                  "dash.csv:1:1: not a number: '-'", dir);
    // Names are still headers: letters, digits, punctuation, UTF-8.
    for (const char* header :
         {"x,y,z,w", "qx [1],qy,qz,qw", "q_x q_y q_z q_w", "\xCE\xB1,\xCE\xB2,\xCE\xB3,\xCE\xB4", "x1,y2,z3,w4"}) {
        INFO(header);
        auto r = runCli("convert --from quat --to matrix --device cpu", std::string(header) + "\n0,0,0,1\n0,0,1,0\n");
        CHECK(r.rc == 0);
        CHECK(r.out == kMatrix);
    }
    // The reader itself (the fuzz target's entry point) says the same.
    using quatvk::cli::parseCsv;
    CHECK_THROWS_WITH(parseCsv(std::string("\x7f\x45LF\x02\n1\n"), "b.csv", {{1}, false, false, ""}),
                      Catch::Contains("b.csv:1:1: not a number") && Catch::Contains("not a header line either"));
    CHECK_THROWS_WITH(parseCsv("x\xC3(,y\n1,2\n", "u.csv", {{2}, false, false, ""}), Catch::Contains("u.csv:1:1"));
    CHECK(parseCsv("time,x\n1,2\n", "h.csv", {{2}, false, false, ""}).rows == 1);
}

TEST_CASE("cli messages: singular and non-orthogonal matrices are described in plain numbers", "[cli]") {
    const std::string dir = tempDir("msg_matrix");
    writeFile(dir, "zero.csv", "0,0,0,0,0,0,0,0,0\n");
    checkRejected("convert --from matrix --to quat --device cpu -i zero.csv -o out.csv",
                  "zero.csv:1: matrix is singular (determinant 0); a rotation has determinant +1", dir);
    writeFile(dir, "refl.csv", "-1,0,0,0,1,0,0,0,1\n");
    checkRejected("convert --from matrix --to quat --device cpu -i refl.csv -o out.csv",
                  "refl.csv:1: matrix has determinant -1; a rotation has +1 (a reflection is not a rotation)", dir);
    writeFile(dir, "huge.csv", "1e30,0,0,0,1e30,0,0,0,1e30\n");
    auto r = runCli("convert --from matrix --to quat --device cpu -i huge.csv -o out.csv", "", dir);
    CHECK(r.rc == 2);
    CHECK_THAT(r.err, Catch::Contains("huge.csv:1: matrix is not a rotation (|R^T R - I| = 1e+60 > 0.05)"));
    CHECK(r.err.size() < 200);  // not 79 digits
    writeFile(dir, "scaled.csv", "2,0,0,0,2,0,0,0,2\n");
    checkRejected("convert --from matrix --to quat --device cpu -i scaled.csv -o out.csv", "(|R^T R - I| = 3 > 0.05)",
                  dir);
}

TEST_CASE("cli messages: one 'quatvk CMD:' prefix on library errors", "[cli][gpu]") {
    auto r = runCli("convert --from quat --to matrix --device 99", "0,0,0,1\n");
    CHECK(r.rc == 3);
    CHECK_THAT(r.err, Catch::StartsWith("quatvk convert: no Vulkan device matches '99'"));
    CHECK_THAT(r.err, !Catch::Contains("quatvk: "));
}

TEST_CASE("cli messages: devices --json without a driver still prints JSON", "[cli]") {
    auto r = runCliEnv(kNoDriver, "devices --json");
    CHECK(r.rc == 3);
    CHECK_THAT(r.out, Catch::StartsWith("{\"devices\": [") && Catch::Contains("], \"chosen\": \"\", \"error\": \"") &&
                          Catch::Contains("mesa-vulkan-drivers") && Catch::EndsWith("\"}\n"));
    auto text = runCliEnv(kNoDriver, "devices");
    CHECK(text.rc == 3);
    CHECK_THAT(text.err, Catch::Contains("mesa-vulkan-drivers"));
}

TEST_CASE("cli contract: QUATVK_DEVICE=cpu works like --device cpu, --device wins", "[cli]") {
    const std::string dir = tempDir("msg_env_cpu");
    writeFile(dir, "q.csv", "0,0,0,1\n0,0,1,0\n");
    writeFile(dir, "a.csv", "0 0 0\n1 0 0\n0 1 0\n0 0 1\n");
    // No Vulkan driver at all: only the CPU path can answer.
    const std::string env = std::string(kNoDriver) + " QUATVK_DEVICE=cpu";
    for (const std::string args :
         {"convert --from quat --to matrix -i " + dir + "/q.csv",
          "compose -a " + dir + "/q.csv -b " + dir + "/q.csv --check", "mean -i " + dir + "/q.csv",
          "align --src " + dir + "/a.csv --dst " + dir + "/a.csv"}) {
        INFO(args);
        auto viaEnv = runCliEnv(env, args);
        auto viaOption = runCliEnv(kNoDriver, args + " --device cpu");
        CHECK(viaEnv.rc == 0);
        CHECK(viaOption.rc == 0);
        CHECK(viaEnv.out == viaOption.out);
        CHECK_FALSE(viaEnv.out.empty());
    }
    // An explicit --device overrides the environment (and here finds no driver).
    auto gpu = runCliEnv(env, "convert --from quat --to matrix --device 0 -i " + dir + "/q.csv");
    CHECK(gpu.rc == 3);
    // validate compares a Vulkan device with the CPU: 'cpu' is refused with a reason.
    auto v = runCliEnv("QUATVK_DEVICE=cpu", "validate --n 10");
    CHECK(v.rc == 2);
    CHECK_THAT(v.err, Catch::Contains("'cpu' (from QUATVK_DEVICE) is not a Vulkan device"));
    // devices says what QUATVK_DEVICE=cpu means, exit 0 where the listing works.
    auto d = runCliEnv(kNoDriver + std::string(" QUATVK_DEVICE=cpu"), "devices --json");
    CHECK(d.rc == 3);  // no driver: nothing to list, but the JSON comes
    CHECK_THAT(d.out, Catch::Contains("\"error\""));
}

TEST_CASE("cli contract: devices with QUATVK_DEVICE=cpu, .npy dtypes per command", "[cli][gpu]") {
    auto d = runCliEnv("QUATVK_DEVICE=cpu", "devices");
    CHECK(d.rc == 0);
    CHECK_THAT(d.out, Catch::Contains("QUATVK_DEVICE=cpu: the data commands use the double CPU reference"));
    auto dj = runCliEnv("QUATVK_DEVICE=cpu", "devices --json");
    CHECK(dj.rc == 0);
    CHECK_THAT(dj.out, Catch::Contains("\"chosen\": \"cpu\""));

    // float32 for the element-wise commands (GPU results are float32), float64 for align and
    // mean (finished in double on the host).
    const std::string dir = tempDir("msg_dtype");
    writeFile(dir, "q.csv", "0,0,0,1\n0,0,0.6,0.8\n");
    writeFile(dir, "a.csv", "0 0 0\n1 0 0\n0 1 0\n0 0 1\n");
    struct Case {
        std::string args, out, descr;
    };
    const Case cases[] = {{"convert --from quat --to matrix -i q.csv", "c.npy", "'<f4'"},
                          {"compose -a q.csv -b q.csv", "p.npy", "'<f4'"},
                          {"rotate --quat q.csv --points q3.csv", "r.npy", "'<f4'"},
                          {"slerp --pairs pairs.csv", "s.npy", "'<f4'"},
                          {"mean -i q.csv", "m.npy", "'<f8'"},
                          {"align --src a.csv --dst a.csv", "a.npy", "'<f8'"}};
    writeFile(dir, "q3.csv", "1 2 3\n4 5 6\n");
    writeFile(dir, "pairs.csv", "0,0,0,1,0,0,1,0,0.5\n");
    for (const Case& c : cases) {
        for (const char* dev : {"", " --device cpu"}) {
            INFO(c.args << dev);
            auto r = runCli(c.args + dev + " -o " + c.out, "", dir);
            CHECK(r.rc == 0);
            CHECK_THAT(readFile(dir + "/" + c.out), Catch::Contains("'descr': " + c.descr));
        }
    }
}

TEST_CASE("cli contract: group ids must lie below 2^53 in magnitude, never merged", "[cli]") {
    const std::string dir = tempDir("msg_groups");
    // 9007199254740993 reads as 9007199254740992: two groups would silently become one.
    writeFile(dir, "q.csv", "9007199254740993,0,0,0,1\n9007199254740992,0,0,1,0\n");
    checkRejected("mean --groups --device cpu -i q.csv -o out.csv",
                  "q.csv:1:1: group id 9007199254740992 is too large: ids must lie strictly between -2^53 and 2^53",
                  dir);
    writeFile(dir, "neg.csv", "-9007199254740992,0,0,0,1\n");
    checkRejected("mean --groups --device cpu -i neg.csv -o out.csv", "group id -9007199254740992 is too large", dir);
    writeFile(dir, "pa.csv", "1e300,0,0,0\n1e300,1,0,0\n1e300,0,1,0\n");
    checkRejected("align --groups --device cpu --src pa.csv --dst pa.csv -o out.csv",
                  "pa.csv:1:1: group id 1.0000000000000001e+300 is too large", dir);
    // The largest exact ids are fine, and stay apart.
    writeFile(dir, "ok.csv", "9007199254740991,0,0,0,1\n9007199254740990,0,0,1,0\n-9007199254740991,0,1,0,0\n");
    auto r = runCli("mean --groups --device cpu -i ok.csv", "", dir);
    CHECK(r.rc == 0);
    CHECK(numbers(r.out).size() == 12);
    // Track ids follow the same rule and message (sample said "is not an integer" from 9e15 on).
    writeFile(dir, "kt.csv", "9007199254740993,0,0,0,0,1\n9007199254740993,1,0,0,1,0\n");
    writeFile(dir, "tt.csv", "9007199254740993,0.5\n");
    checkRejected("sample --tracks --device cpu --keys kt.csv --times tt.csv -o out.csv",
                  "kt.csv:1:1: track id 9007199254740992 is too large: ids must lie strictly between -2^53 and 2^53",
                  dir);
    writeFile(dir, "kt2.csv", "9007199254740991,0,0,0,0,1\n9007199254740991,1,0,0,1,0\n");
    writeFile(dir, "tt2.csv", "9007199254740991,0.5\n");
    CHECK(runCli("sample --tracks --device cpu --keys kt2.csv --times tt2.csv", "", dir).rc == 0);
    // align --json into a .npy name is refused (it wrote JSON text into out.npy).
    auto j = runCli("align --src pa.csv --dst pa.csv --json -o out.npy", "", dir);
    CHECK(j.rc == 2);
    CHECK_THAT(j.err, Catch::Contains("--json writes JSON text"));
    CHECK_FALSE(fs::exists(dir + "/out.npy"));
}

TEST_CASE("cli contract: compose --check is relative for non-unit products", "[cli]") {
    const std::string dir = tempDir("msg_compose");
    // |a| |b| ~ 1e4: float32 products are ~1e-3 off in absolute terms, ~1e-7 relative.
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-100, 100);
    std::string a, b;
    for (int i = 0; i < 200; ++i) {
        char la[160], lb[160];
        std::snprintf(la, sizeof la, "%.9g,%.9g,%.9g,%.9g\n", u(rng), u(rng), u(rng), u(rng));
        std::snprintf(lb, sizeof lb, "%.9g,%.9g,%.9g,%.9g\n", u(rng), u(rng), u(rng), u(rng));
        a += la;
        b += lb;
    }
    writeFile(dir, "a.csv", a);
    writeFile(dir, "b.csv", b);
    auto r = runCli("compose -a a.csv -b b.csv --check --device cpu -o out.csv", "", dir);
    CHECK(r.rc == 0);
    CHECK_THAT(r.err, Catch::Contains("check: quaternion components (relative to max(1, |a b|)) max error") &&
                          Catch::Contains(": ok"));
    CHECK(fs::exists(dir + "/out.csv"));
}

TEST_CASE("cli contract: mean --check has align's conditioning allowance", "[cli][gpu]") {
    const std::string dir = tempDir("msg_mean_check");
    // Uniformly random rotations: the eigenvalues of sum q q^T are close together (small gap),
    // the answer moves by ~5e-7 / gap under float32 sums, as align's --check allows.
    std::string q;
    const auto quats = quatvk_test::randomQuats(4000, 11);
    for (const auto& e : quats) {
        char l[160];
        std::snprintf(l, sizeof l, "%.9g,%.9g,%.9g,%.9g\n", e.x, e.y, e.z, e.w);
        q += l;
    }
    writeFile(dir, "q.csv", q);
    auto r = runCli("mean -i q.csv --check -o out.csv", "", dir);
    CHECK(r.rc == 0);
    CHECK_THAT(r.err, Catch::Contains("check: mean rotation (rad, per unit of conditioning) max error"));
    REQUIRE(fs::exists(dir + "/out.csv"));
    // The rule itself: the GPU answer is within 2e-6 rad x max(1, 0.25 / relative gap) of the
    // double reference (the raw error here is 3.5e-6 rad on lavapipe, gap 0.021: the old check without the
    // allowance failed it).
    std::vector<quatvk::Quatd> qd(quats.size());
    for (std::size_t i = 0; i < quats.size(); ++i) qd[i] = quatvk_test::toD(quats[i]);
    const std::uint32_t offsets[2] = {0, std::uint32_t(quats.size())};
    quatvk::MeanResult ref[1];
    quatvk::cpu::meanGroups<double>(qd, offsets, ref);
    const auto got = numbers(readFile(dir + "/out.csv"));
    REQUIRE(got.size() == 4);
    const double raw = quatvk_test::rotationDistance({got[0], got[1], got[2], got[3]}, ref[0].q);
    const double relgap = (ref[0].eigenvalues[0] - ref[0].eigenvalues[1]) / ref[0].eigenvalues[0];
    const double allowance = std::max(1.0, 0.25 / relgap);
    INFO("raw error " << raw << " rad, relative gap " << relgap << ", allowance x" << allowance);
    CHECK(raw <= quatvk::kAlignRotationTol * allowance);
}

TEST_CASE(
    "cli contract: a value beyond float32 is refused with its place, from float64 .npy files and every command's CSV",
    "[cli]") {
    // The library takes these values as float: 1e39 would become infinity (NaN results with exit
    // 0 if float64 .npy inputs and align, mean and sample's CSV were not checked). Track ids
    // and clock times stay double: 1e300 as a key time is no float32 value.
    const std::string dir = tempDir("msg_float32_range");
    const std::vector<double> rv{0.1, 0.2, 0.3, 1e39, 0, 0};
    quatvk::cli::writeTable(dir + "/rv.npy", 2, 3, std::span<const double>(rv));
    const std::vector<double> aa{1, 0, 0, 0.5, 0, 1, 0, -3.5e38};
    quatvk::cli::writeTable(dir + "/aa.npy", 2, 4, std::span<const double>(aa));
    writeFile(dir, "id.csv", "0,0,0,1\n0,0,0,1\n");
    writeFile(dir, "a.csv", "0,0,0\n1,0,0\n0,1,0\n");
    writeFile(dir, "b.csv", "0,0,0\n1,0,0\n0,1,1e39\n");
    writeFile(dir, "ga.csv", "7,0,0,0\n7,1,0,0\n7,0,1,0\n");
    writeFile(dir, "gb.csv", "7,0,0,0\n7,1,0,0\n7,0,1,-1e39\n");
    writeFile(dir, "w.csv", "1\n1\n1e39\n");
    writeFile(dir, "m.csv", "0,0,0,1\n0,0,0.7071068,0.7071068\n0,0,0,1\n");
    writeFile(dir, "k.csv", "0,0,0,0,1\n1e300,0,0,1e39,0\n");
    writeFile(dir, "t.csv", "0.5\n");
    const std::string beyond = "number out of range: ";
    checkRejected("convert --from rotvec --to quat -i rv.npy -o out.csv",
                  "rv.npy:row 2, column 1: " + beyond + "1e+39 (beyond float32", dir);
    checkRejected("convert --from rotvec --to quat --device cpu -i rv.npy -o out.csv",
                  "rv.npy:row 2, column 1: " + beyond, dir);
    checkRejected("convert --from axis-angle --to quat -i aa.npy -o out.csv",
                  "aa.npy:row 2, column 4: " + beyond + "-3.5e+38", dir);
    checkRejected("rotate --quat id.csv --points rv.npy -o out.csv", "rv.npy:row 2, column 1: " + beyond, dir);
    checkRejected("align --src a.csv --dst b.csv -o out.csv", "b.csv:3:3: " + beyond + "'1e39' (beyond float32", dir);
    checkRejected("align --src a.csv --dst b.csv --check -o out.csv", "b.csv:3:3: " + beyond, dir);
    checkRejected("align --groups --src ga.csv --dst gb.csv -o out.csv", "gb.csv:3:4: " + beyond + "'-1e39'", dir);
    checkRejected("align --src a.csv --dst a.csv --weights w.csv -o out.csv", "w.csv:3:1: " + beyond, dir);
    checkRejected("mean -i m.csv --weights w.csv -o out.csv", "w.csv:3:1: " + beyond, dir);
    checkRejected("sample --keys k.csv --times t.csv -o out.csv", "k.csv:2:4: " + beyond + "'1e39'", dir);
    // The largest float32 itself is a value; so is a key time beyond float32.
    writeFile(dir, "big.csv", "0,0,0\n1,0,0\n0,1,3.4028234e38\n");
    CHECK(runCli("align --src a.csv --dst big.csv --device cpu", "", dir).rc != 2);
    writeFile(dir, "kt.csv", "1e300,0,0,0,1\n2e300,0,0,1,0\n");
    writeFile(dir, "tt.csv", "1.5e300\n");
    auto r = runCli("sample --keys kt.csv --times tt.csv --device cpu", "", dir);
    INFO(r.err);
    CHECK(r.rc == 0);
}

TEST_CASE("cli contract: a non-finite result is never written with exit 0 (compose, rotate, sample cubicspline)",
          "[cli][gpu]") {
    const std::string dir = tempDir("msg_nonfinite_result");
    writeFile(dir, "h.csv", "0,0,0,1\n3e38,0,0,3e38\n");
    writeFile(dir, "q45.csv", "0,0,0.38268343,0.92387953\n");
    writeFile(dir, "p.csv", "1,2,3\n3e38,3e38,0\n");
    // Keys whose tangents cancel them at t = 0.5: the Hermite sum is zero, no rotation.
    writeFile(dir, "cz.csv", "0,0,0,0,0,0,0,0,1,0,0,0,0\n1,0,0,0,0,0,0,0,-1,0,0,0,0\n");
    writeFile(dir, "th.csv", "0.25\n0.5\n");
    for (const char* dev : {"", " --device cpu"}) {
        checkRejected(std::string("compose -a h.csv -b h.csv -o out.csv") + dev,
                      "h.csv:2: the product is not finite (inf, ", dir);
        checkRejected(std::string("rotate -q q45.csv -p p.csv -o out.csv") + dev,
                      "p.csv:2: the rotated point is not finite (", dir);
        checkRejected(std::string("sample --keys cz.csv --times th.csv --interp cubicspline -o out.csv") + dev,
                      "th.csv:2: the sampled quaternion is not finite (", dir);
    }
    auto r = runCli("sample --keys cz.csv --times th.csv --interp cubicspline", "", dir);
    CHECK(r.rc == 2);
    CHECK(r.out.empty());
    CHECK_THAT(r.err, Catch::Contains("its tangents cancel the keys"));
}

TEST_CASE("cli contract: a product below float32's normal range is refused like one beyond it (compose)",
          "[cli][gpu]") {
    const std::string dir = tempDir("msg_underflow_result");
    // |a| |b| = 2e-60 and 2e-40: zeros, and a subnormal with 5 digits left (it was written with exit 0)
    writeFile(dir, "t.csv", "0,0,0,1\n0,0,1e-30,1e-30\n0,0,1e-20,1e-20\n");
    writeFile(dir, "t3.csv", "0,0,0,1\n0,0,0.5,0.5\n0,0,1e-20,1e-20\n");
    writeFile(dir, "ok.csv", "0,0,0,1\n0,0,1e-18,1e-18\n");
    for (const char* dev : {"", " --device cpu"}) {
        checkRejected(std::string("compose -a t.csv -b t.csv -o out.csv") + dev,
                      "t.csv:2: the product is below float32's normal range (0, 0, 0, 0): |a| |b| underflows", dir);
        checkRejected(std::string("compose -a t3.csv -b t3.csv -o out.csv") + dev, "t3.csv:3: the product is below",
                      dir);
        auto r = runCli(std::string("compose -a ok.csv -b ok.csv") + dev, "", dir);  // 2e-36 keeps its digits
        INFO(r.err);
        CHECK(r.rc == 0);
        auto v = numbers(r.out);
        REQUIRE(v.size() == 8);
        CHECK(v[6] == Approx(2e-36).epsilon(1e-6));
    }
}

TEST_CASE("cli contract: slerp --pairs names a t beyond +-65536 by file, line and column, streamed or not",
          "[cli][gpu]") {
    const std::string dir = tempDir("msg_slerp_t");
    std::string rows;
    for (int i = 0; i < 4; ++i) rows += "0,0,0,1,0,0,1,0,0.5\n";
    writeFile(dir, "pc.csv", rows + "0,0,0,1,0,0,1,0,1e30\n");
    checkRejected("slerp --pairs pc.csv -o out.csv", "pc.csv:5:9: t = 1e+30 is outside [-65536, 65536]", dir);
    auto r = runCliEnv("QUATVK_CHUNK_ROWS=2", "slerp --pairs " + dir + "/pc.csv -o " + dir + "/out.csv");
    CHECK(r.rc == 2);
    CHECK_THAT(r.err, Catch::Contains("pc.csv:5:9: t = 1e+30 is outside"));
    CHECK_FALSE(fs::exists(dir + "/out.csv"));
}
