// Keyframe tracks sampled by SLERP: the CPU reference against closed forms, the GPU (both kernel
// variants) against the CPU reference; one key, two keys, queries on keys, ragged tracks, clamping,
// range errors naming track and time, structural errors, chunking and staging.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "ops/slerp_internal.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/slerp.hpp"
#include "support.hpp"

using quatvk::KeyframeTracks;
using quatvk::KeyframeTracksd;
using quatvk::Quat;
using quatvk::Quatd;
using quatvk_test::axisAngle;
using quatvk_test::toD;
using quatvk_test::toF;
namespace cpu = quatvk::cpu;
namespace gpu = quatvk::gpu;
using quatvk::ops::SlerpPath;

namespace {

using quatvk_test::kPi;

double maxDiff(const Quatd& a, const Quatd& b) {
    return std::max({std::fabs(a.x - b.x), std::fabs(a.y - b.y), std::fabs(a.z - b.z), std::fabs(a.w - b.w)});
}

/// Tracks in float (for the GPU and cpu<float>) with their double copies (for the reference).
struct Tracks {
    std::vector<std::uint32_t> koff{0}, qoff{0};
    std::vector<double> times, qt;
    std::vector<Quat> keys;
    void add(const std::vector<std::pair<double, Quatd>>& k, const std::vector<double>& q) {
        for (auto& [t, key] : k) {
            times.push_back(t);
            keys.push_back(toF(key));
        }
        koff.push_back(std::uint32_t(keys.size()));
        for (double t : q) qt.push_back(t);
        qoff.push_back(std::uint32_t(qt.size()));
    }
    KeyframeTracks view() const { return {koff, times, keys}; }
    std::vector<Quatd> reference(bool clamp) const {
        std::vector<Quatd> kd(keys.size()), out(qt.size());
        for (std::size_t i = 0; i < keys.size(); ++i) kd[i] = toD(keys[i]);
        cpu::sampleTracks<double>(KeyframeTracksd{koff, times, kd}, qoff, qt, out, clamp);
        return out;
    }
    std::vector<Quat> gpu(quatvk::Context& ctx, SlerpPath p, bool clamp, gpu::SlerpWorkspace* ws = nullptr) const {
        std::vector<Quat> out(qt.size());
        quatvk::ops::sampleTracksWith(
            ctx, p, view(), qoff, qt, out,
            {quatvk::Interp::slerp, clamp ? quatvk::Extrapolate::clamp : quatvk::Extrapolate::error}, ws);
        return out;
    }
};

double worst(const std::vector<Quat>& got, const std::vector<Quatd>& ref) {
    double w = 0;
    for (std::size_t i = 0; i < got.size(); ++i) {
        double e = maxDiff(toD(got[i]), ref[i]);
        if (!(e <= w)) w = e;
    }
    return w;
}

/// Ragged random tracks: 1..maxKeys keys at non-uniform times, 0..maxQueries queries (some exactly
/// on keys, some outside the range when `outside`).
Tracks ragged(std::size_t tracks, int maxKeys, int maxQueries, unsigned seed, bool outside) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    auto randomUnit = [&] {
        auto q = quatvk_test::randomQuatsd(1, unsigned(rng()));
        return q[0];
    };
    Tracks tr;
    for (std::size_t j = 0; j < tracks; ++j) {
        const int nk = 1 + int(u(rng) * maxKeys) % maxKeys, nq = int(u(rng) * (maxQueries + 1)) % (maxQueries + 1);
        std::vector<std::pair<double, Quatd>> k;
        double t = 20 * u(rng) - 10;
        for (int i = 0; i < nk; ++i) {
            k.push_back({t, randomUnit()});
            t += 0.001 + 3 * u(rng) * u(rng);
        }
        const double ta = k.front().first, tb = k.back().first;
        std::vector<double> q;
        for (int i = 0; i < nq; ++i) {
            double r = u(rng);
            if (r < 0.15) q.push_back(k[std::size_t(u(rng) * nk) % std::size_t(nk)].first);
            else if (outside && r > 0.9) q.push_back(r > 0.95 ? ta - 5 * u(rng) - 0.01 : tb + 5 * u(rng) + 0.01);
            else q.push_back(ta + (tb - ta) * u(rng));
        }
        tr.add(k, q);
    }
    return tr;
}

const SlerpPath kPaths[] = {SlerpPath::fast, SlerpPath::plain};

}  // namespace

