// The demo's BVH reader and `quatvk demo --bvh` on the CMU takes Debian's assimp-testmodels ships.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <vector>

#include "bvh.hpp"
#include "bvh_take.hpp"
#include "pipeline.hpp"
#include "qmath.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/slerp.hpp"
#include "support.hpp"

using namespace quatvk;
using namespace quatvk::demo;
namespace fs = std::filesystem;

namespace {

const char* kSmall =
    "HIERARCHY\n"
    "ROOT Hips\n"
    "{\n"
    "  OFFSET 0 0 0\n"
    "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    "  JOINT Spine\n"
    "  {\n"
    "    OFFSET 0 10 0\n"
    "    CHANNELS 3 Yrotation Xrotation Zrotation\n"
    "    End Site\n"
    "    {\n"
    "      OFFSET 0 5 0\n"
    "    }\n"
    "  }\n"
    "  JOINT Leg\n"
    "  {\n"
    "    OFFSET 3 -2 0\n"
    "    CHANNELS 1 Xrotation\n"
    "    End Site\n"
    "    {\n"
    "      OFFSET 0 -9 0\n"
    "    }\n"
    "  }\n"
    "}\n"
    "MOTION\n"
    "Frames: 2\n"
    "Frame Time: 0.01\n"
    "1 2 3 10 20 30 0 0 90 45\n"
    "1.5 2 3 0 0 0 5 -5 0 0\n";

std::string replaced(std::string s, const std::string& from, const std::string& to) {
    auto p = s.find(from);
    REQUIRE(p != std::string::npos);
    return s.replace(p, from.size(), to);
}

void rejects(const std::string& text, const std::string& message) {
    INFO(message);
    try {
        parseBvh(text, "t.bvh");
        FAIL("accepted");
    } catch (const InputError& e) {
        CHECK_THAT(e.what(), Catch::Contains(message));
    }
}

const char* kCmu = "/usr/share/assimp/models/BVH/01_01.bvh";
const char* kBoxing = "/usr/share/assimp/models/BVH/Boxing_Toes.bvh";

}  // namespace

TEST_CASE("bvh: hierarchy, offsets, channel orders, frames, frame time", "[demo][bvh]") {
    Bvh b = parseBvh(kSmall, "t.bvh");
    REQUIRE(b.joints.size() == 3);
    CHECK(b.joints[0].name == "Hips");
    CHECK(b.joints[1].name == "Spine");
    CHECK(b.joints[1].parent == 0);
    CHECK(b.joints[2].parent == 0);
    CHECK(b.joints[2].offset.x == 3);
    CHECK(b.joints[2].offset.y == -2);
    CHECK(b.joints[1].hasEnd);
    CHECK(b.joints[1].endOffset.y == 5);
    CHECK(b.joints[0].rotationOrder() == "ZXY");
    CHECK(b.joints[1].rotationOrder() == "YXZ");
    CHECK(b.joints[2].rotationOrder() == "XYZ");  // one channel: the others appended with angle 0
    CHECK(b.joints[1].firstChannel == 6);
    CHECK(b.joints[2].firstChannel == 9);
    CHECK(b.channels == 10);
    CHECK(b.frames == 2);
    CHECK(b.frameTime == 0.01);
    CHECK(b.at(0, 9) == 45);
    CHECK(b.at(1, 0) == 1.5);
    CHECK(b.at(1, 7) == -5);
    CHECK(b.extraFrames == 0);
    // one frame line more than declared (Boxing_Toes.bvh has that): ignored and counted
    Bvh e = parseBvh(std::string(kSmall) + "1 2 3 0 0 0 0 0 0 0\n", "t.bvh");
    CHECK(e.frames == 2);
    CHECK(e.extraFrames == 1);
}

TEST_CASE("bvh: bad input names the line", "[demo][bvh]") {
    std::string s = kSmall;
    rejects(s.substr(0, s.rfind("1.5")), "t.bvh:29: the motion is truncated: 1 of the 2 frames declared");
    rejects(replaced(s, "1.5 2 3 0 0 0 5 -5 0 0", "1.5 2 3 0 0 0 5 -5 0"),
            "t.bvh:29: frame 2 has 9 values, expected 10");
    rejects(replaced(s, "1.5 2 3", "1.5 x 3"), "t.bvh:29: frame 2: value 2 is not a number: 'x'");
    rejects(replaced(s, "CHANNELS 3 Yrotation Xrotation Zrotation", "CHANNELS 3 Yrotation Wrotation Zrotation"),
            "t.bvh:9: unknown channel 'Wrotation'");
    rejects(replaced(s, "OFFSET 3 -2 0", "OFFSET 3 -2"), "t.bvh:18: expected a number (OFFSET z), found 'CHANNELS'");
    rejects(replaced(s, "Frame Time: 0.01", "Frame Time: 0"), "t.bvh:27: Frame Time: must be positive");
    rejects(replaced(s, "Frames: 2", "Frames: two"), "t.bvh:26: expected a number (frame count)");
    rejects(replaced(s, "HIERARCHY", "HIERARCH"), "t.bvh:1: expected 'HIERARCHY'");
    rejects(replaced(s, "  JOINT Leg", "  BONE Leg"), "t.bvh:15: expected JOINT, End Site or '}', found 'BONE'");
    rejects(s.substr(0, s.find("MOTION")), "unexpected end of file");
    CHECK_THROWS_AS(readBvh("/no/such/file.bvh"), InputError);
}

