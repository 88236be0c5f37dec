// The tracks kernel's evenly-spaced guess (shaders/slerp_tracks.comp, EVEN): on tracks whose keys
// the host finds evenly spaced, the kernel guesses a query's key interval from its time before the
// binary search. The guess only narrows the search, so the kernel with it must give the bits of
// the kernel without it, for every sampler, extrapolation and kernel variant, on even tracks (long
// clock times, jitter, a dropped key, two and three keys, queries on keys and outside the range)
// mixed with irregular ones; and it must really run (a dispatch counter). The same for the bucket
// index (EVEN 2) on uneven tracks: spells of dropped keys, key times that are equal as the
// kernel's (hi, lo) pairs, single-key tracks, clustered keys, huge clock times, queries on keys,
// next to them and outside the range.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "ops/slerp_internal.hpp"
#include "quatvk/slerp.hpp"
#include "quatvk/tracks.hpp"
#include "support.hpp"
#include "vk/context.hpp"

using quatvk::Extrapolate;
using quatvk::Interp;
using quatvk::KeyframeTracks;
using quatvk::Quat;
using quatvk::TrackOptions;
using quatvk::ops::SlerpPath;

namespace {

struct Data {
    std::vector<std::uint32_t> koff{0}, qoff{0};
    std::vector<double> times, qt;
    std::vector<Quat> keys, tin, tout;
};

/// Appends one track with keys at times kt (random keys, seeded from the keys so far plus seed).
/// smooth: keys turning at most 0.5 rad from one to the next (a rotation spline's rate iteration
/// diverges on unrelated keys at uneven gaps, to rates and accelerations beyond float32).
void addKeys(Data& d, const std::vector<double>& kt, unsigned seed, bool smooth = false) {
    auto q = quatvk_test::randomQuats(kt.size(), unsigned(d.keys.size()) + seed);
    for (std::size_t k = 0; k < kt.size(); ++k) {
        d.times.push_back(kt[k]);
        if (smooth)
            q[k] = quatvk_test::toF(
                quatvk_test::axisAngle(0.3, 1.0, 0.2 * std::sin(0.1 * double(k)), 0.4 * std::sin(0.7 * double(k))));
        d.keys.push_back(q[k]);
        d.tin.push_back({0.1f, -0.2f, 0.05f, 0.3f});
        d.tout.push_back({-0.1f, 0.2f, 0.15f, -0.3f});
    }
    d.koff.push_back(std::uint32_t(d.keys.size()));
}

/// Tracks of several kinds; query times on keys, between keys and (outside = true) beyond both ends.
Data makeData(bool outside) {
    Data d;
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0, 1);
    auto track = [&](std::vector<double> kt, std::size_t nq) {
        addKeys(d, kt, 1);
        const double a = kt.front(), b = kt.back(), pad = outside ? 0.25 * (b - a) + 0.1 : 0.0;
        for (std::size_t i = 0; i < nq; ++i) d.qt.push_back(a - pad + (b - a + 2 * pad) * u(rng));
        for (double t : kt) d.qt.push_back(t);  // exactly on every key
        d.qoff.push_back(std::uint32_t(d.qt.size()));
    };
    auto even = [](std::size_t n, double t0, double dt) {
        std::vector<double> v(n);
        for (std::size_t k = 0; k < n; ++k) v[k] = t0 + dt * double(k);
        return v;
    };
    track(even(600, 0.0, 1.0 / 30), 3000);   // a fixed rate
    track(even(300, 1e5, 1.0 / 120), 2000);  // long clock times
    auto jit = even(400, 3.0, 0.01);
    for (std::size_t k = 1; k + 1 < jit.size(); ++k) jit[k] += 0.004 * (u(rng) - 0.5);  // jitter
    track(jit, 2000);
    auto drop = even(200, 0.0, 0.05);
    drop.erase(drop.begin() + 77);  // one dropped key: still within one place
    track(drop, 1500);
    track({0.0, 1.0}, 50);       // two keys (never flagged even)
    track({2.0, 2.5, 3.0}, 50);  // three keys
    std::vector<double> irr{0.0};
    for (int k = 0; k < 250; ++k) irr.push_back(irr.back() + 0.01 + 0.3 * u(rng) * u(rng));  // irregular
    track(irr, 2000);
    return d;
}

