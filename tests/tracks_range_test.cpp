// Keyframe tracks and rotation splines at the edges of float32: key spacings the device's
// double-float times cannot hold (1e-46 .. 1e300 s), and rotation splines extrapolated far past
// their ends. The GPU path samples such tracks and queries in double on the host: it must agree
// with the CPU reference, and both must refuse the same queries (never a wrong answer or a NaN).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "ops/slerp_internal.hpp"
#include "quatvk/slerp.hpp"
#include "quatvk/tracks.hpp"
#include "support.hpp"

using quatvk::Extrapolate;
using quatvk::Interp;
using quatvk::KeyframeTracks;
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

/// The rotation angle between two quaternions (either sign).
double angleBetween(const Quatd& a, const Quatd& b) {
    const double na = std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z + a.w * a.w);
    const double nb = std::sqrt(b.x * b.x + b.y * b.y + b.z * b.z + b.w * b.w);
    const double d = std::fabs(a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w) / (na * nb);
    return 2 * std::acos(std::min(1.0, d));
}

double unitNorm(const Quat& q) {
    return std::sqrt(toD(q).x * q.x + double(q.y) * q.y + double(q.z) * q.z + double(q.w) * q.w);
}

bool finite(const Quat& q) {
    return std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z) && std::isfinite(q.w);
}

/// Three keys turning 0.4 and 0.9 rad.
std::vector<Quat> threeKeys() {
    return {toF(axisAngle(0, 0, 1, 0.1)), toF(axisAngle(0.3, 1, 0.2, 0.5)), toF(axisAngle(1, -0.4, 0.5, 1.4))};
}

}  // namespace

TEST_CASE("tracks gpu: key spacings beyond float32 (1e-46 .. 1e300 s) are sampled as the CPU reference, every mode",
          "[gpu][tracks]") {
    auto& ctx = quatvk_test::gpu();
    const std::vector<Quat> k3 = threeKeys();
    const std::vector<Quat> tan(6, Quat{0.05f, -0.02f, 0.01f, 0.0f});
    for (double h : {1e-46, 1e-40, 3e38, 1e100, 1e300}) {
        // Track 0: keys h apart (at an offset of 5 h); track 1: an ordinary track, in the same call.
        std::vector<double> times{5 * h, 6 * h, 7 * h, 0.0, 0.5, 1.0};
        std::vector<Quat> keys = k3;
        keys.insert(keys.end(), k3.begin(), k3.end());
        std::vector<std::uint32_t> koff{0, 3, 6}, qoff{0, 5, 8};
        std::vector<double> qt{5 * h, 5.25 * h, 6 * h, 6.5 * h, 7 * h, 0.1, 0.7, 0.95};
        for (Interp in : {Interp::slerp, Interp::nlerp, Interp::step, Interp::cubicspline}) {
            KeyframeTracks tr{koff, times, keys};
            if (in == Interp::cubicspline) {
                tr.inTangents = tan;
                tr.outTangents = tan;
            }
            for (Extrapolate ex : {Extrapolate::error, Extrapolate::clamp, Extrapolate::extend}) {
                std::vector<Quat> ref(qt.size());
                cpu::sampleTracks<float>(tr, qoff, qt, ref, TrackOptions{in, ex});
                for (SlerpPath p : {SlerpPath::fast, SlerpPath::plain}) {
                    std::vector<Quat> g(qt.size());
                    quatvk::ops::sampleTracksWith(ctx, p, tr, qoff, qt, g, TrackOptions{in, ex});
                    double worst = 0;
                    for (std::size_t r = 0; r < qt.size(); ++r) {
                        REQUIRE(finite(g[r]));
                        // unit results on both paths (the CPU's cubicspline was a zero quaternion where
                        // the Hermite sum's square overflowed double, keys 1e300 s apart)
                        CHECK(std::fabs(unitNorm(g[r]) - 1) <= 1e-6);
                        CHECK(std::fabs(unitNorm(ref[r]) - 1) <= 1e-6);
                        worst = std::max(worst, angleBetween(toD(g[r]), toD(ref[r])));
                    }
                    INFO("spacing " << h << ", " << quatvk::name(in) << ", " << quatvk::name(ex) << ": " << worst
                                    << " rad");
                    CHECK(worst <= 1e-6);
                }
            }
            // Outside the range with error: the track and query of the whole call, as the CPU names them.
            std::vector<double> bad = qt;
            bad[3] = 8 * h;
            std::vector<Quat> g(qt.size());
            try {
                quatvk::gpu::sampleTracks(ctx, tr, qoff, bad, g, TrackOptions{in, Extrapolate::error});
                FAIL("no TrackRangeError");
            } catch (const quatvk::TrackRangeError& e) {
                CHECK(e.track == 0);
                CHECK(e.query == 3);
                CHECK(e.time == 8 * h);
            }
        }
    }
    // cubicspline with tangents whose Hermite terms d * b overflow float32 (keys 1e30 s apart, tangents 1e10).
    std::vector<double> times{0, 1e30, 2e30};
    std::vector<Quat> keys = threeKeys(), big(3, Quat{1e10f, 0, 0, 1e10f});
    std::vector<std::uint32_t> koff{0, 3}, qoff{0, 3};
    std::vector<double> qt{0.3e30, 1e30, 1.6e30};
    KeyframeTracks tr{koff, times, keys, big, big};
    std::vector<Quat> ref(3), g(3);
    cpu::sampleTracks<float>(tr, qoff, qt, ref, TrackOptions{Interp::cubicspline, Extrapolate::error});
    quatvk::gpu::sampleTracks(ctx, tr, qoff, qt, g, TrackOptions{Interp::cubicspline, Extrapolate::error});
    for (std::size_t r = 0; r < 3; ++r) {
        REQUIRE(finite(g[r]));
        CHECK(angleBetween(toD(g[r]), toD(ref[r])) <= 1e-6);
    }
}