TEST_CASE("slerp tracks cpu: non-uniform key times, queries on and between keys, one and two keys", "[cpu][slerp]") {
    // Rotations about z by 0, 90, 180 degrees at times 0, 1, 3: piecewise constant speed.
    Tracks tr;
    tr.add({{0.0, axisAngle(0, 0, 1, 0)}, {1.0, axisAngle(0, 0, 1, kPi / 2)}, {3.0, axisAngle(0, 0, 1, kPi)}},
           {0.0, 0.5, 1.0, 2.0, 2.5, 3.0});
    tr.add({{5.0, axisAngle(1, 0, 0, 0.3)}}, {-100.0, 5.0, 1e6});  // one key: constant, any time
    tr.add({{-1.0, axisAngle(0, 1, 0, 0.2)}, {1.0, axisAngle(0, 1, 0, 1.0)}}, {-1.0, 0.0, 1.0});
    auto ref = tr.reference(false);
    const double want[] = {0, kPi / 4, kPi / 2, 3 * kPi / 4, 7 * kPi / 8, kPi};
    for (int i = 0; i < 6; ++i) CHECK(maxDiff(ref[std::size_t(i)], axisAngle(0, 0, 1, want[i])) < 1e-7);  // float keys
    for (int i = 6; i < 9; ++i) CHECK(maxDiff(ref[std::size_t(i)], toD(tr.keys[3])) < 1e-7);
    CHECK(maxDiff(ref[9], axisAngle(0, 1, 0, 0.2)) < 1e-7);
    CHECK(maxDiff(ref[10], axisAngle(0, 1, 0, 0.6)) < 1e-7);
    CHECK(maxDiff(ref[11], axisAngle(0, 1, 0, 1.0)) < 1e-7);
    // A query exactly on an interior key returns that key itself (normalised, its sign as stored).
    Tracks s;
    s.add(
        {{0.0, axisAngle(0, 0, 1, 0)}, {1.0, {0, 0, -std::sqrt(0.5), -std::sqrt(0.5)}}, {2.0, axisAngle(0, 0, 1, kPi)}},
        {1.0});
    Quatd k = toD(s.keys[1]);
    double nk = std::sqrt(k.x * k.x + k.y * k.y + k.z * k.z + k.w * k.w);
    CHECK(maxDiff(s.reference(false)[0], {k.x / nk, k.y / nk, k.z / nk, k.w / nk}) < 1e-15);
}

TEST_CASE("slerp tracks cpu: range errors name track and time, clamp, NaN, structural errors", "[cpu][slerp]") {
    Tracks tr;
    tr.add({{0.0, axisAngle(0, 0, 1, 0)}, {2.0, axisAngle(0, 0, 1, 1)}}, {1.0});
    tr.add({{10.0, axisAngle(1, 0, 0, 0)}, {11.0, axisAngle(1, 0, 0, 1)}}, {10.5, 12.5, 9.0});
    std::vector<Quat> out(tr.qt.size());
    try {
        cpu::sampleTracks<float>(tr.view(), tr.qoff, tr.qt, out);
        FAIL("no TrackRangeError");
    } catch (const quatvk::TrackRangeError& e) {
        CHECK(e.track == 1);
        CHECK(e.query == 2);  // the first bad query
        CHECK(e.time == 12.5);
        CHECK_THAT(e.what(), Catch::Contains("track 1") && Catch::Contains("12.5") && Catch::Contains("[10, 11]"));
    }
    cpu::sampleTracks<float>(tr.view(), tr.qoff, tr.qt, out, true);
    CHECK(maxDiff(toD(out[2]), toD(tr.keys[3])) < 1e-7);  // clamped to the last key
    CHECK(maxDiff(toD(out[3]), toD(tr.keys[2])) < 1e-7);  // clamped to the first key
    tr.qt[0] = std::numeric_limits<double>::quiet_NaN();
    CHECK_THROWS_WITH(cpu::sampleTracks<float>(tr.view(), tr.qoff, tr.qt, out, true), Catch::Contains("NaN"));

    auto msg = [](const Tracks& t) {
        std::vector<Quat> o(t.qt.size());
        try {
            cpu::sampleTracks<float>(t.view(), t.qoff, t.qt, o);
        } catch (const quatvk::InvalidArgument& e) {
            return std::string(e.what());
        }
        return std::string("(nothing thrown)");
    };
    Tracks noKeys;
    noKeys.add({{0.0, axisAngle(0, 0, 1, 0)}}, {0.0});
    noKeys.koff.push_back(noKeys.koff.back());
    noKeys.qoff.push_back(noKeys.qoff.back());
    CHECK_THAT(msg(noKeys), Catch::Contains("track 1 has no keys"));
    Tracks order;
    order.add({{0.0, axisAngle(0, 0, 1, 0)}, {1.0, axisAngle(0, 0, 1, 1)}, {1.0, axisAngle(0, 0, 1, 2)}}, {0.5});
    CHECK_THAT(msg(order), Catch::Contains("strictly increasing") && Catch::Contains("key 2"));
    Tracks sizes = order;
    sizes.times[2] = 2.0;
    sizes.qoff.back() = 5;
    CHECK_THAT(msg(sizes), Catch::Contains("queryOffsets"));
    Tracks inf = order;
    inf.times[2] = std::numeric_limits<double>::infinity();
    CHECK_THAT(msg(inf), Catch::Contains("non-finite"));
    std::vector<Quat> wrong(3);
    CHECK_THROWS_WITH(cpu::sampleTracks<float>(tr.view(), tr.qoff, tr.qt, wrong), Catch::Contains("out has 3"));
    // No tracks at all.
    std::vector<std::uint32_t> zero{0};
    cpu::sampleTracks<float>(KeyframeTracks{zero, {}, {}}, zero, std::span<const double>(), std::span<Quat>());
}