TEST_CASE("bvh take: forward kinematics on the GPU matches a direct double evaluation", "[demo][bvh][gpu]") {
    Bvh b = parseBvh(kSmall, "t.bvh");
    BvhTakeOptions o;
    o.noise = 0;
    o.metresPerUnit = 0.1;
    Take t = takeFromBvh(quatvk_test::gpu(), b, o);
    REQUIRE(t.prepRows.size() == 1);
    CHECK(t.prepRows[0].ok);
    CHECK(t.prepRows[0].maxErrVsCpu < 1e-6);
    REQUIRE(t.segments() == 3);
    REQUIRE(t.frames == 2);
    CHECK(t.rate == Approx(100));
    // frame 0 by hand: root at up * (1, 2, 3) * 0.1, rotation up * ZXY(10, 20, 30 deg); Spine = root * YXZ(0, 0, 90)
    const double d = M_PI / 180;
    Quatd up = qaxis(1, 0, 0, M_PI / 2);
    Quatd root = qmul(up, qmul(qmul(qaxis(0, 0, 1, 10 * d), qaxis(1, 0, 0, 20 * d)), qaxis(0, 1, 0, 30 * d)));
    CHECK(qangle(t.trueQ[t.group(0, 0, 0)], root) < 1e-6);
    Vec3d rp = qrot(up, {0.1, 0.2, 0.3});
    CHECK(vnorm(vsub(t.trueT[t.group(0, 0, 0)], rp)) < 1e-9);
    Quatd spine = qmul(root, qaxis(0, 0, 1, 90 * d));
    CHECK(qangle(t.trueQ[t.group(0, 0, 1)], spine) < 1e-6);
    Vec3d sp = vadd(rp, qrot(root, {0, 1.0, 0}));              // offset 10 units = 1 m
    CHECK(vnorm(vsub(t.trueT[t.group(0, 0, 1)], sp)) < 1e-7);  // the angles go through float32 (as the GPU gets them)
    Quatd leg = qmul(root, qaxis(1, 0, 0, 45 * d));
    CHECK(qangle(t.trueQ[t.group(0, 0, 2)], leg) < 1e-6);
    // the truth between frames is the SLERP of the frames
    std::vector<Quatd> mid(3);
    t.truthAt(0, 0.005, mid.data());
    CHECK(qangle(mid[1], cpu::slerpOne(t.trueQ[t.group(0, 0, 1)], t.trueQ[t.group(0, 1, 1)], 0.5)) < 1e-12);
    // and the whole pipeline on it (no noise) recovers it
    PipelineResult r = runPipeline(quatvk_test::gpu(), t);
    CHECK(r.ok);
    CHECK(r.rows.front().name == "0 BVH -> poses");
}

TEST_CASE("demo cli: --bvh on the CMU takes of assimp-testmodels (01_01, Boxing_Toes)", "[cli][gpu][demo][bvh]") {
    if (!fs::exists(kCmu) || !fs::exists(kBoxing)) {
        std::fprintf(stderr, "SKIPPED: %s / %s missing (Debian package assimp-testmodels)\n", kCmu, kBoxing);
        std::exit(77);
    }
    std::string dir = quatvk_test::tempDir("demo-bvh");
    struct Want {
        const char* path;
        std::size_t frames, joints;
        double rate;
    };
    for (const Want& w : {Want{kCmu, 2752, 31, 120}, Want{kBoxing, 3069, 21, 100}}) {
        const bool skin = w.path == kBoxing;  // stage 5 on one of them (it adds about a second)
        const std::string cmd = std::string("demo --bvh ") + w.path + (skin ? "" : " --no-skin") + " --out rep";
        auto r = quatvk_test::runCli(cmd, "", dir);
        INFO(w.path << "\n" << r.out << r.err);
        REQUIRE(r.rc == 0);
        CHECK(r.out.find("\n0 BVH -> poses") != std::string::npos);
        CHECK(r.out.find("all stages ok") != std::string::npos);
        auto j = nlohmann::json::parse(quatvk_test::readFile(dir + "/rep/summary.json"));
        CHECK(j["take"]["frames"] == w.frames);
        CHECK(j["take"]["segments"] == w.joints);
        CHECK(j["take"]["rate_hz"].get<double>() == Approx(w.rate).epsilon(1e-4));
        CHECK(j["stages"].size() == (skin ? 10u : 8u));
        for (const auto& s : j["stages"]) CHECK(s["verdict"] == "ok");
        CHECK(fs::exists(dir + "/rep/report.html"));
    }
    // bad BVH input: exit 2 naming the line, nothing written
    std::string bad = std::string(kSmall);
    bad = bad.substr(0, bad.rfind("1.5"));
    quatvk_test::writeFile(dir, "bad.bvh", bad);
    fs::remove_all(dir + "/rep");
    auto r = quatvk_test::runCli("demo --bvh bad.bvh --out rep", "", dir);
    CHECK(r.rc == 2);
    CHECK_THAT(r.err, Catch::Contains("bad.bvh:29: the motion is truncated"));
    CHECK_FALSE(fs::exists(dir + "/rep"));
    auto s = quatvk_test::runCli(std::string("demo --bvh ") + kCmu + " --segments 3 --out rep", "", dir);
    CHECK(s.rc == 2);
    CHECK_THAT(s.err, Catch::Contains("--segments applies to the built-in skeleton"));
}