TEST_CASE("rotation splines: extend far past the ends, GPU as the CPU reference, beyond extend's reach both refuse",
          "[gpu][tracks]") {
    auto& ctx = quatvk_test::gpu();
    const std::vector<Quat> keys = threeKeys();
    const std::vector<double> times{0, 1, 2};
    const std::vector<std::uint32_t> koff{0, 3};
    auto s = cpu::fitRotationSplines(KeyframeTracks{koff, times, keys});
    // Inside, just outside, and 8 .. 98 end intervals past either end (the GPU alone was 4.6e-5 rad
    // off at 10 s, 0.03 at 100 s).
    const std::vector<double> qt{0.5, 1.7, -0.5, 2.5, 10, 30, 100, -40, 65000};
    const std::vector<std::uint32_t> qoff{0, std::uint32_t(qt.size())};
    std::vector<Quatd> ref(qt.size());
    std::vector<Vec3d> rw(qt.size()), ra(qt.size());
    cpu::sampleRotationSplines(s, qoff, qt, ref, rw, ra, Extrapolate::extend);
    for (SlerpPath p : {SlerpPath::fast, SlerpPath::plain}) {
        std::vector<Quat> g(qt.size());
        std::vector<quatvk::Vec3> gw(qt.size()), ga(qt.size());
        quatvk::ops::sampleSplinesWith(ctx, p, s, qoff, qt, g, gw, ga, Extrapolate::extend);
        for (std::size_t r = 0; r < qt.size(); ++r) {
            INFO("t = " << qt[r]);
            REQUIRE(finite(g[r]));
            CHECK(angleBetween(toD(g[r]), ref[r]) <= 1e-6);
            const double tw = 1e-6 + 1e-5 * std::sqrt(rw[r].x * rw[r].x + rw[r].y * rw[r].y + rw[r].z * rw[r].z);
            CHECK(std::fabs(gw[r].x - rw[r].x) <= tw);
            CHECK(std::fabs(gw[r].z - rw[r].z) <= tw);
            const double ta = 1e-6 + 1e-5 * std::sqrt(ra[r].x * ra[r].x + ra[r].y * ra[r].y + ra[r].z * ra[r].z);
            CHECK(std::fabs(ga[r].y - ra[r].y) <= ta);
        }
    }
    // Beyond 65,536 end intervals (kSlerpMaxT, the keyframe tracks' rule) and at infinity: a
    // TrackRangeError with the fraction, on both paths (they gave a rotation, or NaN, before).
    for (double t : {1e5, -1e5, 1e10, 1e300, HUGE_VAL}) {
        INFO("t = " << t);
        const std::vector<double> far{0.5, t};
        const std::vector<std::uint32_t> fo{0, 2};
        std::vector<Quatd> qd(2);
        std::vector<Quat> g(2);
        std::vector<quatvk::Vec3> gw(2);
        try {
            cpu::sampleRotationSplines(s, fo, far, qd, {}, {}, Extrapolate::extend);
            FAIL("cpu: no TrackRangeError");
        } catch (const quatvk::TrackRangeError& e) {
            CHECK(e.query == 1);
            CHECK(std::fabs(e.fraction) > quatvk::kSlerpMaxT);
        }
        try {
            quatvk::gpu::sampleRotationSplines(ctx, s, fo, far, g, gw, {}, Extrapolate::extend);
            FAIL("gpu: no TrackRangeError");
        } catch (const quatvk::TrackRangeError& e) {
            CHECK(e.query == 1);
            CHECK(std::fabs(e.fraction) > quatvk::kSlerpMaxT);
            CHECK(std::string(e.what()).find("sampleRotationSplines") != std::string::npos);
        }
    }
}

