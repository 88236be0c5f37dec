// Keyframe tracks: every sampler mode (slerp, nlerp, step, cubicspline) and
// extrapolation (error, clamp, extend) against closed forms and the CPU reference; GPU (both kernel
// variants) against the CPU reference on ragged tracks of 1..1000 keys; long takes (offsets 0,
// 600 and 1e5 s) and rotation splines against scipy's fixtures (tests/fixtures/gen_tracks.py).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "io/table.hpp"
#include "ops/slerp_internal.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/slerp.hpp"
#include "quatvk/tracks.hpp"
#include "support.hpp"
#include "vk/vk.hpp"

using quatvk::Extrapolate;
using quatvk::Interp;
using quatvk::KeyframeTracks;
using quatvk::KeyframeTracksd;
using quatvk::Quat;
using quatvk::Quatd;
using quatvk::TrackOptions;
using quatvk::Vec3d;
using quatvk_test::axisAngle;
using quatvk_test::toD;
using quatvk_test::toF;
namespace cpu = quatvk::cpu;
using quatvk::ops::SlerpPath;

namespace {

using quatvk_test::kPi;

double maxDiff(const Quatd& a, const Quatd& b) {
    return std::max({std::fabs(a.x - b.x), std::fabs(a.y - b.y), std::fabs(a.z - b.z), std::fabs(a.w - b.w)});
}

Quatd unit(const Quatd& q) {
    double n = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
    return {q.x / n, q.y / n, q.z / n, q.w / n};
}

/// Angle (rad) between the rotations of a and b (either sign).
double angleBetween(const Quatd& a0, const Quatd& b0) {
    Quatd a = unit(a0), b = unit(b0);
    if (a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w < 0) b = {-b.x, -b.y, -b.z, -b.w};
    Quatd d{a.x - b.x, a.y - b.y, a.z - b.z, a.w - b.w}, s{a.x + b.x, a.y + b.y, a.z + b.z, a.w + b.w};
    return 2 * std::atan2(std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z + d.w * d.w),
                          std::sqrt(s.x * s.x + s.y * s.y + s.z * s.z + s.w * s.w));
}

/// Tracks with tangents, float keys, double times.
struct Tracks {
    std::vector<std::uint32_t> koff{0}, qoff{0};
    std::vector<double> times, qt;
    std::vector<Quat> keys, tin, tout;
    void add(const std::vector<double>& t, const std::vector<Quatd>& k, const std::vector<double>& q,
             const std::vector<Quatd>& a = {}, const std::vector<Quatd>& b = {}) {
        for (std::size_t i = 0; i < t.size(); ++i) {
            times.push_back(t[i]);
            keys.push_back(toF(k[i]));
            tin.push_back(a.empty() ? Quat{0, 0, 0, 0} : toF(a[i]));
            tout.push_back(b.empty() ? Quat{0, 0, 0, 0} : toF(b[i]));
        }
        koff.push_back(std::uint32_t(keys.size()));
        qt.insert(qt.end(), q.begin(), q.end());
        qoff.push_back(std::uint32_t(qt.size()));
    }
    KeyframeTracks view() const { return {koff, times, keys, tin, tout}; }
    std::vector<Quatd> reference(TrackOptions o) const {
        auto d = [](const std::vector<Quat>& v) {
            std::vector<Quatd> r(v.size());
            for (std::size_t i = 0; i < v.size(); ++i) r[i] = toD(v[i]);
            return r;
        };
        std::vector<Quatd> kd = d(keys), ad = d(tin), bd = d(tout), out(qt.size());
        cpu::sampleTracks<double>(KeyframeTracksd{koff, times, kd, ad, bd}, qoff, qt, out, o);
        return out;
    }
    std::vector<Quat> gpu(quatvk::Context& ctx, SlerpPath p, TrackOptions o) const {
        std::vector<Quat> out(qt.size());
        quatvk::ops::sampleTracksWith(ctx, p, view(), qoff, qt, out, o);
        return out;
    }
};

