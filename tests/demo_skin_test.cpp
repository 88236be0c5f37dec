// The demo's skinning stage (host/demo/skin_stage.*, plot_skin.*): the capsule mesh and its
// weights, the ring on a twisted joint against the theory (CPU reference), the stage on a small
// take (GPU), its plot, and --no-skin.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>

#include "pipeline.hpp"
#include "qmath.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/skin.hpp"
#include "report.hpp"
#include "skin_stage.hpp"
#include "support.hpp"
#include "take.hpp"

using namespace quatvk;
using namespace quatvk::demo;

namespace {

constexpr double kPi = std::numbers::pi;

double segmentDistance(const Vec3d& p, const Vec3d& a, const Vec3d& b) {
    const double l2 = vdot(b, b);
    const double t = l2 > 0 ? std::clamp(vdot(vsub(p, a), b) / l2, 0.0, 1.0) : 0.0;
    return vnorm(vsub(p, vadd(a, vscale(b, t))));
}

/// The rest pose with segment c and everything below it turned by `angle` about c's bone through its joint.
std::vector<double> twistPose(const SkinMesh& m, const Skeleton& sk, std::size_t c, double angle) {
    const Vec3d a = vscale(sk.bone[c], 1 / vnorm(sk.bone[c])), j = m.restJoint[c];
    const Quatd q = qaxis(a.x, a.y, a.z, angle);
    const Vec3d t = vsub(j, qrot(q, j));
    std::vector<std::uint8_t> below(sk.size(), 0);
    below[c] = 1;
    for (std::size_t s = 0; s < sk.size(); ++s)
        if (sk.parent[s] >= 0 && below[std::size_t(sk.parent[s])]) below[s] = 1;
    std::vector<double> out;
    for (std::size_t s = 0; s < sk.size(); ++s) {
        if (below[s]) out.insert(out.end(), {q.x, q.y, q.z, q.w, t.x, t.y, t.z});
        else out.insert(out.end(), {0, 0, 0, 1, 0, 0, 0});
    }
    return out;
}

std::vector<Vec3> skinCpu(const SkinMesh& m, SkinMethod method, const std::vector<double>& pose) {
    std::vector<Vec3d> v(m.vertices.size()), o(m.vertices.size());
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = toVd(m.vertices[i]);
    const std::vector<double> w(m.boneWeight.begin(), m.boneWeight.end());
    cpu::skin<double>(method, SkinRigT<double>{v, m.boneIndex, w, m.influences, m.bones}, pose, o);
    std::vector<Vec3> f(o.size());
    for (std::size_t i = 0; i < o.size(); ++i) f[i] = toVf(o[i]);
    return f;
}

}  // namespace

