// The tracks kernel's evenly-spaced guess (shaders/slerp_tracks.comp, EVEN): on tracks whose keys
// the host finds evenly spaced, the kernel guesses a query's key interval from its time before the
// binary search. The guess only narrows the search, so the kernel with it must give the bits of
// the kernel without it, for every sampler, extrapolation and kernel variant, on even tracks (long
// clock times, jitter, a dropped key, two and three keys, queries on keys and outside the range)
// mixed with irregular ones; and it must really run (a dispatch counter).
#include <catch2/catch.hpp>

#include <cstring>
#include <random>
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
using quatvk::detail::SlerpPath;

namespace {

struct Data {
    std::vector<std::uint32_t> koff{0}, qoff{0};
    std::vector<double> times, qt;
    std::vector<Quat> keys, tin, tout;
};

/// Tracks of several kinds; query times on keys, between keys and (outside = true) beyond both ends.
Data makeData(bool outside) {
    Data d;
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0, 1);
    auto track = [&](std::vector<double> kt, std::size_t nq) {
        auto q = quatvk_test::randomQuats(kt.size(), unsigned(d.keys.size() + 1));
        for (std::size_t k = 0; k < kt.size(); ++k) {
            d.times.push_back(kt[k]);
            d.keys.push_back(q[k]);
            d.tin.push_back({0.1f, -0.2f, 0.05f, 0.3f});
            d.tout.push_back({-0.1f, 0.2f, 0.15f, -0.3f});
        }
        d.koff.push_back(std::uint32_t(d.keys.size()));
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
    track(even(600, 0.0, 1.0 / 30), 3000);           // a fixed rate
    track(even(300, 1e5, 1.0 / 120), 2000);          // long clock times
    auto jit = even(400, 3.0, 0.01);
    for (std::size_t k = 1; k + 1 < jit.size(); ++k) jit[k] += 0.004 * (u(rng) - 0.5);  // jitter
    track(jit, 2000);
    auto drop = even(200, 0.0, 0.05);
    drop.erase(drop.begin() + 77);                   // one dropped key: still within one place
    track(drop, 1500);
    track({0.0, 1.0}, 50);                           // two keys (never flagged even)
    track({2.0, 2.5, 3.0}, 50);                      // three keys
    std::vector<double> irr{0.0};
    for (int k = 0; k < 250; ++k) irr.push_back(irr.back() + 0.01 + 0.3 * u(rng) * u(rng));  // irregular
    track(irr, 2000);
    return d;
}

std::vector<Quat> run(bool guess, const Data& d, TrackOptions o, SlerpPath path, std::uint64_t& guessDispatches) {
    quatvk::Context ctx = quatvk_test::makeContext({});
    ctx.impl().trackGuess = guess;
    KeyframeTracks tr{d.koff, d.times, d.keys};
    if (o.interp == Interp::cubicspline) {
        tr.inTangents = d.tin;
        tr.outTangents = d.tout;
    }
    std::vector<Quat> out(d.qt.size());
    quatvk::detail::sampleTracksWith(ctx, path, tr, d.qoff, d.qt, out, o);
    guessDispatches = ctx.impl().trackGuessDispatches.load();
    return out;
}

}  // namespace

TEST_CASE("tracks gpu: the evenly-spaced guess gives the bits of the plain search, every sampler, both kernels", "[gpu][slerp][tracks]") {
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

TEST_CASE("tracks gpu: rotation splines with the evenly-spaced guess give the bits without it, rates too", "[gpu][slerp][tracks]") {
    const Data d = makeData(true);
    std::vector<quatvk::Quatd> kd(d.keys.size());
    for (std::size_t i = 0; i < kd.size(); ++i) kd[i] = {d.keys[i].x, d.keys[i].y, d.keys[i].z, d.keys[i].w};
    const quatvk::RotationSplines s = quatvk::cpu::fitRotationSplines(quatvk::KeyframeTracksd{d.koff, d.times, kd});
    for (SlerpPath path : {SlerpPath::fast, SlerpPath::plain}) {
        std::vector<Quat> out[2];
        std::vector<quatvk::Vec3> rate[2], acc[2];
        std::uint64_t dispatches[2];
        for (int g = 0; g < 2; ++g) {
            quatvk::Context ctx = quatvk_test::makeContext({});
            ctx.impl().trackGuess = g == 0;
            out[g].resize(d.qt.size());
            rate[g].resize(d.qt.size());
            acc[g].resize(d.qt.size());
            quatvk::detail::sampleSplinesWith(ctx, path, s, d.qoff, d.qt, out[g], rate[g], acc[g], Extrapolate::extend);
            dispatches[g] = ctx.impl().trackGuessDispatches.load();
        }
        CHECK(dispatches[0] > 0);
        CHECK(dispatches[1] == 0);
        CHECK(std::memcmp(out[0].data(), out[1].data(), out[0].size() * sizeof(Quat)) == 0);
        CHECK(std::memcmp(rate[0].data(), rate[1].data(), rate[0].size() * sizeof(quatvk::Vec3)) == 0);
        CHECK(std::memcmp(acc[0].data(), acc[1].data(), acc[0].size() * sizeof(quatvk::Vec3)) == 0);
    }
}
