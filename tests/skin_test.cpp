// Skinning (quatvk/skin.hpp): closed forms (one bone, equal bones, identity bones) on both paths,
// the GPU against the double CPU reference for linear-blend and dual-quaternion skinning (K = 1,
// 4, 8; C = 1, 3; V = 0, 1, 63, 65, 1000; chunked, staged and copied contexts), the sign handling
// of dual quaternions (q and -q, antipodal influences, a dot product of exactly 0), the
// candy-wrapper effect of a twisted cylinder, bad input naming the row, the fast kernel's flag of a
// zero real part (whole groups and tails, every context) and the plain variant.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "quatvk/errors.hpp"
#include "quatvk/skin.hpp"
#include "support.hpp"
#include "vk/vk.hpp"

using namespace quatvk;

namespace {

struct Rig {
    std::vector<Vec3> v;
    std::vector<std::uint32_t> idx;
    std::vector<float> w;
    std::size_t k = 1, b = 1;
    SkinRig rig() const { return {v, idx, w, k, b}; }
};

/// V random vertices in [-1, 1]^3 with K random influences over B bones, positive weights that
/// sum to 1 (normalised in double, rounded to float).
Rig randomRig(std::size_t nv, std::size_t k, std::size_t b, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1), pos(0.05, 1);
    std::uniform_int_distribution<std::uint32_t> bone(0, std::uint32_t(b - 1));
    Rig r;
    r.k = k;
    r.b = b;
    for (std::size_t i = 0; i < nv; ++i) {
        r.v.push_back({float(u(rng)), float(u(rng)), float(u(rng))});
        std::vector<double> w(k);
        double s = 0;
        for (auto& x : w) s += (x = pos(rng));
        for (std::size_t j = 0; j < k; ++j) {
            r.idx.push_back(bone(rng));
            r.w.push_back(float(w[j] / s));
        }
    }
    return r;
}

/// C x B random poses: random unit quaternions (scaled by 0.5 to 2: any norm is normalised) and
/// translations in [-1, 1]^3.
std::vector<float> randomPoses(std::size_t count, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1), s(0.5, 2);
    const auto q = quatvk_test::randomQuatsd(count, seed + 1000);
    std::vector<float> t;
    for (std::size_t i = 0; i < count; ++i) {
        const double k = s(rng);
        t.insert(t.end(), {float(q[i].x * k), float(q[i].y * k), float(q[i].z * k), float(q[i].w * k), float(u(rng)),
                           float(u(rng)), float(u(rng))});
    }
    return t;
}

std::vector<Vec3> runGpu(Context& ctx, SkinMethod m, const Rig& r, const std::vector<float>& t) {
    std::vector<Vec3> out(t.size() / (7 * r.b) * r.v.size());
    gpu::skin(ctx, m, r.rig(), t, out);
    return out;
}
std::vector<Vec3> runCpu(SkinMethod m, const Rig& r, const std::vector<float>& t) {
    std::vector<Vec3> out(t.size() / (7 * r.b) * r.v.size());
    cpu::skin<float>(m, r.rig(), t, out);
    return out;
}
/// The double reference of the float inputs.
std::vector<Vec3d> runRef(SkinMethod m, const Rig& r, const std::vector<float>& t) {
    std::vector<Vec3d> v;
    for (const Vec3& p : r.v) v.push_back({p.x, p.y, p.z});
    const std::vector<double> w(r.w.begin(), r.w.end()), td(t.begin(), t.end());
    std::vector<Vec3d> out(t.size() / (7 * r.b) * r.v.size());
    cpu::skin<double>(m, SkinRigT<double>{v, r.idx, w, r.k, r.b}, td, out);
    return out;
}

double relErr(const Vec3& a, const Vec3d& b) {
    const double n = std::sqrt(b.x * b.x + b.y * b.y + b.z * b.z);
    return std::max({std::fabs(a.x - b.x), std::fabs(a.y - b.y), std::fabs(a.z - b.z)}) / std::max(1.0, n);
}
double maxRelErr(const std::vector<Vec3>& a, const std::vector<Vec3d>& b) {
    REQUIRE(a.size() == b.size());
    double e = 0;
    for (std::size_t i = 0; i < a.size(); ++i) e = std::max(e, relErr(a[i], b[i]));
    return e;
}

