// The input flag of the SLERP / NLERP pairs kernels (Context::lastInputFlag, shaders/slerp.glsl
// qvk_slerp_unusable): set for every kind of unusable input at any index, under chunking, batching,
// staging and broadcasting; clear for good, tiny and huge inputs; notReported for every other
// operation; and a superset of the Python binding's host checks (python/src/module.cpp).
#include <catch2/catch.hpp>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "ops/slerp_internal.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/slerp.hpp"
#include "quatvk/tracks.hpp"
#include "support.hpp"

using quatvk::InputFlag;
using quatvk::Quat;
using quatvk::ops::SlerpPath;
namespace gpu = quatvk::gpu;

namespace {

const SlerpPath kPaths[] = {SlerpPath::fast, SlerpPath::plain};
const char* pathName(SlerpPath p) { return p == SlerpPath::fast ? "fast" : "plain"; }

const char* flagName(InputFlag f) {
    switch (f) {
        case InputFlag::notReported: return "notReported";
        case InputFlag::clean: return "clean";
        case InputFlag::flagged: return "flagged";
    }
    return "?";
}

/// Runs the pairs kernel (t unchecked on the host, so that a bad t reaches the kernel) and returns
/// the flag it reported.
InputFlag flagOf(quatvk::Context& ctx, SlerpPath path, bool nlerp, const std::vector<Quat>& q0,
                 const std::vector<Quat>& q1, const std::vector<float>& t, bool checkTimes = false,
                 gpu::SlerpWorkspace* ws = nullptr) {
    std::vector<Quat> out(std::max({q0.size(), q1.size(), t.size()}));
    quatvk::ops::slerpPairs(ctx, path, nlerp, q0, q1, t, out, ws, checkTimes);
    return ctx.lastInputFlag();
}

std::vector<float> times(std::size_t n) {
    std::vector<float> t(n);
    for (std::size_t i = 0; i < n; ++i) t[i] = float((i * 37) % 101) / 100.0f;
    return t;
}

const float kNaN = std::numeric_limits<float>::quiet_NaN();
const float kInf = std::numeric_limits<float>::infinity();

/// One kind of unusable input, put at item i.
struct Bad {
    const char* name;
    int where;  // 0: q0, 1: q1, 2: t
    Quat q;     // for q0 / q1
    float t;    // for t
};
const Bad kBad[] = {
    {"q0 NaN x", 0, {kNaN, 0, 0, 1}, 0},
    {"q0 +inf w", 0, {0, 0, 0, kInf}, 0},
    {"q0 -inf z", 0, {0.5f, 0.5f, -kInf, 0.5f}, 0},
    {"q0 signalling-NaN bits", 0, {0, std::bit_cast<float>(0x7f800001u), 0, 1}, 0},
    {"q0 zero", 0, {0, 0, 0, 0}, 0},
    {"q0 signed zeros", 0, {-0.0f, 0, -0.0f, -0.0f}, 0},
    {"q1 NaN w", 1, {0, 0, 0, kNaN}, 0},
    {"q1 -NaN y", 1, {0, -kNaN, 0, 1}, 0},
    {"q1 zero", 1, {0, 0, 0, 0}, 0},
    {"t NaN", 2, {}, kNaN},
    {"t +inf", 2, {}, kInf},
    {"t -inf", 2, {}, -kInf},
};

void put(const Bad& b, std::size_t i, std::vector<Quat>& q0, std::vector<Quat>& q1, std::vector<float>& t) {
    if (b.where == 0) q0[i] = b.q;
    else if (b.where == 1) q1[i] = b.q;
    else t[i] = b.t;
}

/// The Python binding's checks (python/src/module.cpp checkQuats, checkFinite), in the same arithmetic.
bool hostRejectsQuat(const Quat& q) {
    const double n2 = double(q.x) * q.x + double(q.y) * q.y + double(q.z) * q.z + double(q.w) * q.w;
    return !std::isfinite(n2) || n2 == 0.0;
}
bool hostRejectsT(float t) { return !std::isfinite(t); }

}  // namespace