/// Uneven tracks for the bucket index (none of them evenly spaced, so every chunk takes EVEN 2).
Data makeUneven(bool outside, bool forSplines) {
    Data d;
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(0, 1);
    auto track = [&](const std::vector<double>& kt, std::vector<double> qt) {
        addKeys(d, kt, 3, forSplines);
        const double a = kt.front(), b = kt.back(), pad = outside ? 0.25 * (b - a) + 0.1 : 0.0;
        for (double t : kt) {  // on every key and next to it (within the range unless outside)
            qt.push_back(t);
            for (double e : {1e-9, 1e-6, 1e-3})
                for (double v : {t - e * (1 + std::abs(t) * 1e-3), t + e * (1 + std::abs(t) * 1e-3)})
                    if (outside || (v >= a && v <= b)) qt.push_back(v);
        }
        // Far out: 60,000 end intervals (extend reaches 65,536: kSlerpMaxT), or 1e9 s on a one-key track.
        const std::size_t nk = kt.size();
        const double farA = nk > 1 ? a - 6e4 * (kt[1] - kt[0]) : a - 1e9,
                     farB = nk > 1 ? b + 6e4 * (b - kt[nk - 2]) : b + 1e9;
        if (outside)
            for (double v : {farA, a - 1.0, b + 1.0, farB, std::nextafter(a, -1e300), std::nextafter(b, 1e300)})
                qt.push_back(v);
        for (double& v : qt) v = outside ? v : std::clamp(v, a, b);
        if (outside && nk > 1)  // within extend's reach: |u| <= 65536 end intervals (kSlerpMaxT)
            std::erase_if(qt, [&](double v) {
                const double u = v < a ? (a - v) / (kt[1] - kt[0]) : v > b ? (v - b) / (b - kt[nk - 2]) : 0.0;
                return u > 6e4;
            });
        std::shuffle(qt.begin(), qt.end(), rng);  // queries in any order within a track
        d.qt.insert(d.qt.end(), qt.begin(), qt.end());
        d.qoff.push_back(std::uint32_t(d.qt.size()));
    };
    auto grid = [&](double t0, double t1, std::size_t n) {
        std::vector<double> v(n);
        for (std::size_t i = 0; i < n; ++i) v[i] = t0 + (t1 - t0) * u(rng);
        return v;
    };
    // The demo's shape: 30 Hz keys with spells of 1..40 dropped ones, 240 Hz queries.
    for (int tr = 0; tr < 3; ++tr) {
        std::vector<double> kt, qt;
        for (int f = 0; f < 600; ++f) {
            if (f > 0 && f < 599 && u(rng) < 0.03) {
                f += int(u(rng) * 40);
                if (f >= 599) f = 598;
            }
            kt.push_back(double(f) / 30.0);
        }
        for (int i = 0; i <= 4800; ++i) qt.push_back(double(i) / 240.0 * (599.0 / 30.0) / 20.0);
        track(kt, qt);
    }
    if (!forSplines) {
        track({5.0}, {4.0, 5.0, 6.0});  // single keys
        track({-3.0}, {-3.0});
    }
    track({0.0, 1.0}, grid(0.0, 1.0, 100));  // two keys (no table)
    // Huge clock times with uneven gaps: the hi floats are coarse (ulp 256 s at 2e9 s, rebased
    // on the first key: ulp of the span), the lo floats carry the rest.
    {
        std::vector<double> kt{2e9};
        for (int k = 0; k < 400; ++k) kt.push_back(kt.back() + 0.01 + 3.0 * u(rng) * u(rng));
        track(kt, grid(kt.front(), kt.back(), 3000));
    }
    // A span of 1e7 s (hi floats with an ulp of 1 s near the end) and gaps of 1e-3 .. 1e5 s.
    {
        std::vector<double> kt{-5e6};
        // (splines: gaps of 0.1 .. 10 s; on gaps 1e8 times apart the rate iteration diverges)
        for (int k = 0; k < 300; ++k)
            kt.push_back(kt.back() + (forSplines ? std::pow(10.0, -1.0 + 2.0 * u(rng) * u(rng))
                                                 : std::pow(10.0, -3.0 + 8.0 * u(rng) * u(rng))));
        track(kt, grid(kt.front(), kt.back(), 3000));
    }
    // Key times equal as the kernel's pairs: clusters 3e-11 s apart (two doubles' ulps) up to
    // 2e5 s after the first key, where the pairs resolve ~2e-10 s, and queries on them.
    if (!forSplines) {
        std::vector<double> kt{0.0};
        for (int k = 0; k < 200; ++k) kt.push_back(kt.back() + (k % 10 == 0 ? 1e3 + 1e3 * u(rng) : 3e-11));
        track(kt, grid(kt.front(), kt.back(), 2000));
    }
    // Clustered: geometric gaps (most keys in the first bucket, one per bucket at the end).
    {
        std::vector<double> kt;
        for (int k = 0; k < 60; ++k) kt.push_back(7.0 + std::pow(1.4, double(k)) * 1e-6);
        track(kt, grid(kt.front(), kt.back(), 2000));
    }
    // Keys on bucket boundaries and one float below them: 81 keys over 40 s make buckets of
    // 0.25 s (host/src/ops/track_tables.cpp, bucketTable), so the integers start buckets; a bucket off by
    // one float anywhere shows here.
    {
        std::vector<double> kt{1000.0};
        for (int j = 1; j <= 40; ++j) {
            kt.push_back(1000.0 + double(std::nextafter(float(j), 0.0f)));
            kt.push_back(1000.0 + double(j));
        }
        std::vector<double> qt = grid(kt.front(), kt.back(), 500);
        for (int j = 1; j <= 160; ++j) {  // every bucket boundary and the floats next to it
            const float b = float(j) * 0.25f;
            for (float v : {std::nextafter(b, 0.0f), b, std::nextafter(b, 1e30f)}) qt.push_back(1000.0 + double(v));
        }
        track(kt, qt);
    }
    // Few keys, random gaps.
    track({1.0, 1.5, 4.0}, grid(1.0, 4.0, 200));
    track({0.0, 0.001, 0.0015, 100.0, 100.5}, grid(0.0, 100.5, 500));
    return d;
}