TEST_CASE("slerp tracks gpu: ragged tracks within 1e-6 of the reference, both kernels, clamp", "[gpu][slerp]") {
    auto& ctx = quatvk_test::gpu();
    for (bool clamp : {false, true}) {
        Tracks tr = ragged(300, 50, 40, clamp ? 7 : 8, clamp);
        auto ref = tr.reference(clamp);
        for (SlerpPath p : kPaths) {
            INFO((p == SlerpPath::fast ? "fast" : "plain") << (clamp ? ", clamp" : ""));
            auto g = tr.gpu(ctx, p, clamp);
            double w = worst(g, ref);
            INFO("max error " << w << " over " << g.size() << " queries");
            CHECK(w <= quatvk::kSlerpTol);
        }
    }
}

TEST_CASE("slerp tracks gpu: one key, two keys, a query exactly on a key, the closed form", "[gpu][slerp]") {
    auto& ctx = quatvk_test::gpu();
    Tracks tr;
    tr.add({{0.0, axisAngle(0, 0, 1, 0)}, {1.0, axisAngle(0, 0, 1, kPi / 2)}, {3.0, axisAngle(0, 0, 1, kPi)}},
           {0.0, 0.5, 1.0, 2.0, 2.5, 3.0});
    tr.add({{5.0, {0, 0, 0, 2}}}, {-100.0, 5.0, 1e6});  // one key (not unit: normalised)
    tr.add({{-1.0, axisAngle(0, 1, 0, 0.2)}, {1.0, axisAngle(0, 1, 0, 1.0)}}, {-1.0, 0.0, 1.0});
    const double want[] = {0, kPi / 4, kPi / 2, 3 * kPi / 4, 7 * kPi / 8, kPi};
    for (SlerpPath p : kPaths) {
        auto g = tr.gpu(ctx, p, false);
        for (int i = 0; i < 6; ++i) CHECK(maxDiff(toD(g[std::size_t(i)]), axisAngle(0, 0, 1, want[i])) < 4e-7);
        for (int i = 6; i < 9; ++i) CHECK(maxDiff(toD(g[std::size_t(i)]), {0, 0, 0, 1}) == 0.0);
        CHECK(maxDiff(toD(g[10]), axisAngle(0, 1, 0, 0.6)) < 4e-7);
        CHECK(worst(g, tr.reference(false)) <= quatvk::kSlerpTol);
    }
}