/// The pose's own apply, written here: R v + t with R from the normalised quaternion (q v q*).
Vec3d applyPose(const float* p, const Vec3& v) {
    const double n = std::sqrt(double(p[0]) * p[0] + double(p[1]) * p[1] + double(p[2]) * p[2] + double(p[3]) * p[3]);
    const double x = p[0] / n, y = p[1] / n, z = p[2] / n, w = p[3] / n;
    const double m[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)},
                            {2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)},
                            {2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)}};
    const double a[3] = {v.x, v.y, v.z};
    double o[3];
    for (int r = 0; r < 3; ++r) o[r] = m[r][0] * a[0] + m[r][1] * a[1] + m[r][2] * a[2] + p[4 + r];
    return {o[0], o[1], o[2]};
}

const SkinMethod kMethods[] = {SkinMethod::linear, SkinMethod::dualQuaternion};
const char* name(SkinMethod m) { return m == SkinMethod::linear ? "lbs" : "dqs"; }

}  // namespace

TEST_CASE("skin: closed forms: one bone, equal bones and identity bones (GPU and CPU)", "[gpu][skin]") {
    Context& ctx = quatvk_test::gpu();
    const std::vector<float> poses = randomPoses(5, 1);
    for (SkinMethod m : kMethods) {
        INFO(name(m));
        // one bone with weight 1: bone 3's apply
        Rig one = randomRig(130, 1, 5, 2);
        std::fill(one.idx.begin(), one.idx.end(), 3u);
        std::fill(one.w.begin(), one.w.end(), 1.0f);
        // four influences, all bone 2, weights 0.25 (and 0.1, 0.2, 0.3, 0.4): bone 2's apply
        Rig four = randomRig(130, 4, 5, 3);
        std::fill(four.idx.begin(), four.idx.end(), 2u);
        for (std::size_t i = 0; i < four.w.size(); ++i) four.w[i] = i % 8 < 4 ? 0.25f : 0.1f * float(i % 4 + 1);
        for (const auto& [rig, bone] : {std::pair{&one, 3}, std::pair{&four, 2}}) {
            const auto g = runGpu(ctx, m, *rig, poses), c = runCpu(m, *rig, poses);
            double eg = 0, ec = 0;
            for (std::size_t i = 0; i < rig->v.size(); ++i) {
                const Vec3d want = applyPose(poses.data() + 7 * bone, rig->v[i]);
                eg = std::max(eg, relErr(g[i], want));
                ec = std::max(ec, relErr(c[i], want));
            }
            CHECK(eg <= kSkinRelTol);
            CHECK(ec <= 1e-7);  // the double reference, rounded to float
        }
        // identity bones (any translation 0, quaternion (0, 0, 0, 2)): the vertices
        Rig r = randomRig(200, 4, 3, 4);
        std::fill(r.w.begin(), r.w.end(), 0.25f);  // weights that sum to 1 exactly: the vertices come back as they are
        const std::vector<float> id = {0, 0, 0, 2, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0};
        const auto g = runGpu(ctx, m, r, id), c = runCpu(m, r, id);
        double eg = 0, ec = 0;
        for (std::size_t i = 0; i < r.v.size(); ++i) {
            const Vec3d want{r.v[i].x, r.v[i].y, r.v[i].z};
            eg = std::max(eg, relErr(g[i], want));
            ec = std::max(ec, relErr(c[i], want));
        }
        CHECK(eg <= kSkinRelTol);
        CHECK(ec <= 1e-7);
    }
}