/// Ragged tracks of 1..maxKeys keys (times from `offset`), queries inside and (outside) up to one
/// end interval beyond the range; tangents small random quaternions.
Tracks ragged(std::size_t tracks, int maxKeys, int maxQueries, unsigned seed, bool outside, double offset,
              int minKeys = 1, double minGap = 0.001, double maxAngle = 2.0) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    Tracks tr;
    for (std::size_t j = 0; j < tracks; ++j) {
        const int nk = std::max(minKeys, 1 + int(u(rng) * maxKeys) % maxKeys);
        const int nq = int(u(rng) * (maxQueries + 1)) % (maxQueries + 1);
        std::vector<double> t;
        std::vector<Quatd> k, a, b;
        double x = offset + 20 * u(rng);
        Quatd q = quatvk_test::randomQuatsd(1, unsigned(rng()))[0];
        for (int i = 0; i < nk; ++i) {
            t.push_back(x);
            k.push_back(q);
            a.push_back({0.2 * (u(rng) - 0.5), 0.2 * (u(rng) - 0.5), 0.2 * (u(rng) - 0.5), 0.2 * (u(rng) - 0.5)});
            b.push_back({0.2 * (u(rng) - 0.5), 0.2 * (u(rng) - 0.5), 0.2 * (u(rng) - 0.5), 0.2 * (u(rng) - 0.5)});
            x += minGap + 0.5 * u(rng);
            Quatd step = axisAngle(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5, maxAngle * u(rng));
            q = quatvk_test::toD(toF(Quatd{q.w * step.x + q.x * step.w + q.y * step.z - q.z * step.y,
                                           q.w * step.y - q.x * step.z + q.y * step.w + q.z * step.x,
                                           q.w * step.z + q.x * step.y - q.y * step.x + q.z * step.w,
                                           q.w * step.w - q.x * step.x - q.y * step.y - q.z * step.z}));
        }
        std::vector<double> qs;
        const double ta = t.front(), tb = t.back(), ga = nk > 1 ? t[1] - ta : 1, gb = nk > 1 ? tb - t[t.size() - 2] : 1;
        for (int i = 0; i < nq; ++i) {
            double r = u(rng);
            if (r < 0.15) qs.push_back(t[std::size_t(u(rng) * nk) % std::size_t(nk)]);
            else if (outside && r > 0.9) qs.push_back(r > 0.95 ? ta - ga * u(rng) : tb + gb * u(rng));
            else qs.push_back(ta + (tb - ta) * u(rng));
        }
        tr.add(t, k, qs, a, b);
    }
    return tr;
}

double worst(const std::vector<Quat>& got, const std::vector<Quatd>& ref) {
    double w = 0;
    for (std::size_t i = 0; i < got.size(); ++i) {
        double e = maxDiff(toD(got[i]), ref[i]);
        if (!(e <= w)) w = e;
    }
    return w;
}

quatvk::cli::Table fixture(const std::string& name) {
    return quatvk::cli::readTable(std::string(QUATVK_SOURCE_DIR) + "/tests/fixtures/" + name, {{}, false, false, name});
}

const TrackOptions kAllModes[] = {
    {Interp::slerp, Extrapolate::error},       {Interp::slerp, Extrapolate::clamp},
    {Interp::slerp, Extrapolate::extend},      {Interp::nlerp, Extrapolate::error},
    {Interp::nlerp, Extrapolate::clamp},       {Interp::nlerp, Extrapolate::extend},
    {Interp::step, Extrapolate::error},        {Interp::step, Extrapolate::clamp},
    {Interp::step, Extrapolate::extend},       {Interp::cubicspline, Extrapolate::error},
    {Interp::cubicspline, Extrapolate::clamp}, {Interp::cubicspline, Extrapolate::extend},
};

}  // namespace