std::vector<Quat> run(bool guess, const Data& d, TrackOptions o, SlerpPath path, std::uint64_t& guessDispatches,
                      std::uint64_t* bucketDispatches = nullptr) {
    quatvk::Context ctx = quatvk_test::makeContext({});
    quatvk::detail::implOf(ctx).tuning.trackGuess = guess;
    KeyframeTracks tr{d.koff, d.times, d.keys};
    if (o.interp == Interp::cubicspline) {
        tr.inTangents = d.tin;
        tr.outTangents = d.tout;
    }
    std::vector<Quat> out(d.qt.size());
    quatvk::ops::sampleTracksWith(ctx, path, tr, d.qoff, d.qt, out, o);
    guessDispatches = quatvk::detail::implOf(ctx).counters.trackGuessDispatches.load();
    if (bucketDispatches) *bucketDispatches = quatvk::detail::implOf(ctx).counters.trackBucketDispatches.load();
    return out;
}

/// The splines of d's tracks (fitted in double on the host).
quatvk::RotationSplines splinesOf(const Data& d) {
    std::vector<quatvk::Quatd> kd(d.keys.size());
    for (std::size_t i = 0; i < kd.size(); ++i) kd[i] = {d.keys[i].x, d.keys[i].y, d.keys[i].z, d.keys[i].w};
    return quatvk::cpu::fitRotationSplines(quatvk::KeyframeTracksd{d.koff, d.times, kd});
}

/// sampleSplinesWith with the key-search shortcuts on and off (Context::Impl::trackGuess): the
/// shortcut's dispatches (`counter`) ran only with it on, and orientations, rates and
/// accelerations are the same bits.
void checkSplinesSameBits(const Data& d, const quatvk::RotationSplines& s, SlerpPath path, Extrapolate ex,
                          std::atomic<std::uint64_t> quatvk::Context::Impl::Counters::*counter) {
    std::vector<Quat> out[2];
    std::vector<quatvk::Vec3> rate[2], acc[2];
    std::uint64_t dispatches[2];
    for (int g = 0; g < 2; ++g) {
        quatvk::Context ctx = quatvk_test::makeContext({});
        quatvk::detail::implOf(ctx).tuning.trackGuess = g == 0;
        out[g].resize(d.qt.size());
        rate[g].resize(d.qt.size());
        acc[g].resize(d.qt.size());
        quatvk::ops::sampleSplinesWith(ctx, path, s, d.qoff, d.qt, out[g], rate[g], acc[g], ex);
        dispatches[g] = (quatvk::detail::implOf(ctx).counters.*counter).load();
    }
    CHECK(dispatches[0] > 0);
    CHECK(dispatches[1] == 0);
    CHECK(std::memcmp(out[0].data(), out[1].data(), out[0].size() * sizeof(Quat)) == 0);
    CHECK(std::memcmp(rate[0].data(), rate[1].data(), rate[0].size() * sizeof(quatvk::Vec3)) == 0);
    CHECK(std::memcmp(acc[0].data(), acc[1].data(), acc[0].size() * sizeof(quatvk::Vec3)) == 0);
}

}  // namespace