TEST_CASE("demo skin: a closed capsule per segment, weights by distance to the segment and its neighbours", "[demo]") {
    const Skeleton sk = builtinSkeleton();
    const SkinMesh m = buildSkinMesh(sk);
    const std::size_t V = m.vertices.size(), K = m.influences;
    CHECK(V >= 1000);
    CHECK(V <= 5000);
    REQUIRE(K == 4);
    REQUIRE(m.bones == sk.size());
    REQUIRE(m.segmentTriangles.size() == sk.size() + 1);
    std::size_t single = 0;
    for (std::size_t i = 0; i < V; ++i) {
        double sum = 0;
        for (std::size_t k = 0; k < K; ++k) {
            const float w = m.boneWeight[i * K + k];
            CHECK(m.boneIndex[i * K + k] < sk.size());
            CHECK(w >= 0);
            if (k > 0) CHECK(w <= m.boneWeight[i * K + k - 1]);  // the largest first (DQS's reference)
            sum += w;
        }
        CHECK(std::fabs(sum - 1) <= 1e-6);
        single += m.boneWeight[i * K] == 1.0f;
    }
    CHECK(single > V / 10);  // away from the joints a vertex follows its own segment alone
    for (std::size_t s = 0; s < sk.size(); ++s) {
        INFO(sk.names[s]);
        const double r = m.radius[s], L = vnorm(sk.bone[s]);
        const double v = meshVolume(m, m.segmentTriangles[s], m.segmentTriangles[s + 1], m.vertices.data());
        const double capsule = kPi * r * r * L + 4.0 / 3 * kPi * r * r * r;
        CHECK(v > 0.8 * capsule);  // outward triangles, polygons inscribed in the capsule
        CHECK(v < capsule);
        for (std::uint32_t t = m.segmentTriangles[s]; t < m.segmentTriangles[s + 1]; ++t)
            for (std::uint32_t i : m.triangles[t]) {
                REQUIRE(i < V);
                CHECK(std::fabs(segmentDistance(toVd(m.vertices[i]), m.restJoint[s], sk.bone[s]) - r) <= 1e-6);
            }
    }
    // the joints whose ring shows a twist exactly: collinear bones, a parent with one child
    std::vector<std::string> names;
    for (int c : candyJoints(m, sk)) names.push_back(sk.names[std::size_t(c)]);
    std::string all;
    for (const auto& n : names) all += n + " ";
    INFO("candy joints: " << all);
    for (const char* n : {"head", "left_forearm", "right_forearm", "left_hand", "left_shank"})
        CHECK(std::count(names.begin(), names.end(), n) == 1);
    // not: a parent with several children, bones at an angle, a ring the clavicles reach (chest)
    for (const char* n : {"abdomen", "neck", "chest", "left_upper_arm", "left_foot", "left_toes", "pelvis"})
        CHECK(std::count(names.begin(), names.end(), n) == 0);
}

TEST_CASE("demo skin: a twisted joint's ring under LBS shrinks as cos(twist / 2), under DQS it keeps its radius",
          "[demo]") {
    const Skeleton sk = builtinSkeleton();
    const SkinMesh m = buildSkinMesh(sk);
    const std::size_t c = std::size_t(sk.find("left_hand")), M = m.ringSize;
    const std::uint32_t r0 = m.jointRing[c];
    const double rest = ringRadius(m.vertices.data() + r0, M);
    CHECK(std::fabs(rest - m.radius[c]) < 0.02 * m.radius[c]);  // the polygon's mean distance
    const double vol0 = meshVolume(m, m.segmentTriangles[c], m.segmentTriangles[c + 1], m.vertices.data());
    for (double deg : {0.0, 45.0, 90.0, 150.0, 180.0}) {
        INFO(deg << " deg");
        const double a = deg * kPi / 180;
        const auto pose = twistPose(m, sk, c, a);
        const auto lbs = skinCpu(m, SkinMethod::linear, pose), dqs = skinCpu(m, SkinMethod::dualQuaternion, pose);
        const double rl = ringRadius(lbs.data() + r0, M) / rest, rd = ringRadius(dqs.data() + r0, M) / rest;
        const double eps = ringAllowance(2.0, rest);
        CHECK(std::fabs(rl - std::cos(a / 2)) <= eps);
        CHECK(std::fabs(rl - lbsLow(0.5, a)) <= eps);
        CHECK(std::fabs(rd - 1) <= eps);
        // the allowance tells the two apart: LBS's ring would fail DQS's check from a modest twist on
        if (deg >= 45) CHECK(std::fabs(rl - 1) > 10 * eps);
        const double vl = meshVolume(m, m.segmentTriangles[c], m.segmentTriangles[c + 1], lbs.data()) / vol0;
        const double vd = meshVolume(m, m.segmentTriangles[c], m.segmentTriangles[c + 1], dqs.data()) / vol0;
        // (the mesh's twisted rings lose some volume under DQS too: chords between rings turned apart)
        CHECK(vd > 0.9);
        if (deg >= 90) CHECK(vl < vd - 0.03);
    }
}