TEST_CASE("skin gpu: against the double reference, K = 1, 4, 8, C = 1, 3, V = 0, 1, 63, 65, 1000", "[gpu][skin]") {
    Context& ctx = quatvk_test::gpu();
    double worst[2] = {0, 0};
    for (SkinMethod m : kMethods)
        for (std::size_t k : {1, 4, 8})
            for (std::size_t c : {1, 3})
                for (std::size_t nv : {0, 1, 63, 65, 1000}) {
                    INFO(name(m) << " K = " << k << " C = " << c << " V = " << nv);
                    const std::size_t b = 17;
                    const Rig r = randomRig(nv, k, b, unsigned(100 + k * 10 + c + nv));
                    const std::vector<float> t = randomPoses(c * b, unsigned(7 + k + c + nv));
                    const auto g = runGpu(ctx, m, r, t);
                    const auto ref = runRef(m, r, t);
                    REQUIRE(g.size() == c * nv);
                    const double e = maxRelErr(g, ref);
                    CHECK(e <= kSkinRelTol);
                    CHECK(maxRelErr(runCpu(m, r, t), ref) <= 1e-7);
                    worst[m == SkinMethod::dualQuaternion] = std::max(worst[m == SkinMethod::dualQuaternion], e);
                }
    WARN("skin: largest GPU error / max(1, |p|): lbs " << worst[0] << ", dqs " << worst[1] << " (bound " << kSkinRelTol
                                                       << ")");
}

TEST_CASE("skin gpu: chunked, staged and copied inputs give the same as the default context", "[gpu][skin]") {
    const Rig r = randomRig(3001, 4, 9, 31);
    const std::vector<float> t = randomPoses(3 * 9, 32);
    for (SkinMethod m : kMethods) {
        const auto want = runGpu(quatvk_test::gpu(), m, r, t);
        for (const auto& named : quatvk_test::contextMatrix()) {
            INFO(name(m) << " " << named.name);
            Context ctx = quatvk_test::makeContext(named.options);
            const auto got = runGpu(ctx, m, r, t);
            bool same = true;
            for (std::size_t i = 0; i < want.size(); ++i)
                same = same && got[i].x == want[i].x && got[i].y == want[i].y && got[i].z == want[i].z;
            CHECK(same);
        }
    }
}

TEST_CASE("skin gpu: 130 characters (more than one group of characters a batch), against the reference",
          "[gpu][skin]") {
    const Rig r = randomRig(70, 3, 5, 33);
    const std::vector<float> t = randomPoses(130 * 5, 34);
    for (SkinMethod m : kMethods) {
        INFO(name(m));
        const auto g = runGpu(quatvk_test::gpu(), m, r, t);
        CHECK(maxRelErr(g, runRef(m, r, t)) <= kSkinRelTol);
        Context small = quatvk_test::makeContext(quatvk_test::contextOptions("small"));
        const auto s = runGpu(small, m, r, t);
        bool same = true;
        for (std::size_t i = 0; i < g.size(); ++i)
            same = same && s[i].x == g[i].x && s[i].y == g[i].y && s[i].z == g[i].z;
        CHECK(same);
    }
}