TEST_CASE("tracks gpu: the evenly-spaced guess gives the bits of the plain search, every sampler, both kernels",
          "[gpu][slerp][tracks]") {
    for (Extrapolate ex : {Extrapolate::error, Extrapolate::clamp, Extrapolate::extend}) {
        const Data d = makeData(ex != Extrapolate::error);
        for (Interp in : {Interp::slerp, Interp::nlerp, Interp::step, Interp::cubicspline})
            for (SlerpPath path : {SlerpPath::fast, SlerpPath::plain}) {
                INFO("interp " << int(in) << " extrapolate " << int(ex) << " path " << int(path));
                std::uint64_t with = 0, without = 0;
                const auto a = run(true, d, {in, ex}, path, with);
                const auto b = run(false, d, {in, ex}, path, without);
                CHECK(with > 0);  // the guess kernel ran (most queries are on even tracks)
                CHECK(without == 0);
                REQUIRE(a.size() == b.size());
                CHECK(std::memcmp(a.data(), b.data(), a.size() * sizeof(Quat)) == 0);
            }
    }
}

TEST_CASE("tracks gpu: rotation splines with the evenly-spaced guess give the bits without it, rates too",
          "[gpu][slerp][tracks]") {
    const Data d = makeData(true);
    const quatvk::RotationSplines s = splinesOf(d);
    for (SlerpPath path : {SlerpPath::fast, SlerpPath::plain})
        checkSplinesSameBits(d, s, path, Extrapolate::extend, &quatvk::Context::Impl::Counters::trackGuessDispatches);
}

TEST_CASE(
    "tracks gpu: the bucket index gives the bits of the plain search on uneven tracks, every sampler, both kernels",
    "[gpu][slerp][tracks]") {
    for (Extrapolate ex : {Extrapolate::error, Extrapolate::clamp, Extrapolate::extend}) {
        const Data d = makeUneven(ex != Extrapolate::error, false);
        // The data has keys that are one and the same (hi, lo) pair to the kernel.
        std::size_t samePairs = 0;
        for (std::size_t j = 0; j + 1 < d.koff.size(); ++j)
            for (std::size_t k = d.koff[j] + 1; k < d.koff[j + 1]; ++k) {
                const double base = d.times[d.koff[j]], x = d.times[k] - base, y = d.times[k - 1] - base;
                samePairs += float(x) == float(y) && float(x - double(float(x))) == float(y - double(float(y)));
            }
        CHECK(samePairs > 0);
        for (Interp in : {Interp::slerp, Interp::nlerp, Interp::step, Interp::cubicspline})
            for (SlerpPath path : {SlerpPath::fast, SlerpPath::plain}) {
                INFO("interp " << int(in) << " extrapolate " << int(ex) << " path " << int(path));
                std::uint64_t guessWith = 0, guessWithout = 0, with = 0, without = 0;
                const auto a = run(true, d, {in, ex}, path, guessWith, &with);
                const auto b = run(false, d, {in, ex}, path, guessWithout, &without);
                CHECK(with > 0);  // the bucket kernel ran
                CHECK(guessWith == 0);
                CHECK(without == 0);
                REQUIRE(a.size() == b.size());
                std::size_t differ = 0, first = a.size();
                for (std::size_t i = 0; i < a.size(); ++i)
                    if (std::memcmp(&a[i], &b[i], sizeof(Quat)) != 0) {
                        ++differ;
                        first = std::min(first, i);
                    }
                INFO(differ << " queries differ, the first " << first << " (time "
                            << (first < a.size() ? d.qt[first] : 0.0) << ")");
                CHECK(differ == 0);
            }
    }
}

TEST_CASE("tracks gpu: rotation splines with the bucket index give the bits without it on uneven tracks, rates too",
          "[gpu][slerp][tracks]") {
    for (Extrapolate ex : {Extrapolate::clamp, Extrapolate::extend}) {
        const Data d = makeUneven(true, true);
        const quatvk::RotationSplines s = splinesOf(d);
        for (SlerpPath path : {SlerpPath::fast, SlerpPath::plain}) {
            INFO("extrapolate " << int(ex) << " path " << int(path));
            checkSplinesSameBits(d, s, path, ex, &quatvk::Context::Impl::Counters::trackBucketDispatches);
        }
    }
}