TEST_CASE("tracks cpu: step, nlerp, cubicspline and extend against closed forms", "[cpu][tracks]") {
    // Rotations about z by 0, 90, 180 degrees at times 10, 11, 13.
    const std::vector<double> t{10, 11, 13};
    const std::vector<Quatd> k{axisAngle(0, 0, 1, 0), axisAngle(0, 0, 1, kPi / 2), axisAngle(0, 0, 1, kPi)};
    const std::vector<double> q{10, 10.5, 11, 12.999, 13, 9, 14};
    Tracks tr;
    tr.add(t, k, q);
    // STEP: the key at or before; exact.
    auto s = tr.reference({Interp::step, Extrapolate::clamp});
    const std::size_t stepKey[] = {0, 0, 1, 1, 2, 0, 2};
    for (std::size_t i = 0; i < q.size(); ++i) CHECK(maxDiff(s[i], unit(toD(tr.keys[stepKey[i]]))) < 1e-15);
    CHECK(maxDiff(tr.reference({Interp::step, Extrapolate::extend})[6], unit(toD(tr.keys[2]))) < 1e-15);  // step holds
    // LINEAR (slerp) at key times gives the keys; between them constant speed.
    auto l = tr.reference({Interp::slerp, Extrapolate::extend});
    CHECK(maxDiff(l[0], unit(toD(tr.keys[0]))) < 1e-15);
    CHECK(maxDiff(l[2], unit(toD(tr.keys[1]))) < 1e-15);
    CHECK(maxDiff(l[1], axisAngle(0, 0, 1, kPi / 4)) < 1e-7);
    // extend: the first interval's 90 deg/s continued back 1 s, the last's 45 deg/s forward 1 s.
    CHECK(angleBetween(l[5], axisAngle(0, 0, 1, -kPi / 2)) < 1e-7);
    CHECK(angleBetween(l[6], axisAngle(0, 0, 1, kPi + kPi / 4)) < 1e-7);
    auto c = tr.reference({Interp::slerp, Extrapolate::clamp});
    CHECK(maxDiff(c[5], unit(toD(tr.keys[0]))) < 1e-15);
    // NLERP: equals SLERP at the midpoint, differs in between (not constant speed).
    auto n = tr.reference({Interp::nlerp, Extrapolate::clamp});
    Tracks mid;
    mid.add(t, k, {10.5, 10.25});
    auto nm = mid.reference({Interp::nlerp, Extrapolate::error}), sm = mid.reference({});
    CHECK(maxDiff(nm[0], sm[0]) < 1e-15);
    CHECK(maxDiff(nm[1], sm[1]) > 1e-3);
    CHECK(maxDiff(n[2], unit(toD(tr.keys[1]))) < 1e-15);
    CHECK_THROWS_AS(tr.reference({Interp::nlerp, Extrapolate::error}), quatvk::TrackRangeError);
    // CUBICSPLINE with zero tangents: the keys at key times (normalised), and smoothstep weights
    // in between: p(u) = (1 - h) v0 + h v1 with h = 3u^2 - 2u^3.
    Tracks z;
    z.add(t, k, {10, 11, 13, 10.3});  // tangents zero
    auto zc = z.reference({Interp::cubicspline, Extrapolate::error});
    for (int i = 0; i < 3; ++i) CHECK(maxDiff(zc[std::size_t(i)], unit(toD(z.keys[std::size_t(i)]))) < 1e-15);
    {
        const double u = 0.3, h = 3 * u * u - 2 * u * u * u;
        Quatd a = toD(z.keys[0]), b = toD(z.keys[1]);
        CHECK(maxDiff(zc[3], unit({(1 - h) * a.x + h * b.x, (1 - h) * a.y + h * b.y, (1 - h) * a.z + h * b.z,
                                   (1 - h) * a.w + h * b.w})) < 1e-15);
    }
    // CUBICSPLINE with tangents, the glTF formula written out (interval length d = 2 scales them).
    Tracks g;
    const std::vector<Quatd> a{{0.1, 0, 0, 0}, {0, 0.2, 0, 0.1}, {0, 0, 0.3, 0}},
        b{{0, 0.1, 0, 0}, {0.2, 0, 0.1, 0}, {0, 0, 0, 0.3}};
    g.add(t, k, {12.5}, a, b);
    {
        const double u = 0.75, d = 2, u2 = u * u, u3 = u2 * u;
        const Quatd v0 = toD(g.keys[1]), v1 = toD(g.keys[2]), b0 = toD(g.tout[1]), a1 = toD(g.tin[2]);
        auto f = [&](double x0, double y0, double x1, double y1) {
            return (2 * u3 - 3 * u2 + 1) * x0 + d * (u3 - 2 * u2 + u) * y0 + (-2 * u3 + 3 * u2) * x1 +
                   d * (u3 - u2) * y1;
        };
        Quatd want = unit({f(v0.x, b0.x, v1.x, a1.x), f(v0.y, b0.y, v1.y, a1.y), f(v0.z, b0.z, v1.z, a1.z),
                           f(v0.w, b0.w, v1.w, a1.w)});
        CHECK(maxDiff(g.reference({Interp::cubicspline, Extrapolate::error})[0], want) < 1e-15);
    }
    // Missing tangents are an argument error naming them.
    std::vector<Quat> out(1);
    std::vector<std::uint32_t> ko{0, 3}, qo{0, 1};
    std::vector<double> qq{11};
    CHECK_THROWS_WITH(
        cpu::sampleTracks<float>(KeyframeTracks{ko, tr.times, tr.keys}, qo, qq, out, {Interp::cubicspline}),
        Catch::Contains("in- and one out-tangent"));
    // The old bool overload still means clamp.
    std::vector<Quat> o1(q.size()), o2(q.size());
    cpu::sampleTracks<float>(tr.view(), tr.qoff, tr.qt, o1, true);
    cpu::sampleTracks<float>(tr.view(), tr.qoff, tr.qt, o2, TrackOptions{Interp::slerp, Extrapolate::clamp});
    CHECK(std::memcmp(o1.data(), o2.data(), o1.size() * sizeof(Quat)) == 0);
}