TEST_CASE("slerp input flag: every kind of bad input at the first, a middle and the last index",
          "[gpu][slerp][flags]") {
    quatvk::Context& ctx = quatvk_test::gpu();
    // 1: N = 1; 4097: not a multiple of 4 (the last t comes in the push constants) nor of the
    // workgroup's 256 items; 1000: a multiple of 4, not of 256.
    for (std::size_t n : {std::size_t(1), std::size_t(1000), std::size_t(4097)}) {
        const auto a = quatvk_test::randomQuats(n, 1), b = quatvk_test::randomQuats(n, 2);
        const auto t = times(n);
        for (SlerpPath p : kPaths)
            for (bool nl : {false, true}) {
                INFO("n " << n << ", " << pathName(p) << (nl ? ", nlerp" : ", slerp"));
                CHECK(flagOf(ctx, p, nl, a, b, t) == InputFlag::clean);
                for (const Bad& bad : kBad)
                    for (std::size_t i : {std::size_t(0), n / 2, n - 1}) {
                        auto q0 = a, q1 = b;
                        auto tt = t;
                        put(bad, i, q0, q1, tt);
                        INFO(bad.name << " at " << i);
                        CHECK(flagOf(ctx, p, nl, q0, q1, tt) == InputFlag::flagged);
                    }
            }
    }
}

TEST_CASE("slerp input flag: broadcast q0, q1 and t", "[gpu][slerp][flags]") {
    quatvk::Context& ctx = quatvk_test::gpu();
    const std::size_t n = 777;
    const auto a = quatvk_test::randomQuats(n, 3), b = quatvk_test::randomQuats(n, 4);
    const auto t = times(n);
    const std::vector<Quat> one{a[5]}, zero{{0, 0, 0, 0}}, nan{{0, kNaN, 0, 1}};
    const std::vector<float> half{0.5f}, tnan{kNaN}, tinf{-kInf};
    for (SlerpPath p : kPaths)
        for (bool nl : {false, true}) {
            INFO(pathName(p) << (nl ? ", nlerp" : ", slerp"));
            CHECK(flagOf(ctx, p, nl, one, b, t) == InputFlag::clean);
            CHECK(flagOf(ctx, p, nl, a, one, half) == InputFlag::clean);
            CHECK(flagOf(ctx, p, nl, one, one, t) == InputFlag::clean);
            CHECK(flagOf(ctx, p, nl, zero, b, t) == InputFlag::flagged);
            CHECK(flagOf(ctx, p, nl, nan, b, half) == InputFlag::flagged);
            CHECK(flagOf(ctx, p, nl, a, zero, t) == InputFlag::flagged);
            CHECK(flagOf(ctx, p, nl, one, nan, t) == InputFlag::flagged);
            CHECK(flagOf(ctx, p, nl, a, b, tnan) == InputFlag::flagged);
            CHECK(flagOf(ctx, p, nl, one, b, tinf) == InputFlag::flagged);
            // a bad item among N with the other inputs broadcast
            auto q1 = b;
            q1[n - 1] = {0, 0, 0, 0};
            CHECK(flagOf(ctx, p, nl, one, q1, half) == InputFlag::flagged);
            auto tt = t;
            tt[n / 3] = kNaN;
            CHECK(flagOf(ctx, p, nl, one, one, tt) == InputFlag::flagged);
        }
}