TEST_CASE("skin dqs: q and -q, antipodal influences and a dot product of exactly 0 (GPU and CPU)", "[gpu][skin]") {
    Context& ctx = quatvk_test::gpu();
    const Rig r = randomRig(300, 4, 6, 41);
    std::vector<float> t = randomPoses(6, 42);
    std::vector<float> neg = t;
    for (int b : {0, 3, 4})
        for (int j = 0; j < 4; ++j) neg[7 * b + j] = -neg[7 * b + j];
    const auto ref = runRef(SkinMethod::dualQuaternion, r, t);
    CHECK(maxRelErr(runGpu(ctx, SkinMethod::dualQuaternion, r, neg), ref) <= kSkinRelTol);
    CHECK(maxRelErr(runCpu(SkinMethod::dualQuaternion, r, neg), ref) <= 1e-7);

    // bone 1 = -bone 0 (the same transform): half and half is that transform
    Rig a = randomRig(70, 2, 2, 43);
    for (std::size_t i = 0; i < a.v.size(); ++i) {
        a.idx[2 * i] = std::uint32_t(i % 2), a.idx[2 * i + 1] = std::uint32_t(1 - i % 2);
        a.w[2 * i] = a.w[2 * i + 1] = 0.5f;
    }
    std::vector<float> anti = randomPoses(1, 44);
    anti.insert(anti.end(), anti.begin(), anti.end());
    for (int j = 0; j < 4; ++j) anti[7 + j] = -anti[j];
    const SkinMethod dqs = SkinMethod::dualQuaternion;
    for (const auto& got : {runGpu(ctx, dqs, a, anti), runCpu(dqs, a, anti)}) {
        double e = 0;
        for (std::size_t i = 0; i < a.v.size(); ++i) e = std::max(e, relErr(got[i], applyPose(anti.data(), a.v[i])));
        CHECK(e <= kSkinRelTol);
    }

    // the identity and 180 degrees about x: dot 0, nothing flips, the blend is +90 degrees about x
    // whichever influence comes first
    const std::vector<float> orth = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0};
    Rig o = randomRig(64, 2, 2, 45);
    for (std::size_t i = 0; i < o.v.size(); ++i) {
        o.idx[2 * i] = std::uint32_t(i % 2), o.idx[2 * i + 1] = std::uint32_t(1 - i % 2);
        o.w[2 * i] = o.w[2 * i + 1] = 0.5f;
    }
    const float plus90[7] = {float(std::sqrt(0.5)), 0, 0, float(std::sqrt(0.5)), 0, 0, 0};
    for (const auto& got : {runGpu(ctx, dqs, o, orth), runCpu(dqs, o, orth)}) {
        double e = 0;
        for (std::size_t i = 0; i < o.v.size(); ++i) e = std::max(e, relErr(got[i], applyPose(plus90, o.v[i])));
        CHECK(e <= kSkinRelTol);
    }
}

TEST_CASE("skin: the candy-wrapper effect: a cylinder twisted 180 degrees collapses under LBS, not under DQS",
          "[gpu][skin]") {
    Context& ctx = quatvk_test::gpu();
    // a unit-radius cylinder along x from -1 to 1, 41 rings of 16 points; bone 0 the identity, bone 1
    // the twist by 180 degrees about x; bone 1's weight rises smoothly from 0 at x = -0.5 to 1 at 0.5
    Rig r;
    r.k = 2;
    r.b = 2;
    for (int ring = 0; ring <= 40; ++ring) {
        const double x = -1 + ring / 20.0, s = std::clamp((x + 0.5), 0.0, 1.0), w1 = s * s * (3 - 2 * s);
        for (int j = 0; j < 16; ++j) {
            const double a = 2 * quatvk_test::kPi * j / 16;
            r.v.push_back({float(x), float(std::cos(a)), float(std::sin(a))});
            r.idx.insert(r.idx.end(), {0u, 1u});
            r.w.insert(r.w.end(), {float(1 - w1), float(w1)});
        }
    }
    const std::vector<float> t = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0};
    auto radius = [](const Vec3& p) { return std::sqrt(double(p.y) * p.y + double(p.z) * p.z); };
    for (bool useGpu : {true, false}) {
        INFO((useGpu ? "gpu" : "cpu"));
        const auto lbs = useGpu ? runGpu(ctx, SkinMethod::linear, r, t) : runCpu(SkinMethod::linear, r, t);
        const auto dqs =
            useGpu ? runGpu(ctx, SkinMethod::dualQuaternion, r, t) : runCpu(SkinMethod::dualQuaternion, r, t);
        double lbsJoint = 0, dqsMin = 10, dqsMax = 0;
        for (std::size_t i = 0; i < r.v.size(); ++i) {
            if (std::fabs(r.v[i].x) < 1e-6) lbsJoint = std::max(lbsJoint, radius(lbs[i]));
            dqsMin = std::min(dqsMin, radius(dqs[i]));
            dqsMax = std::max(dqsMax, radius(dqs[i]));
            CHECK(std::fabs(dqs[i].x - r.v[i].x) <= 1e-6);  // DQS keeps every point on its ring
        }
        CHECK(lbsJoint <= 1e-6);  // LBS: the ring at the joint collapses onto the axis
        CHECK(dqsMin >= 1 - 1e-6);
        CHECK(dqsMax <= 1 + 1e-6);
        // LBS away from the joint: full radius where one bone has all the weight
        CHECK(std::fabs(radius(lbs.front()) - 1) <= 1e-6);
        CHECK(std::fabs(radius(lbs.back()) - 1) <= 1e-6);
    }
}