TEST_CASE("slerp tracks gpu: the first query outside its range is reported with track and time", "[gpu][slerp]") {
    auto& ctx = quatvk_test::gpu();
    Tracks tr = ragged(200, 20, 30, 9, false);
    // Two bad queries; the lower index is reported (as by the CPU reference).
    std::size_t j1 = 150, j2 = 40;
    while (tr.qoff[j1 + 1] == tr.qoff[j1] || tr.koff[j1 + 1] - tr.koff[j1] < 2) ++j1;
    while (tr.qoff[j2 + 1] == tr.qoff[j2] || tr.koff[j2 + 1] - tr.koff[j2] < 2) ++j2;
    tr.qt[tr.qoff[j1]] = tr.times[tr.koff[j1 + 1] - 1] + 1.0;
    tr.qt[tr.qoff[j2 + 1] - 1] = tr.times[tr.koff[j2]] - 0.5;
    const std::size_t bad = tr.qoff[j2 + 1] - 1;
    for (SlerpPath p : kPaths) {
        std::vector<Quat> out(tr.qt.size());
        try {
            quatvk::ops::sampleTracksWith(ctx, p, tr.view(), tr.qoff, tr.qt, out, {});
            FAIL("no TrackRangeError");
        } catch (const quatvk::TrackRangeError& e) {
            CHECK(e.track == j2);
            CHECK(e.query == bad);
            CHECK(e.time == tr.qt[bad]);
            CHECK_THAT(e.what(), Catch::Contains("track " + std::to_string(j2)));
        }
        CHECK(std::isnan(out[bad].w));  // never garbage
        // NaN times are errors even with clamping.
        Tracks n = tr;
        n.qt[bad] = std::numeric_limits<double>::quiet_NaN();
        CHECK_THROWS_AS(n.gpu(ctx, p, true), quatvk::TrackRangeError);
        // With clamping every query is fine.
        CHECK(worst(tr.gpu(ctx, p, true), tr.reference(true)) <= quatvk::kSlerpTol);
    }
    std::vector<Quat> out(tr.qt.size());
    CHECK_THROWS_WITH(cpu::sampleTracks<float>(tr.view(), tr.qoff, tr.qt, out),
                      Catch::Contains("query " + std::to_string(bad) + " "));
}

TEST_CASE("slerp tracks gpu: chunks of a small binding (tracks split across dispatches), batches, staging, workspace",
          "[gpu][slerp]") {
    quatvk::ContextOptions o;
    o.maxBindingBytes = 2048;  // 128 keys or queries per dispatch
    o.maxBatchBytes = 64 * 1024;
    quatvk::Context small = quatvk_test::makeContext(o);
    quatvk::ContextOptions s;
    s.forceStaging = true;
    quatvk::Context staged = quatvk_test::makeContext(s);
    Tracks tr = ragged(60, 100, 30, 10, true);
    tr.add({{0.0, axisAngle(1, 1, 1, 0.1)}, {1.0, axisAngle(1, 1, 1, 2.0)}, {4.0, axisAngle(1, 0, 1, 1.0)}},
           std::vector<double>(700, 2.5));         // 700 queries: split over 6 dispatches
    tr.add({{0.0, axisAngle(0, 1, 1, 0.1)}}, {});  // no queries
    tr.add({{0.0, axisAngle(0, 1, 1, 0.1)}, {0.5, axisAngle(0, 1, 0, 0.4)}}, {0.25, 0.5});
    auto ref = tr.reference(true);
    for (quatvk::Context* ctx : {&small, &staged})
        for (SlerpPath p : kPaths) {
            INFO((p == SlerpPath::fast ? "fast" : "plain") << (ctx == &staged ? ", staging" : ", small limits"));
            CHECK(worst(tr.gpu(*ctx, p, true), ref) <= quatvk::kSlerpTol);
            gpu::SlerpWorkspace ws(*ctx);
            CHECK(worst(tr.gpu(*ctx, p, true, &ws), ref) <= quatvk::kSlerpTol);
            CHECK(worst(tr.gpu(*ctx, p, true, &ws), ref) <= quatvk::kSlerpTol);
            CHECK_THROWS_AS(tr.gpu(*ctx, p, false), quatvk::TrackRangeError);
        }
    // A track with more keys than one binding holds is an argument error.
    Tracks big;
    std::vector<std::pair<double, Quatd>> k;
    for (int i = 0; i < 200; ++i) k.push_back({double(i), axisAngle(0, 0, 1, 0.01 * i)});
    big.add(k, {3.5});
    CHECK_THROWS_WITH(big.gpu(small, SlerpPath::automatic, false), Catch::Contains("200 keys"));
    // No queries, no tracks.
    Tracks none;
    CHECK(none.gpu(quatvk_test::gpu(), SlerpPath::automatic, false).empty());
}