TEST_CASE("tracks gpu: every mode and extrapolation vs the CPU reference, ragged tracks of 1..1000 keys, both kernels",
          "[gpu][tracks]") {
    auto& ctx = quatvk_test::gpu();
    for (const TrackOptions& o : kAllModes) {
        const bool outside = o.extrapolate != Extrapolate::error;
        Tracks tr = ragged(120, 60, 30, 11 + unsigned(o.interp) * 3 + unsigned(o.extrapolate), outside, 600);
        Tracks big = ragged(3, 1000, 400, 5, outside, 1e5, 1000);  // 1000 keys each
        const double tol =
            o.interp == Interp::cubicspline || o.extrapolate == Extrapolate::extend ? 2e-6 : quatvk::kSlerpTol;
        for (SlerpPath p : {SlerpPath::fast, SlerpPath::plain}) {
            INFO(quatvk::name(o.interp) << " / " << quatvk::name(o.extrapolate)
                                        << (p == SlerpPath::fast ? " fast" : " plain"));
            CHECK(worst(tr.gpu(ctx, p, o), tr.reference(o)) <= tol);
            CHECK(worst(big.gpu(ctx, p, o), big.reference(o)) <= tol);
        }
    }
    // Out of range with error: the first bad query, with its double time.
    Tracks e = ragged(50, 10, 10, 3, false, 600, 2);
    std::size_t j = 7;
    while (e.qoff[j + 1] == e.qoff[j]) ++j;
    const double bad = e.times[e.koff[j + 1] - 1] + 1e-9;  // 1 ns after the last key at ~600 s
    e.qt[e.qoff[j]] = bad;
    for (Interp m : {Interp::step, Interp::cubicspline, Interp::nlerp}) {
        try {
            (void)e.gpu(ctx, SlerpPath::automatic, {m, Extrapolate::error});
            FAIL("no TrackRangeError");
        } catch (const quatvk::TrackRangeError& x) {
            CHECK(x.track == j);
            CHECK(x.query == e.qoff[j]);
            CHECK(x.time == bad);
        }
    }
}

TEST_CASE("tracks: long takes at 0, 600 and 1e5 s within 1e-6 rad of scipy's Slerp, GPU and CPU", "[gpu][tracks]") {
    auto& ctx = quatvk_test::gpu();
    for (const char* tag : {"0", "600", "1e5", "span"}) {
        const std::string base = std::string("slerp_long_") + tag;
        auto K = fixture(base + "_keys.csv"), T = fixture(base + "_times.csv"), E = fixture(base + "_expect.csv");
        Tracks tr;
        std::vector<double> t;
        std::vector<Quatd> k;
        for (std::size_t r = 0; r < K.rows; ++r) {
            t.push_back(K.at(r, 0));
            k.push_back({K.at(r, 1), K.at(r, 2), K.at(r, 3), K.at(r, 4)});
        }
        tr.add(t, k, T.values);
        auto worstAngle = [&](auto&& get) {
            double w = 0;
            for (std::size_t r = 0; r < T.rows; ++r)
                w = std::max(w, angleBetween(get(r), {E.at(r, 0), E.at(r, 1), E.at(r, 2), E.at(r, 3)}));
            return w;
        };
        auto ref = tr.reference({});
        const double cpuErr = worstAngle([&](std::size_t r) { return ref[r]; });
        INFO("offset " << tag << " s: cpu " << cpuErr);
        CHECK(cpuErr < 1e-9);
        for (SlerpPath p : {SlerpPath::fast, SlerpPath::plain}) {
            auto g = tr.gpu(ctx, p, {});
            const double e = worstAngle([&](std::size_t r) { return toD(g[r]); });
            INFO("gpu " << (p == SlerpPath::fast ? "fast " : "plain ") << e << " rad");
            CHECK(e <= 1e-6);
        }
        if (std::string(tag) == "1e5") {
            // The defect this fixes: rounded to float32 (7.8 ms steps at 1e5 s) these key times are
            // not even distinct.
            std::size_t same = 0;
            for (std::size_t i = 1; i < t.size(); ++i) same += float(t[i]) == float(t[i - 1]);
            CHECK(same > 0);
        }
    }
}