TEST_CASE("bvh: joint names must be UTF-8 text without control characters (file, line, column)", "[demo][bvh]") {
    const std::string s = kSmall;
    rejects(replaced(s, "JOINT Spine", "JOINT Sp\x01ne"), "t.bvh:6:11: joint name 'Sp\\x01ne' has byte 0x01");
    rejects(replaced(s, "JOINT Spine", std::string("JOINT Sp\0ne", 11)),
            "t.bvh:6:11: joint name 'Sp\\x00ne' has byte 0x00");
    rejects(replaced(s, "ROOT Hips",
                     "ROOT H\xfc"
                     "fte"),
            "t.bvh:2:7: joint name 'H\\xFCfte' has byte 0xFC");  // Latin-1
    rejects(replaced(s, "JOINT Leg", "JOINT L\x7f"), "t.bvh:15:10: joint name 'L\\x7F' has byte 0x7F");
    rejects(replaced(s, "JOINT Leg", "JOINT L\xc2\x85g"), "has byte 0xC2");      // C1 control (NEL)
    rejects(replaced(s, "JOINT Leg", "JOINT L\xed\xa0\x80g"), "has byte 0xED");  // a surrogate
    rejects(replaced(s, "JOINT Leg", "JOINT L\xc0\xafg"), "has byte 0xC0");      // overlong '/'
    rejects(replaced(s, "JOINT Leg", "JOINT L\xef\xbf\xbeg"), "has byte 0xEF");  // U+FFFE
    rejects(replaced(s, "JOINT Leg", "JOINT Leg\xe2\x82"), "has byte 0xE2");     // cut short
    // UTF-8 names (any script, tabs and spaces inside) stay as they are
    Bvh b = parseBvh(replaced(replaced(s, "ROOT Hips",
                                       "ROOT H\xc3\xbc"
                                       "fte"),
                              "JOINT Leg", "JOINT \xe8\x84\x9a\tleft \xf0\x9f\xa6\xb5"),
                     "t.bvh");
    CHECK(b.joints[0].name ==
          "H\xc3\xbc"
          "fte");
    CHECK(b.joints[2].name == "\xe8\x84\x9a\tleft \xf0\x9f\xa6\xb5");
}

