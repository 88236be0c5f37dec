// Rigid-motion tracks (quatvk/rigid_tracks.hpp): the translation channel against closed forms
// (linear, step, glTF's cubic Hermite written out here), one-key tracks, queries on the keys and far
// outside them, long clock times; the GPU against the double reference on ragged tracks whose
// channels have their own key times, with a query count that is not a multiple of the workgroup;
// the rotation half of the poses bit for bit the rotation sampler's.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "ops/rigid_tracks.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/rigid_tracks.hpp"
#include "quatvk/slerp.hpp"
#include "support.hpp"

using quatvk::Extrapolate;
using quatvk::Interp;
using quatvk::Pose;
using quatvk::Posed;
using quatvk::Quat;
using quatvk::Quatd;
using quatvk::RigidTrackOptions;
using quatvk::TranslationInterp;
using quatvk::Vec3;
using quatvk::Vec3d;
namespace cpu = quatvk::cpu;

namespace {

/// Both channels of a track set, float and double copies of the same numbers.
struct Set {
    std::vector<std::uint32_t> rko{0}, tko{0}, qoff{0};
    std::vector<double> rt, tt, qt;
    std::vector<Quat> keys;
    std::vector<Vec3> vals, tin, tout;
    std::vector<Quatd> keysd;
    std::vector<Vec3d> valsd, tind, toutd;
    quatvk::RigidTracks f() const { return {{rko, rt, keys}, {tko, tt, vals, tin, tout}}; }
    quatvk::RigidTracksd d() const { return {{rko, rt, keysd}, {tko, tt, valsd, tind, toutd}}; }
};

Vec3d d3(const Vec3& v) { return {v.x, v.y, v.z}; }

/// glTF's CUBICSPLINE for one component (glTF 2.0, Appendix C).
double hermite(double v0, double b0, double v1, double a1, double d, double u) {
    const double u2 = u * u, u3 = u2 * u;
    return (2 * u3 - 3 * u2 + 1) * v0 + d * (u3 - 2 * u2 + u) * b0 + (-2 * u3 + 3 * u2) * v1 + d * (u3 - u2) * a1;
}

double maxDiff(const Vec3d& a, const Vec3d& b) {
    return std::max({std::fabs(a.x - b.x), std::fabs(a.y - b.y), std::fabs(a.z - b.z)});
}

/// A random set: nt tracks, rotation and translation key counts and times of their own (1 key in
/// some tracks), queries inside and up to two end intervals outside, times offset by `base`.
Set randomSet(std::size_t nt, std::size_t queries, double base, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> U(-1, 1), gap(0.05, 1.0);
    Set s;
    std::vector<Quat> rq = quatvk_test::randomQuats(nt * 40, seed + 1);
    std::size_t rqAt = 0;
    for (std::size_t j = 0; j < nt; ++j) {
        const std::size_t nr = j % 5 == 3 ? 1 : 2 + rng() % 30, ntr = j % 7 == 5 ? 1 : 2 + rng() % 30;
        double t = base + U(rng);
        for (std::size_t k = 0; k < nr; ++k, t += gap(rng)) {
            s.rt.push_back(t);
            s.keys.push_back(rq[rqAt++ % rq.size()]);
        }
        const double lo = s.rt[s.rko.back()], hi = s.rt.back();
        t = base + U(rng);
        for (std::size_t k = 0; k < ntr; ++k, t += gap(rng)) {
            s.tt.push_back(t);
            s.vals.push_back({float(5 * U(rng)), float(5 * U(rng)), float(5 * U(rng))});
            s.tin.push_back({float(U(rng)), float(U(rng)), float(U(rng))});
            s.tout.push_back({float(U(rng)), float(U(rng)), float(U(rng))});
        }
        s.rko.push_back(std::uint32_t(s.rt.size()));
        s.tko.push_back(std::uint32_t(s.tt.size()));
        const double tlo = std::min(lo, s.tt[s.tko[j]]), thi = std::max(hi, s.tt.back());
        const std::size_t nq = queries / nt + (j < queries % nt ? 1 : 0);
        std::uniform_real_distribution<double> Q(tlo - 2, thi + 2);
        for (std::size_t g = 0; g < nq; ++g)
            s.qt.push_back(g % 11 == 0 ? s.tt[s.tko[j] + g % (s.tko[j + 1] - s.tko[j])] : Q(rng));
        s.qoff.push_back(std::uint32_t(s.qt.size()));
    }
    for (auto& q : s.keys) s.keysd.push_back(quatvk_test::toD(q));
    for (auto& v : s.vals) s.valsd.push_back(d3(v));
    for (auto& v : s.tin) s.tind.push_back(d3(v));
    for (auto& v : s.tout) s.toutd.push_back(d3(v));
    return s;
}

}  // namespace