TEST_CASE("rotation splines cpu: scipy's RotationSpline (rotations, rates, accelerations, outside the range)",
          "[cpu][tracks]") {
    auto K = fixture("spline_keys.csv"), T = fixture("spline_times.csv"), E = fixture("spline_expect.csv");
    std::vector<std::uint32_t> koff{0}, qoff{0};
    std::vector<double> times, qt;
    std::vector<Quat> keys;
    for (std::size_t r = 0; r < K.rows; ++r) {
        if (r > 0 && K.at(r, 0) != K.at(r - 1, 0)) koff.push_back(std::uint32_t(r));
        times.push_back(K.at(r, 1));
        keys.push_back(toF(Quatd{K.at(r, 2), K.at(r, 3), K.at(r, 4), K.at(r, 5)}));  // float32 values in the file
    }
    koff.push_back(std::uint32_t(K.rows));
    for (std::size_t r = 0; r < T.rows; ++r) {
        if (r > 0 && T.at(r, 0) != T.at(r - 1, 0)) qoff.push_back(std::uint32_t(r));
        qt.push_back(T.at(r, 1));
    }
    qoff.push_back(std::uint32_t(T.rows));
    REQUIRE(koff.size() == qoff.size());
    auto s = cpu::fitRotationSplines(KeyframeTracks{koff, times, keys});
    std::vector<Quatd> out(qt.size());
    std::vector<Vec3d> w(qt.size()), a(qt.size());
    cpu::sampleRotationSplines(s, qoff, qt, out, w, a, Extrapolate::extend);
    double worstRot = 0, worstRate = 0, worstAcc = 0;
    for (std::size_t r = 0; r < T.rows; ++r) {
        worstRot = std::max(worstRot, angleBetween(out[r], {E.at(r, 0), E.at(r, 1), E.at(r, 2), E.at(r, 3)}));
        const double wv[3] = {w[r].x, w[r].y, w[r].z}, av[3] = {a[r].x, a[r].y, a[r].z};
        for (int c = 0; c < 3; ++c) {
            worstRate =
                std::max(worstRate, std::fabs(wv[c] - E.at(r, 4 + c)) / (1e-6 + 1e-5 * std::fabs(E.at(r, 4 + c))));
            worstAcc =
                std::max(worstAcc, std::fabs(av[c] - E.at(r, 7 + c)) / (1e-6 + 1e-5 * std::fabs(E.at(r, 7 + c))));
        }
    }
    INFO("rotation " << worstRot << " rad; rate, acceleration errors / (1e-6 + 1e-5 |ref|): " << worstRate << ", "
                     << worstAcc);
    CHECK(worstRot <= 1e-6);
    CHECK(worstRate <= 1.0);
    CHECK(worstAcc <= 1.0);
    // Without rates; error and clamp outside the range.
    std::vector<Quatd> o2(qt.size());
    cpu::sampleRotationSplines(s, qoff, qt, o2, {}, {}, Extrapolate::extend);
    CHECK(maxDiff(o2[0], out[0]) == 0.0);
    CHECK_THROWS_AS(cpu::sampleRotationSplines(s, qoff, qt, o2), quatvk::TrackRangeError);
    cpu::sampleRotationSplines(s, qoff, qt, o2, w, a, Extrapolate::clamp);
    for (std::size_t r = 0; r < qt.size(); ++r) {
        std::size_t j = std::size_t(std::upper_bound(qoff.begin(), qoff.end(), std::uint32_t(r)) - qoff.begin()) - 1;
        if (qt[r] > times[koff[j + 1] - 1]) {
            CHECK(angleBetween(o2[r], toD(keys[koff[j + 1] - 1])) < 1e-7);
            CHECK(w[r].x == 0.0);
        }
    }
    // One key is not a spline.
    std::vector<std::uint32_t> one{0, 1};
    CHECK_THROWS_WITH(cpu::fitRotationSplines(KeyframeTracks{one, std::span(times).first(1), std::span(keys).first(1)}),
                      Catch::Contains("track 0 has one key"));
}