TEST_CASE("demo cli: what a BVH header claims is bounded before anything is allocated", "[cli][demo][bvh]") {
    // Exit 2 at once: the old reader reserved the 10^8 frames of 600 channels that a 5 KB file
    // declared (480 GB: "out of memory", exit 3), the old pipeline built a 240 Hz grid over the
    // 2e9 s that 3 frames of Frame Time: 1e9 span (unbounded, gigabytes; the address-space limit
    // below keeps such a run from taking the machine's memory; not under the sanitizers, whose
    // shadow memory needs the address space).
    std::string dir = quatvk_test::tempDir("demo-bvh-bounds");
    const std::string s = kSmall;
    std::string wide =
        "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
        "Yrotation\n";
    for (int j = 1; j < 100; ++j)
        wide += "  JOINT J" + std::to_string(j) +
                "\n  {\n    OFFSET 0 1 0\n"
                "    CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n  }\n";
    wide += "}\nMOTION\nFrames: 100000000\nFrame Time: 0.01\n";
    for (int c = 0; c < 600; ++c) wide += c ? " 0" : "0";
    quatvk_test::writeFile(dir, "frames.bvh", wide + "\n");
    quatvk_test::writeFile(dir, "long.bvh",
                           replaced(replaced(s, "Frames: 2", "Frames: 3"), "Frame Time: 0.01", "Frame Time: 1e9") +
                               "1 2 3 0 0 0 0 0 0 0\n");
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
    const std::string env = "cd '" + dir + "' && timeout 60";
#else
    const std::string env = "cd '" + dir + "' && ulimit -v 2000000 && timeout 60";
#endif
    auto r = quatvk_test::runCliEnv(env, "demo --bvh frames.bvh --out rep");
    INFO(r.out << r.err);
    CHECK(r.rc == 2);
    CHECK_THAT(r.err, Catch::Contains("frames.bvh:506: the motion is truncated: 1 of the 100000000 frames declared"));
    r = quatvk_test::runCliEnv(env, "demo --bvh long.bvh --out rep");
    INFO(r.out << r.err);
    CHECK(r.rc == 2);
    CHECK_THAT(r.err, Catch::Contains(
                          "long.bvh:27: 3 frames of Frame Time: 1e+09 s make a take of 2e+09 s; resampled at 240 Hz "
                          "its 3 tracks (performers x joints) would need 1.44e+12 points, at most 2e+07"));
    r = quatvk_test::runCliEnv(env, "demo --bvh long.bvh --performers 4000 --out rep");
    CHECK(r.rc == 2);
    CHECK_THAT(r.err, Catch::Contains("at most 2e+07"));
    CHECK_FALSE(fs::exists(dir + "/rep"));
    CHECK(gridQueries(3, 2e9) > kMaxGridQueries);
    CHECK(gridQueries(3, 1) == 3 * 241);
}

TEST_CASE("demo cli: joint names and file names cannot break the report's XML or JSON", "[cli][demo][bvh]") {
    std::string dir = quatvk_test::tempDir("demo-bvh-names");
    const std::string s = kSmall;
    // a control character in a joint name: exit 2 naming file, line and column, nothing written
    quatvk_test::writeFile(dir, "ctl.bvh", replaced(s, "JOINT Spine", "JOINT Sp\x01ne"));
    quatvk_test::writeFile(dir, "latin1.bvh",
                           replaced(s, "ROOT Hips",
                                    "ROOT H\xfc"
                                    "fte"));
    for (const char* f : {"ctl.bvh", "latin1.bvh"}) {
        auto r = quatvk_test::runCli(std::string("demo --bvh ") + f + " --out rep", "", dir);
        INFO(r.err);
        CHECK(r.rc == 2);
        CHECK_THAT(r.err, Catch::Contains(std::string(f) + ":"));
        CHECK_THAT(r.err, Catch::Contains("is not UTF-8 text without control characters"));
        CHECK_FALSE(fs::exists(dir + "/rep"));
    }
}

TEST_CASE("demo cli: UTF-8 joint names and a Latin-1 file name give a well-formed report, --out DIR/ is DIR",
          "[cli][gpu][demo][bvh]") {
    (void)quatvk_test::gpu();
    std::string dir = quatvk_test::tempDir("demo-bvh-utf8");
    const std::string s = kSmall;
    // H<u-umlaut>fte & <Spine>: UTF-8 and markup; the file's name is Latin-1 (not UTF-8), with a '<'
    quatvk_test::writeFile(dir, "caf\xe9<1>.bvh",
                           replaced(replaced(s, "ROOT Hips",
                                             "ROOT H\xc3\xbc"
                                             "fte & co"),
                                    "JOINT Leg", "JOINT <Leg> \"l\""));
    auto r = quatvk_test::runCli("demo --bvh 'caf\xe9<1>.bvh' --out rep/", "", dir);
    INFO(r.out << r.err);
    REQUIRE(r.rc == 0);
    CHECK(fs::exists(dir + "/rep/report.html"));
    auto j = nlohmann::json::parse(quatvk_test::readFile(dir + "/rep/summary.json"));
    CHECK(j["take"]["source"] == "caf\xef\xbf\xbd<1>.bvh");  // the byte that is not UTF-8 as U+FFFD
    const std::string html = quatvk_test::readFile(dir + "/rep/report.html");
    CHECK_THAT(html, Catch::Contains("caf\xef\xbf\xbd&lt;1&gt;.bvh"));
    if (std::system("command -v xmllint >/dev/null 2>&1") == 0) {
        CHECK(std::system(("xmllint --noout '" + dir + "/rep/report.html'").c_str()) == 0);
        CHECK(std::system(("xmllint --noout '" + dir + "/rep'/*.svg").c_str()) == 0);
    } else {
        WARN("xmllint not installed (Debian libxml2-utils): XML well-formedness not checked");
    }
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    CHECK(names == std::vector<std::string>{".stderr", ".stdin", ".stdout", "caf\xe9<1>.bvh", "rep"});
}