TEST_CASE("slerp input flag: clear for tiny, subnormal and huge finite quaternions", "[gpu][slerp][flags]") {
    quatvk::Context& ctx = quatvk_test::gpu();
    const float tiny = 1e-30f, sub = std::numeric_limits<float>::denorm_min(), big = 1e38f,
                fmax = std::numeric_limits<float>::max();
    const std::vector<Quat> normal{{tiny, -tiny, tiny, tiny}, {0, 0, 0, std::numeric_limits<float>::min()},
                                   {big, big, -big, big},     {fmax, fmax, fmax, fmax},
                                   {-fmax, 0, 0, 0},          {0, 0, tiny, 0}};
    const std::vector<Quat> subnormal{{sub, 0, 0, 0}, {0, -sub, sub, 0}, {1e-40f, 1e-40f, 1e-40f, 1e-40f}};
    const std::vector<float> t{0.0f, 0.3f, 1.0f, -2.0f, 3.5f, std::numeric_limits<float>::max()};
    auto pairs = [](const std::vector<Quat>& v, std::vector<Quat>& q0, std::vector<Quat>& q1) {
        for (const Quat& a : v)
            for (const Quat& b : v) {
                q0.push_back(a);
                q1.push_back(b);
            }
    };
    for (SlerpPath p : kPaths)
        for (bool nl : {false, true}) {
            INFO(pathName(p) << (nl ? ", nlerp" : ", slerp"));
            std::vector<Quat> q0, q1;
            pairs(normal, q0, q1);
            std::vector<float> tt(q0.size());
            for (std::size_t i = 0; i < tt.size(); ++i) tt[i] = t[i % t.size()];
            CHECK(flagOf(ctx, p, nl, q0, q1, tt) == InputFlag::clean);
            // Subnormal components are read as bits through storage buffers (plain kernel): never a
            // flag. Texel loads (fast kernel) could flush them to zero on some devices (a false
            // alarm, documented); lavapipe does not.
            std::vector<Quat> s0, s1;
            pairs(subnormal, s0, s1);
            std::vector<float> st(s0.size(), 0.25f);
            const InputFlag f = flagOf(ctx, p, nl, s0, s1, st);
            INFO("subnormal: " << flagName(f) << " on " << ctx.device().name);
            if (p == SlerpPath::plain || ctx.device().type == "cpu") CHECK(f == InputFlag::clean);
            else CHECK(f != InputFlag::notReported);
        }
}

TEST_CASE("slerp input flag: a superset of (equal to) the host checks, value by value", "[gpu][slerp][flags]") {
    quatvk::Context& ctx = quatvk_test::gpu();
    const float sub = std::numeric_limits<float>::denorm_min();
    const float values[] = {0.0f,
                            -0.0f,
                            sub,
                            -sub,
                            std::numeric_limits<float>::min(),
                            1e-30f,
                            1.0f,
                            -3.0f,
                            1e38f,
                            std::numeric_limits<float>::max(),
                            -std::numeric_limits<float>::max(),
                            kInf,
                            -kInf,
                            kNaN,
                            -kNaN,
                            std::bit_cast<float>(0x7f800001u),
                            std::bit_cast<float>(0xffbfffffu)};
    // Quaternions (v, 0, 0, 0), (0, 0, 0, v), (v, v, v, v), (1e-30, v, 0, 0); t = v with good quaternions.
    std::vector<Quat> qs;
    for (float v : values) {
        qs.push_back({v, 0, 0, 0});
        qs.push_back({0, 0, 0, v});
        qs.push_back({v, v, v, v});
        qs.push_back({1e-30f, v, 0, 0});
    }
    const auto good = quatvk_test::randomQuats(300, 5);
    const auto tg = times(300);
    std::size_t rejected = 0, accepted = 0;
    for (SlerpPath p : kPaths)
        for (std::size_t k = 0; k < qs.size(); ++k) {
            const Quat& q = qs[k];
            auto q0 = good, q1 = good;
            q0[123] = q;
            q1[200] = q;  // both sides at once, and each alone below
            const bool rejects = hostRejectsQuat(q);
            (rejects ? rejected : accepted)++;
            INFO(pathName(p) << ", quaternion " << k << " (" << q.x << ", " << q.y << ", " << q.z << ", " << q.w
                             << "), host rejects " << rejects);
            auto one0 = good;
            one0[299] = q;
            const InputFlag f0 = flagOf(ctx, p, false, one0, good, tg), f1 = flagOf(ctx, p, true, good, one0, tg);
            const InputFlag both = flagOf(ctx, p, false, q0, q1, tg);
            if (rejects) {  // superset: whatever the host rejects is flagged
                CHECK(f0 == InputFlag::flagged);
                CHECK(f1 == InputFlag::flagged);
                CHECK(both == InputFlag::flagged);
            } else if (p == SlerpPath::plain ||
                       ctx.device().type == "cpu") {  // and nothing else (bits read as they are)
                CHECK(f0 == InputFlag::clean);
                CHECK(f1 == InputFlag::clean);
                CHECK(both == InputFlag::clean);
            }
        }
    for (SlerpPath p : kPaths)
        for (float v : values) {
            auto t = tg;
            t[150] = v;
            INFO(pathName(p) << ", t = " << v);
            CHECK((flagOf(ctx, p, false, good, good, t) == InputFlag::flagged) == hostRejectsT(v));
        }
    CHECK(rejected > 10);  // both classes are exercised
    CHECK(accepted > 10);
}