TEST_CASE("rotation splines gpu: rotations within 1e-6 rad of scipy and of the CPU, both kernels, extend and clamp",
          "[gpu][tracks]") {
    auto& ctx = quatvk_test::gpu();
    auto K = fixture("spline_keys.csv"), T = fixture("spline_times.csv"), E = fixture("spline_expect.csv");
    std::vector<std::uint32_t> koff{0}, qoff{0};
    std::vector<double> times, qt;
    std::vector<Quat> keys;
    for (std::size_t r = 0; r < K.rows; ++r) {
        if (r > 0 && K.at(r, 0) != K.at(r - 1, 0)) koff.push_back(std::uint32_t(r));
        times.push_back(K.at(r, 1));
        keys.push_back(toF(Quatd{K.at(r, 2), K.at(r, 3), K.at(r, 4), K.at(r, 5)}));
    }
    koff.push_back(std::uint32_t(K.rows));
    for (std::size_t r = 0; r < T.rows; ++r) {
        if (r > 0 && T.at(r, 0) != T.at(r - 1, 0)) qoff.push_back(std::uint32_t(r));
        qt.push_back(T.at(r, 1));
    }
    qoff.push_back(std::uint32_t(T.rows));
    auto s = cpu::fitRotationSplines(KeyframeTracks{koff, times, keys});
    // Error of a rate or acceleration vector: max |got - want| over its components / (1e-6 + 1e-5 |want|)
    // (1 = the tolerance; relative to the vector's length, float32 has no more for a small component).
    auto rel = [](const quatvk::Vec3& g, double x, double y, double z) {
        const double n = std::sqrt(x * x + y * y + z * z);
        return std::max({std::fabs(g.x - x), std::fabs(g.y - y), std::fabs(g.z - z)}) / (1e-6 + 1e-5 * n);
    };
    for (Extrapolate ex : {Extrapolate::extend, Extrapolate::clamp}) {
        std::vector<Quatd> ref(qt.size());
        std::vector<Vec3d> rw(qt.size()), ra(qt.size());
        cpu::sampleRotationSplines(s, qoff, qt, ref, rw, ra, ex);
        for (SlerpPath p : {SlerpPath::fast, SlerpPath::plain}) {
            std::vector<Quat> g(qt.size()), g2(qt.size());
            std::vector<quatvk::Vec3> gw(qt.size()), ga(qt.size());
            quatvk::ops::sampleSplinesWith(ctx, p, s, qoff, qt, g, gw, ga, ex);
            quatvk::ops::sampleSplinesWith(ctx, p, s, qoff, qt, g2, {}, {}, ex);
            CHECK(std::memcmp(g.data(), g2.data(), g.size() * sizeof(Quat)) == 0);  // rates change nothing
            double vsCpu = 0, vsScipy = 0, rateCpu = 0, rateScipy = 0;
            for (std::size_t r = 0; r < qt.size(); ++r) {
                vsCpu = std::max(vsCpu, maxDiff(toD(g[r]), ref[r]));  // the same sign as the CPU
                rateCpu =
                    std::max({rateCpu, rel(gw[r], rw[r].x, rw[r].y, rw[r].z), rel(ga[r], ra[r].x, ra[r].y, ra[r].z)});
                if (ex == Extrapolate::extend) {
                    vsScipy =
                        std::max(vsScipy, angleBetween(toD(g[r]), {E.at(r, 0), E.at(r, 1), E.at(r, 2), E.at(r, 3)}));
                    rateScipy = std::max({rateScipy, rel(gw[r], E.at(r, 4), E.at(r, 5), E.at(r, 6)),
                                          rel(ga[r], E.at(r, 7), E.at(r, 8), E.at(r, 9))});
                }
            }
            INFO(quatvk::name(ex) << (p == SlerpPath::fast ? " fast" : " plain") << ": vs cpu " << vsCpu
                                  << ", vs scipy " << vsScipy << " rad; rates/accelerations vs cpu " << rateCpu
                                  << ", vs scipy " << rateScipy << " of the tolerance");
            CHECK(vsCpu <= 1e-6);
            CHECK(vsScipy <= 1e-6);
            CHECK(rateCpu <= 1.0);
            CHECK(rateScipy <= 1.0);
        }
    }
    std::vector<Quat> g(qt.size());
    CHECK_THROWS_AS(quatvk::gpu::sampleRotationSplines(ctx, s, qoff, qt, g), quatvk::TrackRangeError);
    // The GPU path names itself, as the CPU path does (it said sampleTracks).
    CHECK_THROWS_WITH(quatvk::gpu::sampleRotationSplines(ctx, s, qoff, qt, g),
                      Catch::StartsWith("quatvk::sampleRotationSplines"));
    // Ragged: 200 tracks of 2..300 well-spaced keys (0.2 .. 0.7 s apart, up to 1.2 rad) at 1e5 s,
    // against the CPU. (Keys 1 ms apart next to keys 0.5 s apart make the rate iteration diverge,
    // in scipy as here.)
    Tracks tr = ragged(200, 300, 40, 77, true, 1e5, 2, 0.2, 1.2);
    auto rs = cpu::fitRotationSplines(tr.view());
    std::vector<Quatd> ref(tr.qt.size());
    std::vector<Vec3d> rw(tr.qt.size()), ra(tr.qt.size());
    cpu::sampleRotationSplines(rs, tr.qoff, tr.qt, ref, rw, ra, Extrapolate::extend);
    std::vector<Quat> out(tr.qt.size());
    std::vector<quatvk::Vec3> gw(tr.qt.size()), ga(tr.qt.size());
    quatvk::gpu::sampleRotationSplines(ctx, rs, tr.qoff, tr.qt, out, gw, ga, Extrapolate::extend);
    CHECK(worst(out, ref) <= 2e-6);
    double rates = 0;
    for (std::size_t r = 0; r < tr.qt.size(); ++r)
        rates = std::max({rates, rel(gw[r], rw[r].x, rw[r].y, rw[r].z), rel(ga[r], ra[r].x, ra[r].y, ra[r].z)});
    INFO("ragged: rates/accelerations " << rates << " of the tolerance");
    CHECK(rates <= 1.0);
}