TEST_CASE("rigid tracks cpu: translations against closed forms, one key, on the keys, far outside, long clocks",
          "[cpu][tracks]") {
    for (double base : {0.0, 1e5}) {
        CAPTURE(base);
        // Track 0: three keys at base + 0, 1, 3; track 1: one key.
        const std::vector<double> tt{base, base + 1, base + 3, base + 7};
        const std::vector<Vec3d> v{{1, 2, 3}, {3, -2, 5}, {-1, 0, 1}, {9, 8, 7}};
        const std::vector<Vec3d> a{{0.5, 0, -1}, {1, 1, 0}, {-2, 0.5, 0}, {0, 0, 0}};
        const std::vector<Vec3d> b{{0, 1, 2}, {-1, 0.25, 1}, {0.5, 0.5, 0.5}, {0, 0, 0}};
        const std::vector<std::uint32_t> ko{0, 3, 4};
        const std::vector<double> qt{base - 0.0,  base + 0.25, base + 1, base + 2.5, base + 3,
                                     base + 1e-3, base - 0.5,  base + 4, base + 1e9, base - 1e9};
        const std::vector<std::uint32_t> qoff{0, 8, 10};  // queries 6, 7 of track 0 outside; 8, 9 of track 1
        quatvk::TranslationTracksd tracks{ko, tt, v, a, b};
        auto expect = [&](TranslationInterp mode, double t) -> Vec3d {
            std::size_t i = t < base + 1 ? 0 : 1;
            const double t0 = tt[i], t1 = tt[i + 1], d = t1 - t0, u = (t - t0) / d;
            if (mode == TranslationInterp::step) return u >= 1 ? v[i + 1] : v[i];
            if (mode == TranslationInterp::linear)
                return {(1 - u) * v[i].x + u * v[i + 1].x, (1 - u) * v[i].y + u * v[i + 1].y,
                        (1 - u) * v[i].z + u * v[i + 1].z};
            return {hermite(v[i].x, b[i].x, v[i + 1].x, a[i + 1].x, d, u),
                    hermite(v[i].y, b[i].y, v[i + 1].y, a[i + 1].y, d, u),
                    hermite(v[i].z, b[i].z, v[i + 1].z, a[i + 1].z, d, u)};
        };
        for (TranslationInterp mode :
             {TranslationInterp::linear, TranslationInterp::step, TranslationInterp::cubicspline}) {
            CAPTURE(quatvk::name(mode));
            // Inside the range, error mode: the first 6 queries of track 0 (track 1 queried inside only).
            const std::vector<std::uint32_t> qin{0, 6, 6};
            std::vector<Vec3d> out(6);
            cpu::sampleTranslationTracks<double>(tracks, qin, std::span(qt).first(6), out, mode);
            for (std::size_t g = 0; g < 6; ++g) {
                CAPTURE(g);
                CHECK(maxDiff(out[g], expect(mode, qt[g])) <= 1e-12 * (1 + std::fabs(base)));
            }
            // Exactly on the keys: the keys themselves, bit for bit.
            CHECK(std::memcmp(&out[0], &v[0], sizeof(Vec3d)) == 0);
            CHECK(std::memcmp(&out[2], &v[1], sizeof(Vec3d)) == 0);
            CHECK(std::memcmp(&out[4], &v[2], sizeof(Vec3d)) == 0);
            // Far outside: error names the translation channel, the track and the query.
            std::vector<Vec3d> all(qt.size());
            try {
                cpu::sampleTranslationTracks<double>(tracks, qoff, qt, all, mode);
                FAIL("no TrackRangeError");
            } catch (const quatvk::TrackRangeError& e) {
                CHECK(e.track == 0);
                CHECK(e.query == 6);
            }
            // clamp: the end keys; the one-key track is constant at any time.
            cpu::sampleTranslationTracks<double>(tracks, qoff, qt, all, mode, Extrapolate::clamp);
            CHECK(maxDiff(all[6], v[0]) == 0);
            CHECK(maxDiff(all[7], v[2]) == 0);
            CHECK(maxDiff(all[8], v[3]) == 0);
            CHECK(maxDiff(all[9], v[3]) == 0);
            // extend: the end interval's line (step: the end key).
            cpu::sampleTranslationTracks<double>(tracks, qoff, qt, all, mode, Extrapolate::extend);
            if (mode == TranslationInterp::step) {
                CHECK(maxDiff(all[6], v[0]) == 0);
                CHECK(maxDiff(all[7], v[2]) == 0);
            } else {
                const Vec3d lo{v[0].x - 0.5 * (v[1].x - v[0].x), v[0].y - 0.5 * (v[1].y - v[0].y),
                               v[0].z - 0.5 * (v[1].z - v[0].z)};
                const Vec3d hi{v[2].x + 0.5 * (v[2].x - v[1].x), v[2].y + 0.5 * (v[2].y - v[1].y),
                               v[2].z + 0.5 * (v[2].z - v[1].z)};
                CHECK(maxDiff(all[6], lo) <= 1e-12 * (1 + base));
                CHECK(maxDiff(all[7], hi) <= 1e-12 * (1 + base));
            }
            CHECK(maxDiff(all[8], v[3]) == 0);  // one key: constant, even at 1e9 s and with error
            CHECK(maxDiff(all[9], v[3]) == 0);
            // 1e9 s on track 0 is beyond extend's reach (65536 end intervals), except for step.
            const std::vector<std::uint32_t> qfar{0, 1, 1};
            const std::vector<double> far{base + 1e9};
            if (mode != TranslationInterp::step)
                CHECK_THROWS_WITH(cpu::sampleTranslationTracks<double>(tracks, qfar, far, std::span(all).first(1), mode,
                                                                       Extrapolate::extend),
                                  Catch::Contains("end intervals"));
            else
                CHECK_NOTHROW(cpu::sampleTranslationTracks<double>(tracks, qfar, far, std::span(all).first(1), mode,
                                                                   Extrapolate::extend));
        }
    }
    // NaN is an error everywhere; the message names the channel.
    const std::vector<double> tt{0, 1}, q{std::nan("")};
    const std::vector<Vec3d> v{{0, 0, 0}, {1, 1, 1}};
    const std::vector<std::uint32_t> ko{0, 2}, qo{0, 1};
    std::vector<Vec3d> o(1);
    CHECK_THROWS_WITH(
        cpu::sampleTranslationTracks<double>({ko, tt, v}, qo, q, o, TranslationInterp::linear, Extrapolate::clamp),
        Catch::Contains("NaN"));
    Set s = randomSet(3, 20, 0, 7);
    std::vector<Posed> poses(s.qt.size());
    CHECK_THROWS_WITH(cpu::sampleRigidTracks<double>(s.d(), s.qoff, s.qt, poses), Catch::Contains("channel"));
    // cubicspline without tangents, and channels of different track counts: InvalidArgument.
    s.tind.clear();
    CHECK_THROWS_WITH(
        cpu::sampleRigidTracks<double>(s.d(), s.qoff, s.qt, poses,
                                       {Interp::slerp, TranslationInterp::cubicspline, Extrapolate::clamp}),
        Catch::Contains("tangent"));
    s.tko.pop_back();
    CHECK_THROWS_AS(cpu::sampleRigidTracks<double>(s.d(), s.qoff, s.qt, poses,
                                                   {Interp::slerp, TranslationInterp::linear, Extrapolate::clamp}),
                    quatvk::InvalidArgument);
}