TEST_CASE("slerp input flag: several chunks and batches, staging, a workspace", "[gpu][slerp][flags]") {
    quatvk::ContextOptions o;
    o.maxBindingBytes = 4096;  // 256 quaternions per binding: many chunks
    o.maxBatchBytes = 40000;   // several batches
    quatvk::Context small = quatvk_test::makeContext(o);
    quatvk::ContextOptions s;
    s.forceStaging = true;
    s.maxBindingBytes = 4096;
    quatvk::Context staged = quatvk_test::makeContext(s);
    const std::size_t n = 3001;
    const auto a = quatvk_test::randomQuats(n, 6), b = quatvk_test::randomQuats(n, 7);
    auto t = times(n);
    t[1234] = 1.5f;  // one chunk runs the extrapolation kernel
    for (quatvk::Context* ctx : {&small, &staged})
        for (SlerpPath p : kPaths) {
            INFO(pathName(p) << (ctx == &staged ? ", staging" : ", small limits"));
            gpu::SlerpWorkspace ws(*ctx);
            CHECK(flagOf(*ctx, p, false, a, b, t) == InputFlag::clean);
            CHECK(flagOf(*ctx, p, false, a, b, t, true, &ws) == InputFlag::clean);
            // A bad item in each chunk position: the first, one inside, the last chunk of the last batch.
            for (std::size_t i :
                 {std::size_t(0), std::size_t(255), std::size_t(256), std::size_t(1234), std::size_t(2047), n - 1}) {
                INFO("zero q1 at " << i);
                auto q1 = b;
                q1[i] = {0, 0, 0, 0};
                CHECK(flagOf(*ctx, p, false, a, q1, t) == InputFlag::flagged);
                CHECK(flagOf(*ctx, p, true, a, q1, t, true, &ws) == InputFlag::flagged);
                // the next call's flags start clear (same reused buffers)
                CHECK(flagOf(*ctx, p, false, a, b, t, true, &ws) == InputFlag::clean);
            }
        }
    CHECK_FALSE(staged.directMapping());
}