TEST_CASE("tracks gpu: keys and tangents read in place (host import) give the same bits as copies",
          "[gpu][tracks][import]") {
    auto& on = quatvk_test::gpu();
    quatvk::ContextOptions o;
    o.noHostImport = true;
    quatvk::Context off = quatvk_test::makeContext(o);
    // 400 tracks of up to 100 keys: ~20,000 keys (320 KB per stream), far above the import minimum.
    Tracks tr = ragged(400, 100, 20, 21, true, 600, 2);
    for (const TrackOptions& opt :
         {TrackOptions{Interp::slerp, Extrapolate::extend}, TrackOptions{Interp::cubicspline, Extrapolate::clamp}}) {
        const std::uint64_t i0 = quatvk::detail::implOf(on).counters.hostImports;
        auto a = tr.gpu(on, SlerpPath::automatic, opt);
        const std::uint64_t imported = quatvk::detail::implOf(on).counters.hostImports - i0;
        auto b = tr.gpu(off, SlerpPath::automatic, opt);
        INFO(quatvk::name(opt.interp) << ": " << imported << " streams imported");
        if (quatvk::detail::implOf(on).dev.hostImport) CHECK(imported >= (opt.interp == Interp::cubicspline ? 3u : 1u));
        CHECK(std::memcmp(a.data(), b.data(), a.size() * sizeof(Quat)) == 0);
        CHECK(worst(a, tr.reference(opt)) <= 2e-6);
    }
}

TEST_CASE("rotation splines gpu: chunks, batches and staging give the bits of one pass, rates and accelerations too",
          "[gpu][tracks]") {
    // The coefficients are written chunk by chunk into the device's buffers and the rates read
    // back per chunk: many small chunks and batches, and staging, must give the same bits.
    quatvk::ContextOptions o;
    o.maxBindingBytes = 96 * 400;  // 400 keys of coefficients per dispatch
    o.maxBatchBytes = 256 * 1024;
    quatvk::Context small = quatvk_test::makeContext(o);
    quatvk::ContextOptions st;
    st.forceStaging = true;
    quatvk::Context staged = quatvk_test::makeContext(st);
    Tracks tr = ragged(120, 300, 60, 91, true, 600, 2, 0.2, 1.2);
    auto rs = cpu::fitRotationSplines(tr.view());
    const std::size_t n = tr.qt.size();
    auto run = [&](quatvk::Context& ctx, SlerpPath p, std::vector<Quat>& q, std::vector<quatvk::Vec3>& w,
                   std::vector<quatvk::Vec3>& a) {
        q.assign(n, Quat{});
        w.assign(n, quatvk::Vec3{});
        a.assign(n, quatvk::Vec3{});
        quatvk::ops::sampleSplinesWith(ctx, p, rs, tr.qoff, tr.qt, q, w, a, Extrapolate::extend);
    };
    for (SlerpPath p : {SlerpPath::fast, SlerpPath::plain}) {
        std::vector<Quat> q0, q1;
        std::vector<quatvk::Vec3> w0, w1, a0, a1;
        run(quatvk_test::gpu(), p, q0, w0, a0);
        for (quatvk::Context* ctx : {&small, &staged}) {
            INFO((p == SlerpPath::fast ? "fast" : "plain") << (ctx == &staged ? ", staging" : ", small limits"));
            run(*ctx, p, q1, w1, a1);
            CHECK(std::memcmp(q0.data(), q1.data(), n * sizeof(Quat)) == 0);
            CHECK(std::memcmp(w0.data(), w1.data(), n * sizeof(quatvk::Vec3)) == 0);
            CHECK(std::memcmp(a0.data(), a1.data(), n * sizeof(quatvk::Vec3)) == 0);
        }
        std::vector<Quatd> ref(n);
        std::vector<Vec3d> rw(n), ra(n);
        cpu::sampleRotationSplines(rs, tr.qoff, tr.qt, ref, rw, ra, Extrapolate::extend);
        CHECK(worst(q0, ref) <= 2e-6);
    }
}