TEST_CASE("skin: bad input is InvalidArgument naming the argument and the row (GPU and CPU)", "[gpu][skin]") {
    Context& ctx = quatvk_test::gpu();
    const Rig good = randomRig(10, 3, 4, 51);
    const std::vector<float> poses = randomPoses(2 * 4, 52);
    const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
    struct Case {
        const char* what;
        Rig r;
        std::vector<float> t;
    };
    std::vector<Case> cases;
    auto add = [&](const char* what, auto edit) {
        Case c{what, good, poses};
        edit(c.r, c.t);
        cases.push_back(std::move(c));
    };
    add("`boneWeight[6]` sums to", [](Rig& r, auto&) { r.w[6 * 3 + 1] += 1e-4f; });
    add("`boneWeight[2, 1]` = nan", [&](Rig& r, auto&) { r.w[2 * 3 + 1] = nan; });
    add("`boneWeight[2, 0]` = inf", [&](Rig& r, auto&) { r.w[2 * 3] = inf; });
    add("`boneIndex[7, 2]` = 4 is not a bone (B = 4)", [](Rig& r, auto&) { r.idx[7 * 3 + 2] = 4; });
    add("`transforms[5]` (character 1, bone 1)", [](Rig&, auto& t) {
        for (int j = 0; j < 4; ++j) t[7 * 5 + j] = 0;
    });
    add("`transforms[3]` (character 0, bone 3)", [&](Rig&, auto& t) { t[7 * 3 + 2] = nan; });
    add("`transforms[6]` (character 1, bone 2)", [&](Rig&, auto& t) { t[7 * 6 + 5] = inf; });
    add("`vertices[9]` = (", [&](Rig& r, auto&) { r.v[9].y = nan; });
    add("influences per vertex K = 0", [](Rig& r, auto&) { r.k = 0; });
    add("influences per vertex K = 9", [](Rig& r, auto&) { r.k = 9; });
    add("bones per character B = 0", [](Rig& r, auto&) { r.b = 0; });
    add("`boneIndex` has 29 elements", [](Rig& r, auto&) { r.idx.pop_back(); });
    add("`boneWeight` has 29 elements", [](Rig& r, auto&) { r.w.pop_back(); });
    add("`transforms` has 55 numbers", [](Rig&, auto& t) { t.pop_back(); });
    for (const Case& c : cases) {
        INFO(c.what);
        for (SkinMethod m : kMethods) {
            std::vector<Vec3> out(20, Vec3{7, 7, 7});
            const SkinRig rig = c.r.rig();
            CHECK_THROWS_WITH(gpu::skin(ctx, m, rig, c.t, out), Catch::Contains(c.what));
            CHECK_THROWS_AS(gpu::skin(ctx, m, rig, c.t, out), InvalidArgument);
            CHECK_THROWS_WITH(cpu::skin<float>(m, rig, c.t, out), Catch::Contains(c.what));
            bool untouched = true;
            for (const Vec3& p : out) untouched = untouched && p.x == 7 && p.y == 7 && p.z == 7;
            CHECK(untouched);
        }
    }
    // the wrong output size, and weights that cancel in a dual-quaternion blend
    std::vector<Vec3> small(19);
    CHECK_THROWS_WITH(gpu::skin(ctx, SkinMethod::linear, good.rig(), poses, small), Catch::Contains("`out` has 19"));
    // a zero real part: a first influence of weight 0 and two bones, each orthogonal to it (dot 0:
    // not flipped), that cancel (180 degrees about x and about -x)
    Rig z;
    z.k = 3;
    z.b = 3;
    z.v = {{1, 2, 3}, {0.5f, 0, 0}};
    z.idx = {0, 1, 2, 0, 1, 2};
    z.w = {1, 0, 0, 0, 0.5f, 0.5f};
    const std::vector<float> zt = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, -1, 0, 0, 0, 0, 0, 0};
    std::vector<Vec3> zo(2);
    CHECK_THROWS_WITH(gpu::skin(ctx, SkinMethod::dualQuaternion, z.rig(), zt, zo),
                      Catch::Contains("`vertices[1]` for character 0 has a zero real part"));
    CHECK_THROWS_WITH(cpu::skin<float>(SkinMethod::dualQuaternion, z.rig(), zt, zo),
                      Catch::Contains("`vertices[1]` for character 0 has a zero real part"));
    CHECK_NOTHROW(gpu::skin(ctx, SkinMethod::linear, z.rig(), zt, zo));
}