TEST_CASE("demo skin: stage 5 on a small take, the plot, and without it", "[demo][gpu]") {
    TakeOptions o;
    o.performers = 2, o.seconds = 0.25, o.seed = 3;
    const Take t = generateTake(o);
    PipelineResult r = runPipeline(quatvk_test::gpu(), t);
    REQUIRE(r.rows.size() == 10);  // stage 1's two rows (plain, robust) first
    const StageRow &l = r.rows[7], &d = r.rows[8];
    CHECK(l.name == "5 skin LBS");
    CHECK(d.name == "5 skin DQS");
    CHECK(r.rows[9].name == "6 validation");
    const SkinResult& k = r.skin;
    REQUIRE(k.ran);
    for (const StageRow* row : {&l, &d}) {
        INFO(row->name << ": " << row->note);
        CHECK(row->ok);
        CHECK(row->worstCpuRatio <= 1);
        CHECK(row->worstCpuRatio > 0);
        CHECK(row->tolVsCpu == kSkinRelTol);
        CHECK(row->items == k.characters * k.vertices);
    }
    CHECK(r.ok);
    // 31 frames at 120 Hz, at most 30 a second: every 4th, both performers; and the sweep
    CHECK(k.frameStride1 == 4);
    CHECK(k.framesSkinned1 == 8);
    CHECK(k.framesSkinned == 8);
    CHECK(k.characters == 8 + 8 + 37);
    REQUIRE(k.joint >= 0);
    CHECK(k.ringFailures == 0);
    CHECK(k.time.size() == 8);
    CHECK(k.allTwist.size() == 16);
    REQUIRE(k.sweepLbs.size() == 37);
    CHECK(std::fabs(k.sweepLbs[18] - std::cos(kPi / 4)) < 1e-3);  // 90 deg
    CHECK(k.sweepLbs.back() < 1e-3);                              // 180 deg: the candy wrapper
    for (double x : k.sweepDqs) CHECK(std::fabs(x - 1) < 1e-3);
    for (std::size_t i = 0; i < k.time.size(); ++i) {
        CHECK(k.lbsRing[i] >= k.lbsLow[i] - 1e-3);
        CHECK(k.lbsRing[i] <= 1 + 1e-3);
        CHECK(std::fabs(k.dqsRing[i] - 1) < 1e-3);
    }
    // the report carries the plot, inline and as its own file
    RunInfo info;
    info.device = "test";
    const auto files = buildReport(t, r, info);
    auto f = std::find_if(files.begin(), files.end(), [](const ReportFile& x) { return x.name == "f_skinning.svg"; });
    REQUIRE(f != files.end());
    CHECK(f->contents.find("<polyline") != std::string::npos);
    CHECK(files.back().contents.find("the candy wrapper") != std::string::npos);
    // without the stage: its rows and the plot are gone, the summary is the last row still
    PipelineOptions no;
    no.skin.enabled = false;
    o.performers = 1, o.segments = 3;
    const Take t3 = generateTake(o);
    PipelineResult n = runPipeline(quatvk_test::gpu(), t3, no);
    CHECK_FALSE(n.skin.ran);
    REQUIRE(n.rows.size() == 8);
    CHECK(n.rows.back().name == "6 validation");
    const auto nf = buildReport(t3, n, info);
    CHECK(std::none_of(nf.begin(), nf.end(), [](const ReportFile& x) { return x.name == "f_skinning.svg"; }));
}

TEST_CASE("demo cli: --no-skin leaves out stage 5", "[cli][demo]") {
    const std::string dir = quatvk_test::tempDir("demo-noskin");
    auto r = quatvk_test::runCli("demo --seconds 0.2 --performers 1 --segments 5 --no-skin --out rep", "", dir);
    if (r.rc == 3 && !std::getenv("QUATVK_REQUIRE_DEVICE")) {
        std::fprintf(stderr, "SKIPPED: no Vulkan device\n%s", r.err.c_str());
        std::exit(77);
    }
    INFO(r.out << r.err);
    REQUIRE(r.rc == 0);
    CHECK(r.out.find("\n5 skin") == std::string::npos);
    CHECK(r.out.find("\n6 validation") != std::string::npos);
    CHECK_FALSE(std::filesystem::exists(dir + "/rep/f_skinning.svg"));
    CHECK(std::filesystem::exists(dir + "/rep/e_throughput.svg"));  // (with it: demo_cli_test.cpp)
}