TEST_CASE("rotation splines gpu: accelerations near a natural end of unrelated, fast keys are within their bound",
          "[gpu][tracks]") {
    // Keys are independent random rotations 0.05 .. 0.35 s apart: rates of tens of rad/s. Where
    // the acceleration is 0 (a two-key track turns at a constant rate; a natural end) its terms
    // quadratic in the rate are still large; float32 keeps ~1e-7 of those terms, so the error is
    // bounded against max(|acceleration|, |rate|^2) (compare::splineAcceleration), not against
    // |acceleration| alone.
    std::mt19937_64 rng(41);
    std::uniform_real_distribution<double> u(0, 1);
    std::normal_distribution<double> g(0, 1);
    std::vector<std::uint32_t> koff{0}, qoff{0};
    std::vector<double> times, qt;
    std::vector<Quat> keys;
    for (int j = 0; j < 200; ++j) {
        double t = 100 * u(rng);
        const int n = j % 4 == 0 ? 2 + j % 3 : 20 + j % 60;  // every fourth track 2..4 keys
        for (int k = 0; k < n; ++k) {
            double q[4], s = 0;
            for (double& e : q) e = g(rng), s += e * e;
            s = std::sqrt(s);
            keys.push_back({float(q[0] / s), float(q[1] / s), float(q[2] / s), float(q[3] / s)});
            times.push_back(t);
            if (k + 1 < n) t += 0.05 + 0.3 * u(rng);
        }
        koff.push_back(std::uint32_t(keys.size()));
        const double t0 = times[koff[j]], t1 = times.back();
        for (int i = 0; i < 300; ++i) qt.push_back(t0 + (t1 - t0) * u(rng));
        for (double f : {0.0, 1e-9, 1e-4, 1e-2}) qt.push_back(t1 - f), qt.push_back(t0 + f);  // at and near both ends
        qoff.push_back(std::uint32_t(qt.size()));
    }
    const auto s = cpu::fitRotationSplines(KeyframeTracks{koff, times, keys});
    const std::size_t n = qt.size();
    std::vector<Quatd> ref(n);
    std::vector<Vec3d> rw(n), ra(n);
    cpu::sampleRotationSplines(s, qoff, qt, ref, rw, ra, Extrapolate::extend);
    std::vector<Quat> out(n);
    std::vector<quatvk::Vec3> gw(n), ga(n);
    quatvk::gpu::sampleRotationSplines(quatvk_test::gpu(), s, qoff, qt, out, gw, ga, Extrapolate::extend);
    double rate = 0, acc = 0, pointwise = 0;
    for (std::size_t i = 0; i < n; ++i) {
        rate = std::max(rate, quatvk::compare::splineRate(gw[i], rw[i]));
        acc = std::max(acc, quatvk::compare::splineAcceleration(ga[i], ra[i], rw[i]));
        pointwise = std::max(pointwise, quatvk::compare::splineRate(ga[i], ra[i]));  // |acceleration| alone
    }
    INFO("rates " << rate << ", accelerations " << acc << " of their bounds; against |acceleration| alone "
                  << pointwise);
    CHECK(rate <= 1.0);
    CHECK(acc <= 1.0);
    CHECK(pointwise > 1.0);  // the case the bound is for is in the data
    CHECK(worst(out, ref) <= 2e-6);
}