TEST_CASE(
    "skin gpu dqs: a zero real part in a whole group or in a chunk's tail, of a later character, is named "
    "(chunked, staged, plain variant)",
    "[gpu][skin][fastpath]") {
    // K = 3, B = 3: every vertex on bone 0 but one, on bones 1 and 2 with weights 0.5 each. Character 0:
    // identity bones; character 1: bones 1 and 2 are 180 degrees about x and about -x (each
    // orthogonal to bone 0: not flipped), so that vertex's blend cancels for character 1 only.
    const std::size_t nv = 1027;
    const std::vector<float> t = {0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0,  0, 0, 1, 0, 0, 0,
                                  0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, -1, 0, 0, 0, 0, 0, 0};
    // small chunks (a tail in every chunk; flags cleared in mapped memory) and staging (flags cleared
    // by a dispatch)
    Context small = quatvk_test::makeContext(quatvk_test::contextOptions("small"));
    Context staged = quatvk_test::makeContext(quatvk_test::contextOptions("staged"));
    for (std::size_t bad : {std::size_t(514), nv - 1}) {
        Rig r;
        r.k = 3;
        r.b = 3;
        for (std::size_t i = 0; i < nv; ++i) {
            r.v.push_back({float(i % 7), 1, -2});
            r.idx.insert(r.idx.end(), {0, 1, 2});
            if (i == bad) r.w.insert(r.w.end(), {0, 0.5f, 0.5f});
            else r.w.insert(r.w.end(), {1, 0, 0});
        }
        for (Context* c : {&small, &staged}) {
            INFO(bad << (c == &small ? " small" : " staged"));
            Context& ctx = *c;
            std::vector<Vec3> out(2 * nv);
            CHECK_THROWS_WITH(
                gpu::skin(ctx, SkinMethod::dualQuaternion, r.rig(), t, out),
                Catch::Contains("`vertices[" + std::to_string(bad) + "]` for character 1 has a zero real part"));
            // the same context again with character 0 alone: no flag left over from the failed call
            std::vector<Vec3> one(nv);
            REQUIRE_NOTHROW(gpu::skin(ctx, SkinMethod::dualQuaternion, r.rig(), std::span(t).first(21), one));
            CHECK(one[bad].x == float(bad % 7));
            CHECK(one[bad].z == -2.0f);
        }
    }
    // the plain variant (no 64-bit stores: skin.comp) against the reference, and its zero real part
    {
        Context& ctx = quatvk_test::gpu();
        auto& impl = quatvk::detail::implOf(ctx);
        const bool haveInt64 = impl.dev.shaderInt64;
        const Rig rp = randomRig(67, 3, 6, 61);
        const std::vector<float> tp = randomPoses(2 * 6, 62);
        impl.dev.shaderInt64 = false;  // the plain variant
        for (SkinMethod m : kMethods) {
            INFO(name(m));
            CHECK(maxRelErr(runGpu(ctx, m, rp, tp), runRef(m, rp, tp)) <= kSkinRelTol);
        }
        Rig z;
        z.k = 3;
        z.b = 3;
        z.v = {{1, 2, 3}, {0.5f, 0, 0}};
        z.idx = {0, 1, 2, 0, 1, 2};
        z.w = {1, 0, 0, 0, 0.5f, 0.5f};
        const std::vector<float> zt = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, -1, 0, 0, 0, 0, 0, 0};
        std::vector<Vec3> zo(2);
        CHECK_THROWS_WITH(gpu::skin(ctx, SkinMethod::dualQuaternion, z.rig(), zt, zo),
                          Catch::Contains("`vertices[1]` for character 0 has a zero real part"));
        impl.dev.shaderInt64 = haveInt64;
    }
}