TEST_CASE("rigid tracks cpu: poses are the rotation sampler's quaternions and the translation sampler's vectors",
          "[cpu][tracks]") {
    const Set s = randomSet(6, 200, 600, 11);
    for (Interp r : {Interp::slerp, Interp::step, Interp::cubicspline})
        for (TranslationInterp t : {TranslationInterp::linear, TranslationInterp::cubicspline}) {
            std::vector<Posed> poses(s.qt.size());
            std::vector<Quatd> q(s.qt.size());
            std::vector<Vec3d> v(s.qt.size());
            const quatvk::RigidTracksd d = s.d();
            quatvk::KeyframeTracksd rot = d.rotation;
            rot.inTangents = s.keysd;  // tangents: the keys again (any numbers do)
            rot.outTangents = s.keysd;
            const quatvk::RigidTracksd both{rot, d.translation};
            cpu::sampleRigidTracks<double>(both, s.qoff, s.qt, poses, {r, t, Extrapolate::extend});
            cpu::sampleTracks<double>(rot, s.qoff, s.qt, q, quatvk::TrackOptions{r, Extrapolate::extend});
            cpu::sampleTranslationTracks<double>(d.translation, s.qoff, s.qt, v, t, Extrapolate::extend);
            for (std::size_t g = 0; g < q.size(); ++g) {
                REQUIRE(std::memcmp(&poses[g].q, &q[g], sizeof(Quatd)) == 0);
                REQUIRE(std::memcmp(&poses[g].t, &v[g], sizeof(Vec3d)) == 0);
            }
        }
}