TEST_CASE("rotation splines: key spacings beyond float32 sampled as the CPU reference, beyond double the fit refuses",
          "[gpu][tracks]") {
    auto& ctx = quatvk_test::gpu();
    const std::vector<Quat> keys = threeKeys();
    const std::vector<std::uint32_t> koff{0, 3};
    for (double h : {1e-46, 1e-20, 1e20, 1e40, 1e90}) {
        const std::vector<double> times{3 * h, 4 * h, 5 * h};
        auto s = cpu::fitRotationSplines(KeyframeTracks{koff, times, keys});
        const std::vector<double> qt{3 * h, 3.3 * h, 4 * h, 4.8 * h, 5 * h, 6 * h};
        const std::vector<std::uint32_t> qoff{0, std::uint32_t(qt.size())};
        std::vector<Quatd> ref(qt.size());
        cpu::sampleRotationSplines(s, qoff, qt, ref, {}, {}, Extrapolate::extend);
        std::vector<Quat> g(qt.size());
        quatvk::gpu::sampleRotationSplines(ctx, s, qoff, qt, g, {}, {}, Extrapolate::extend);
        for (std::size_t r = 0; r < qt.size(); ++r) {
            INFO("spacing " << h << ", query " << r);
            REQUIRE(finite(g[r]));
            CHECK(angleBetween(toD(g[r]), ref[r]) <= 1e-6);
        }
    }
    // 1e300 s apart: the cubic's coefficients (per s^3) underflow in double; the fit refuses the track
    // (it sampled NaN before) naming the keys.
    const std::vector<double> times{0, 1e300, 2e300};
    CHECK_THROWS_WITH(cpu::fitRotationSplines(KeyframeTracks{koff, times, keys}),
                      Catch::Contains("track 0: keys 0 and 1 are 1e+300 s apart"));
}

TEST_CASE("cli sample: spline extend far out and keys 1e300 s apart give the CPU's rows, beyond the reach exit 2",
          "[cli][gpu][tracks]") {
    const std::string dir = quatvk_test::tempDir("sample_range");
    quatvk_test::writeFile(dir, "k.csv", "0, 0,0,0.0499792,0.9987503\n1, 0.08,0.26,0.05,0.96\n2, 0.6,-0.2,0.3,0.71\n");
    quatvk_test::writeFile(dir, "t.csv", "0.5\n10\n100\n-30\n");
    quatvk_test::writeFile(dir, "kh.csv",
                           "1e300, 0,0,0.0499792,0.9987503\n2e300, 0.08,0.26,0.05,0.96\n3e300, 0.6,-0.2,0.3,0.71\n");
    quatvk_test::writeFile(dir, "th.csv", "1e300\n1.25e300\n2.5e300\n2.9e300\n");
    quatvk_test::writeFile(dir, "far.csv", "0.5\n1e5\n");
    for (const std::string args :
         {std::string("--keys k.csv --times t.csv --interp spline --rates --extrapolate extend"),
          std::string("--keys kh.csv --times th.csv"), std::string("--keys kh.csv --times th.csv --interp nlerp"),
          std::string("--keys kh.csv --times th.csv --interp step")}) {
        auto g = quatvk_test::runCli("sample " + args + " --check", "", dir);
        auto c = quatvk_test::runCli("sample " + args + " --device cpu", "", dir);
        INFO(args << ": " << g.err << c.err);
        REQUIRE(g.rc == 0);
        REQUIRE(c.rc == 0);
        const auto gv = quatvk_test::numbers(g.out), cv = quatvk_test::numbers(c.out);
        REQUIRE(gv.size() == cv.size());
        const std::size_t cols = args.find("--rates") != std::string::npos ? 10 : 4;
        for (std::size_t r = 0; r < gv.size() / cols; ++r) {
            const Quatd a{gv[cols * r], gv[cols * r + 1], gv[cols * r + 2], gv[cols * r + 3]};
            const Quatd b{cv[cols * r], cv[cols * r + 1], cv[cols * r + 2], cv[cols * r + 3]};
            INFO("row " << r);
            CHECK(angleBetween(a, b) <= 1e-6);
        }
    }
    auto r = quatvk_test::runCli("sample --keys k.csv --times far.csv --interp spline --extrapolate extend", "", dir);
    CHECK(r.rc == 2);
    CHECK_THAT(r.err, Catch::Contains("far.csv:2") && Catch::Contains("end intervals outside"));
}