TEST_CASE("tracks gpu: the bucket index with results imported per chunk, split tracks, many chunks a batch, and staged",
          "[gpu][slerp][tracks]") {
    const Data d = makeUneven(true, false);
    const TrackOptions o{Interp::slerp, Extrapolate::extend};
    std::uint64_t g = 0;
    const auto ref = run(false, d, o, SlerpPath::plain, g);  // the plain search, default limits
    for (const char* name : {"direct", "staged"}) {
        quatvk::ContextOptions opt =
            std::string(name) == "staged" ? quatvk_test::contextOptions("staged") : quatvk::ContextOptions{};
        opt.maxBindingBytes = 16384;  // 1024 keys or queries a dispatch: the 4801-query tracks are split
        opt.maxBatchBytes = 256 * 1024;
        for (SlerpPath path : {SlerpPath::fast, SlerpPath::plain}) {
            // The bucket tables built by the kernel (mode 2) or by the host, two of the four runs each.
            const bool tablesOnDevice = (path == SlerpPath::fast) == (std::string(name) == "direct");
            INFO(name << " path " << int(path) << " tables on the device " << tablesOnDevice);
            quatvk::Context ctx = quatvk_test::makeContext(opt);
            quatvk::detail::implOf(ctx).tuning.trackTablesOnDevice = tablesOnDevice;
            quatvk::detail::implOf(ctx).tuning.importMinBytes =
                0;  // every chunk's results written in place where it can be
            KeyframeTracks tr{d.koff, d.times, d.keys};
            std::vector<Quat> out(d.qt.size());
            quatvk::ops::sampleTracksWith(ctx, path, tr, d.qoff, d.qt, out, o);
            CHECK(quatvk::detail::implOf(ctx).counters.trackBucketDispatches.load() > 1);
            if (tablesOnDevice) CHECK(quatvk::detail::implOf(ctx).counters.trackTableDispatches.load() > 1);
            else CHECK(quatvk::detail::implOf(ctx).counters.trackTableDispatches.load() == 0);
            if (std::string(name) == "direct" && quatvk::detail::implOf(ctx).dev.hostImport)
                CHECK(quatvk::detail::implOf(ctx).counters.outputImports.load() > 1);
            CHECK(std::memcmp(out.data(), ref.data(), out.size() * sizeof(Quat)) == 0);
        }
    }
}

TEST_CASE("tracks and slerp gpu: results that alias an input are read back, not written in place",
          "[gpu][slerp][tracks]") {
    // Tracks: out over the keys themselves (as many queries as keys).
    const Data d = makeUneven(false, false);
    std::vector<double> qt(d.keys.size());
    std::vector<std::uint32_t> qoff(d.koff.size());
    for (std::size_t j = 0; j + 1 < d.koff.size(); ++j) {
        qoff[j + 1] = d.koff[j + 1];
        for (std::size_t k = d.koff[j]; k < d.koff[j + 1]; ++k)  // midway to the next key, or on the last
            qt[k] = k + 1 < d.koff[j + 1] ? 0.5 * (d.times[k] + d.times[k + 1]) : d.times[k];
    }
    quatvk::Context ctx = quatvk_test::makeContext({});
    quatvk::detail::implOf(ctx).tuning.importMinBytes = 0;
    const TrackOptions o{Interp::slerp, Extrapolate::error};
    std::vector<Quat> expect(qt.size()), buf = d.keys;
    quatvk::ops::sampleTracksWith(ctx, SlerpPath::plain, KeyframeTracks{d.koff, d.times, d.keys}, qoff, qt, expect, o);
    quatvk::ops::sampleTracksWith(ctx, SlerpPath::plain, KeyframeTracks{d.koff, d.times, buf}, qoff, qt, buf, o);
    CHECK(std::memcmp(buf.data(), expect.data(), buf.size() * sizeof(Quat)) == 0);
    // SLERP pairs: out one element past q0 (each result overwrites the next pair's q0).
    const std::size_t n = 20000;
    std::vector<Quat> q = quatvk_test::randomQuats(n + 1, 5), q1 = quatvk_test::randomQuats(n, 6), ref(n);
    std::vector<float> t(n);
    for (std::size_t i = 0; i < n; ++i) t[i] = float(i % 97) / 96.0f;
    for (SlerpPath path : {SlerpPath::fast, SlerpPath::plain}) {
        INFO("path " << int(path));
        std::vector<Quat> a = q;
        quatvk::ops::slerpPairs(ctx, path, false, std::span<const Quat>(a.data(), n), q1, t, ref);
        quatvk::ops::slerpPairs(ctx, path, false, std::span<const Quat>(a.data(), n), q1, t,
                                std::span<Quat>(a.data() + 1, n));
        CHECK(std::memcmp(a.data() + 1, ref.data(), n * sizeof(Quat)) == 0);
    }
}