TEST_CASE("slerp input flag: the public API reports it, other operations, empty calls and the host path do not",
          "[gpu][slerp][flags]") {
    quatvk::Context ctx = quatvk_test::makeContext({});
    CHECK(ctx.lastInputFlag() == InputFlag::notReported);  // before any operation
    auto a = quatvk_test::randomQuats(500, 8), b = quatvk_test::randomQuats(500, 9);
    std::vector<float> t = times(500);
    std::vector<Quat> out(500);
    gpu::slerp(ctx, a, b, t, out);
    CHECK(ctx.lastInputFlag() == InputFlag::clean);
    CHECK(ctx.lastPath() == quatvk::CallPath::device);
    a[17] = {0, 0, 0, 0};
    gpu::nlerp(ctx, a, b, t, out);
    CHECK(ctx.lastInputFlag() == InputFlag::flagged);
    CHECK(std::isnan(out[17].x));  // computed as usual: NaN for the zero quaternion
    CHECK_FALSE(std::isnan(out[16].x));
    gpu::slerp(ctx, a, b, t, out);
    CHECK(ctx.lastInputFlag() == InputFlag::flagged);
    // A NaN t is rejected by the library before any kernel runs (as before); the flag is not read.
    t[3] = kNaN;
    CHECK_THROWS_AS(gpu::slerp(ctx, b, b, t, out), quatvk::InvalidArgument);
    t[3] = 0.5f;
    // Other operations reset it to notReported.
    std::vector<quatvk::Mat3> m(500);
    gpu::toMatrix(ctx, b, m);
    CHECK(ctx.lastInputFlag() == InputFlag::notReported);
    gpu::slerp(ctx, b, b, t, out);
    CHECK(ctx.lastInputFlag() == InputFlag::clean);
    gpu::slerp(ctx, std::span<const Quat>(), std::span<const Quat>(), std::span<const float>(), std::span<Quat>());
    CHECK(ctx.lastInputFlag() == InputFlag::notReported);  // no kernel ran
    // Keyframe tracks (the same shader file, another kernel): not reported.
    const std::vector<std::uint32_t> koff{0, 2}, qoff{0, 1};
    const std::vector<double> kt{0.0, 1.0}, qt{0.5};
    const std::vector<Quat> keys{b[0], b[1]};
    std::vector<Quat> sampled(1);
    gpu::slerp(ctx, a, b, t, out);
    REQUIRE(ctx.lastInputFlag() == InputFlag::flagged);
    gpu::sampleTracks(ctx, quatvk::KeyframeTracks{koff, kt, keys}, qoff, qt, sampled);
    CHECK(ctx.lastInputFlag() == InputFlag::notReported);

    // The automatic policy: an element-wise call kept on the host reports nothing.
    quatvk::ContextOptions ao;
    ao.policy = quatvk::DevicePolicy::automatic;
    quatvk::Context autoCtx = quatvk_test::makeContext(ao);
    gpu::slerp(autoCtx, a, b, t, out);  // SLERP always runs on the device
    CHECK(autoCtx.lastPath() == quatvk::CallPath::device);
    CHECK(autoCtx.lastInputFlag() == InputFlag::flagged);
    std::vector<Quat> n1(4);
    gpu::normalize(autoCtx, std::span(b).first(4), n1);
    CHECK(autoCtx.lastPath() == quatvk::CallPath::host);
    CHECK(autoCtx.lastInputFlag() == InputFlag::notReported);
}

TEST_CASE("slerp input flag: kept per calling thread", "[gpu][slerp][flags]") {
    quatvk::Context& ctx = quatvk_test::gpu();
    const auto good = quatvk_test::randomQuats(2000, 10);
    auto bad = good;
    bad[1999] = {0, kNaN, 0, 0};
    const std::vector<float> t{0.5f};
    InputFlag seen[2] = {InputFlag::notReported, InputFlag::notReported};
    int wrong[2] = {0, 0};
    auto worker = [&](int w) {
        std::vector<Quat> out(2000);
        for (int r = 0; r < 20; ++r) {
            gpu::slerp(ctx, w ? bad : good, good, t, out);
            seen[w] = ctx.lastInputFlag();
            wrong[w] += seen[w] != (w ? InputFlag::flagged : InputFlag::clean);
        }
    };
    std::thread t0(worker, 0), t1(worker, 1);
    t0.join();
    t1.join();
    CHECK(wrong[0] == 0);
    CHECK(wrong[1] == 0);
    CHECK(seen[0] == InputFlag::clean);
    CHECK(seen[1] == InputFlag::flagged);
}