TEST_CASE(
    "rigid tracks gpu: every translation mode and extrapolation vs the double reference, ragged tracks, "
    "rotations bit for bit the rotation sampler's, range errors, host-sampled tracks",
    "[gpu][tracks]") {
    auto& ctx = quatvk_test::gpu();
    for (double base : {0.0, 1e5}) {
        const Set s = randomSet(37, 1001, base, base == 0 ? 3 : 5);  // 1001 queries: not whole workgroups
        // Each kernel variant costs a pipeline compile: every mode at 0 s, linear with extend at 1e5 s.
        std::vector<std::pair<TranslationInterp, Extrapolate>> runs{{TranslationInterp::linear, Extrapolate::extend}};
        if (base == 0)
            runs = {{TranslationInterp::linear, Extrapolate::extend},
                    {TranslationInterp::step, Extrapolate::extend},
                    {TranslationInterp::cubicspline, Extrapolate::clamp},
                    {TranslationInterp::cubicspline, Extrapolate::extend}};
        for (const auto& [t, ex] : runs) {
            CAPTURE(base, quatvk::name(t), quatvk::name(ex));
            const RigidTrackOptions opt{Interp::slerp, t, ex};
            std::vector<Pose> got(s.qt.size());
            std::vector<Posed> ref(s.qt.size());
            quatvk::gpu::sampleRigidTracks(ctx, s.f(), s.qoff, s.qt, got, opt);
            cpu::sampleRigidTracks<double>(s.d(), s.qoff, s.qt, ref, opt);
            std::vector<Quat> rot(s.qt.size());
            quatvk::gpu::sampleTracks(ctx, s.f().rotation, s.qoff, s.qt, rot, quatvk::TrackOptions{Interp::slerp, ex});
            double worst = 0;
            for (std::size_t j = 0; j + 1 < s.qoff.size(); ++j) {
                const std::size_t k0 = s.tko[j], k1 = s.tko[j + 1];
                for (std::size_t g = s.qoff[j]; g < s.qoff[j + 1]; ++g) {
                    REQUIRE(std::memcmp(&got[g].q, &rot[g], sizeof(Quat)) == 0);
                    // The scale of the bound: the track's keys (d x tangents are below 1); extend: |u|.
                    double scale = 1, u = 1;
                    for (std::size_t k = k0; k < k1; ++k)
                        scale = std::max(
                            {scale, std::fabs(s.valsd[k].x), std::fabs(s.valsd[k].y), std::fabs(s.valsd[k].z)});
                    if (ex == Extrapolate::extend && k1 - k0 > 1) {
                        if (s.qt[g] < s.tt[k0]) u = 1 + (s.tt[k0] - s.qt[g]) / (s.tt[k0 + 1] - s.tt[k0]);
                        if (s.qt[g] > s.tt[k1 - 1]) u = 1 + (s.qt[g] - s.tt[k1 - 1]) / (s.tt[k1 - 1] - s.tt[k1 - 2]);
                    }
                    const double err = maxDiff(d3(got[g].t), ref[g].t) / (scale * u);
                    worst = std::max(worst, err);
                    if (err > 2e-6) {
                        CAPTURE(j, g, s.qt[g]);
                        REQUIRE(err <= 2e-6);
                    }
                }
            }
            INFO("worst " << worst);
            CHECK(worst <= 2e-6);
        }
        // Both kernel variants (texel loads, storage buffers) give the same bits.
        if (base == 0)
            for (TranslationInterp t : {TranslationInterp::linear, TranslationInterp::cubicspline}) {
                std::vector<Vec3> fast(s.qt.size()), plain(s.qt.size());
                const quatvk::TranslationTracks tr = s.f().translation;
                quatvk::ops::sampleTranslationTracksWith(ctx, quatvk::ops::SlerpPath::fast, tr, s.qoff, s.qt, fast, t,
                                                         Extrapolate::extend);
                quatvk::ops::sampleTranslationTracksWith(ctx, quatvk::ops::SlerpPath::plain, tr, s.qoff, s.qt, plain, t,
                                                         Extrapolate::extend);
                CHECK(std::memcmp(fast.data(), plain.data(), fast.size() * sizeof(Vec3)) == 0);
            }
        // Exactly on the translation keys (every 11th query): linear and step give the key itself.
        for (TranslationInterp t : {TranslationInterp::linear, TranslationInterp::step}) {
            std::vector<Pose> got(s.qt.size());
            quatvk::gpu::sampleRigidTracks(ctx, s.f(), s.qoff, s.qt, got, {Interp::slerp, t, Extrapolate::extend});
            for (std::size_t j = 0; j + 1 < s.qoff.size(); ++j)
                for (std::size_t g = s.qoff[j]; g < s.qoff[j + 1]; g += 11) {
                    const std::size_t n = s.tko[j + 1] - s.tko[j];
                    const Vec3& key = s.vals[s.tko[j] + (g - s.qoff[j]) % n];
                    CAPTURE(j, g);
                    CHECK(std::memcmp(&got[g].t, &key, sizeof(Vec3)) == 0);
                }
        }
    }
    // Range errors name the channel as the CPU reference does; NaN; a track sampled on the host.
    {
        const Set s = randomSet(5, 40, 0, 9);
        std::vector<Pose> got(s.qt.size());
        try {
            quatvk::gpu::sampleRigidTracks(ctx, s.f(), s.qoff, s.qt, got);
            FAIL("no TrackRangeError");
        } catch (const quatvk::TrackRangeError& e) {
            std::vector<Posed> ref(s.qt.size());
            try {
                cpu::sampleRigidTracks<double>(s.d(), s.qoff, s.qt, ref);
                FAIL("no CPU TrackRangeError");
            } catch (const quatvk::TrackRangeError& c) {
                CHECK(std::string(e.what()).find("channel") != std::string::npos);
                CHECK(e.track == c.track);
            }
        }
        // A translation track with keys 1e-31 s apart (beyond the device's pairs) is sampled on the host.
        const std::vector<std::uint32_t> ko{0, 2}, qo{0, 4};
        const std::vector<double> kt{0.0, 1e-31}, qt{0.0, 2.0, -1.0, 0.5e-31};
        const std::vector<Vec3> v{{1, 2, 3}, {5, 6, 7}};
        std::vector<Vec3> out(4);
        quatvk::gpu::sampleTranslationTracks(ctx, {ko, kt, v}, qo, qt, out, TranslationInterp::linear,
                                             Extrapolate::clamp);
        CHECK(maxDiff(d3(out[0]), d3(v[0])) == 0);
        CHECK(maxDiff(d3(out[1]), d3(v[1])) == 0);
        CHECK(maxDiff(d3(out[2]), d3(v[0])) == 0);
        CHECK(maxDiff(d3(out[3]), Vec3d{3, 4, 5}) <= 1e-6);
        const std::vector<double> nan{0.5, std::nan(""), 0.5, 0.5};
        CHECK_THROWS_WITH(quatvk::gpu::sampleTranslationTracks(ctx, {ko, kt, v}, qo, nan, out,
                                                               TranslationInterp::linear, Extrapolate::clamp),
                          Catch::Contains("query 1") && Catch::Contains("NaN"));
    }
}
