// The SLERP rows of the validation suite: GPU vs the double CPU reference (quatvk/slerp.hpp).
#include "validate_slerp.hpp"
#include "validate_row.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>
#include <random>
#include <string>

#include "quatvk/compare.hpp"
#include "quatvk/slerp.hpp"
#include "quatvk/tolerances.hpp"

namespace quatvk {
namespace {

constexpr double kPi = std::numbers::pi;

Quatd qd(const Quat& q) { return {q.x, q.y, q.z, q.w}; }
Quat qf(const Quatd& q) { return {float(q.x), float(q.y), float(q.z), float(q.w)}; }

std::string fmt(const Quat& q) {
    char b[128];
    std::snprintf(b, sizeof b, "(%.9g, %.9g, %.9g, %.9g)", q.x, q.y, q.z, q.w);
    return b;
}

Quatd mul(const Quatd& a, const Quatd& b) {
    return {a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y, a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
            a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w, a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z};
}

Quatd axisAngle(double x, double y, double z, double angle) {
    double s = std::sin(angle / 2) / std::sqrt(x * x + y * y + z * z);
    return {x * s, y * s, z * s, std::cos(angle / 2)};
}

Quatd randomUnit(std::mt19937_64& rng) {
    std::normal_distribution<double> g(0, 1);
    Quatd q{g(rng), g(rng), g(rng), g(rng)};
    double s = 1 / std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
    return {q.x * s, q.y * s, q.z * s, q.w * s};
}

using Row = detail::RowTracker;

}  // namespace

SlerpInputs slerpValidationPairs(std::size_t n, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u01(0, 1);
    SlerpInputs in;
    auto push = [&](const Quatd& a, const Quatd& b, double t) {
        in.q0.push_back(qf(a));
        in.q1.push_back(qf(b));
        in.t.push_back(float(t));
    };
    const double ts[] = {0.0, 1e-7, 0.25, 0.5, 0.75, 1.0 - 6e-8, 1.0};
    const double angles[] = {0.0,        1e-7,       1e-5,           1e-3,           0.1,    1.0,        kPi / 2,
                             2.0,        kPi - 1e-3, kPi - 1e-5,     kPi - 1e-7,     kPi,    kPi + 1e-7, kPi + 1e-5,
                             kPi + 1e-3, 4.0,        2 * kPi - 1e-3, 2 * kPi - 1e-7, 2 * kPi};
    const Vec3d axes[] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}, {-1, 2, 0.5}};
    for (int base = 0; base < 3; ++base) {
        Quatd q0 = base == 0 ? Quatd{0, 0, 0, 1} : randomUnit(rng);
        for (double angle : angles)
            for (const auto& ax : axes) {
                Quatd q1 = mul(q0, axisAngle(ax.x, ax.y, ax.z, angle));  // rotation angle between them
                for (double t : ts) push(q0, q1, t);
                push(q0, q1, u01(rng));
            }
    }
    // Exactly 180 degrees apart with a dot product that is exactly 0 in any float arithmetic.
    const Quatd exact[][2] = {{{0, 0, 0, 1}, {1, 0, 0, 0}},
                              {{0.5, 0.5, 0.5, 0.5}, {-0.5, 0.5, -0.5, 0.5}},
                              {{0, 0.6, 0, 0.8}, {0, 0, 1, 0}},
                              {{0.5, -0.5, 0.5, -0.5}, {0.5, 0.5, -0.5, -0.5}}};
    for (const auto& p : exact)
        for (double t : ts) push(p[0], p[1], t);
    // q and -q, identical.
    for (int k = 0; k < 4; ++k) {
        Quatd q = randomUnit(rng);
        push(q, {-q.x, -q.y, -q.z, -q.w}, u01(rng));
        push(q, q, u01(rng));
    }
    for (std::size_t i = 0; i < n; ++i) push(randomUnit(rng), randomUnit(rng), u01(rng));
    return in;
}

void appendSlerpRows(Context& ctx, const ValidationOptions& opt, std::vector<ValidationRow>& rows) {
    SlerpInputs in = slerpValidationPairs(opt.n, opt.seed + 3);
    const std::size_t n = in.t.size();
    std::mt19937_64 rng(opt.seed + 33);
    std::vector<Quat> g(n);

    auto pairsRow = [&](const char* op, bool nlerp, const std::vector<Quat>& q0, const std::vector<Quat>& q1,
                        const std::vector<float>& t, bool extrapolation) {
        const std::size_t m = std::max({q0.size(), q1.size(), t.size()});
        g.resize(m);
        if (nlerp) gpu::nlerp(ctx, q0, q1, t, g);
        else gpu::slerp(ctx, q0, q1, t, g);
        Row r(op, kSlerpTol);
        for (std::size_t i = 0; i < m; ++i) {
            const Quat& a = q0[q0.size() == 1 ? 0 : i];
            const Quat& b = q1[q1.size() == 1 ? 0 : i];
            const double ti = t[t.size() == 1 ? 0 : i];
            double e = nlerp ? compare::nlerp(g[i], qd(a), qd(b), ti) : compare::slerp(g[i], qd(a), qd(b), ti);
            if (extrapolation) e /= std::max({1.0, std::fabs(ti), std::fabs(1 - ti)});
            r.add(e, i, [&] { return fmt(a) + " " + fmt(b) + " t " + std::to_string(ti) + " gpu " + fmt(g[i]); });
        }
        rows.push_back(r.done(m));
    };

    pairsRow("slerp", false, in.q0, in.q1, in.t, false);
    {
        std::uniform_real_distribution<double> s(0.25, 4.0);
        std::vector<Quat> a(in.q0), b(in.q1);
        for (std::size_t i = 0; i < n; ++i) {
            float sa = float(s(rng)), sb = float(s(rng));
            a[i] = {a[i].x * sa, a[i].y * sa, a[i].z * sa, a[i].w * sa};
            b[i] = {b[i].x * sb, b[i].y * sb, b[i].z * sb, b[i].w * sb};
        }
        pairsRow("slerp (non-unit inputs)", false, a, b, in.t, false);
    }
    {
        std::uniform_real_distribution<double> te(-2.0, 3.0);
        std::vector<float> t(n);
        for (auto& x : t) x = float(te(rng));
        // Extrapolation amplifies rounding: the error is divided by max(1, |t|, |1 - t|).
        pairsRow("slerp (t in [-2,3]) scaled", false, in.q0, in.q1, t, true);
    }
    {
        std::vector<Quat> a{qf(axisAngle(1, 2, 3, 0.4))}, b{qf(mul(qd(a[0]), axisAngle(-1, 0, 2, 2.5)))};
        pairsRow("slerp (one pair, many t)", false, a, b, in.t, false);
        pairsRow("slerp (one t, many pairs)", false, in.q0, in.q1, std::vector<float>{0.3f}, false);
    }
    pairsRow("nlerp", true, in.q0, in.q1, in.t, false);

    // ---- keyframe tracks: ragged, 1 to 40 keys, non-uniform times, queries on and between keys ----
    // Every sampler mode; times offset by 600 s (a float32 time would be 61 us coarse there).
    struct Variant {
        const char* name;
        TrackOptions opt;
        double tol;
    };
    const Variant variants[] = {
        {"sampleTracks (ragged)", {Interp::slerp, Extrapolate::error}, kSlerpTol},
        {"sampleTracks (clamp)", {Interp::slerp, Extrapolate::clamp}, kSlerpTol},
        {"sampleTracks (extend)", {Interp::slerp, Extrapolate::extend}, 2 * kSlerpTol},  // |u| <= 2 outside
        {"sampleTracks nlerp", {Interp::nlerp, Extrapolate::clamp}, kSlerpTol},
        {"sampleTracks step", {Interp::step, Extrapolate::clamp}, kSlerpTol},
        {"sampleTracks cubicspline", {Interp::cubicspline, Extrapolate::clamp}, kSplineTol},
    };
    for (const Variant& v : variants) {
        const bool outside = v.opt.extrapolate != Extrapolate::error;
        std::vector<std::uint32_t> koff{0}, qoff{0};
        std::vector<double> times, qt;
        std::vector<Quat> keys, tin, tout;
        std::uniform_int_distribution<int> nk(1, 40), nq(0, 30);
        std::uniform_real_distribution<double> gap(0.01, 2.0), u(0, 1), step(-0.6, 0.6);
        const std::size_t tracks = std::max<std::size_t>(opt.n / 16, 8);
        for (std::size_t j = 0; j < tracks; ++j) {
            const int k = v.opt.interp == Interp::cubicspline ? std::max(2, nk(rng)) : nk(rng);
            double t = 600 + 10 * u(rng) - 5;
            Quatd q = randomUnit(rng);
            for (int i = 0; i < k; ++i) {
                times.push_back(t);
                keys.push_back(qf(q));
                tin.push_back(qf({0.3 * step(rng), 0.3 * step(rng), 0.3 * step(rng), 0.3 * step(rng)}));
                tout.push_back(qf({0.3 * step(rng), 0.3 * step(rng), 0.3 * step(rng), 0.3 * step(rng)}));
                t += gap(rng);
                q = mul(q, axisAngle(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5, 3.0 * u(rng)));
                if (u(rng) < 0.3 && v.opt.interp != Interp::cubicspline) q = {-q.x, -q.y, -q.z, -q.w};
            }
            koff.push_back(std::uint32_t(keys.size()));
            const std::size_t k0 = koff[j], k1 = keys.size() - 1;
            const double ta = times[k0], tb = times.back();
            const double ga = k > 1 ? times[k0 + 1] - ta : 1.0, gb = k > 1 ? tb - times[k1 - 1] : 1.0;
            const int m = nq(rng);
            for (int i = 0; i < m; ++i) {
                double r = u(rng);
                double x;
                if (r < 0.2) x = times[k0 + std::size_t(u(rng) * k) % std::size_t(k)];           // exactly on a key
                else if (outside && r > 0.8) x = r > 0.9 ? ta - ga * u(rng) : tb + gb * u(rng);  // |u| <= 2
                else x = ta + (tb - ta) * u(rng);
                qt.push_back(x);
            }
            qoff.push_back(std::uint32_t(qt.size()));
        }
        KeyframeTracks tr{koff, times, keys, tin, tout};
        std::vector<Quat> got(qt.size());
        std::vector<Quatd> ref(qt.size());
        std::vector<Quatd> keysd(keys.size()), tind(keys.size()), toutd(keys.size());
        for (std::size_t i = 0; i < keys.size(); ++i) {
            keysd[i] = qd(keys[i]);
            tind[i] = qd(tin[i]);
            toutd[i] = qd(tout[i]);
        }
        gpu::sampleTracks(ctx, tr, qoff, qt, got, v.opt);
        cpu::sampleTracks<double>(KeyframeTracksd{koff, times, keysd, tind, toutd}, qoff, qt, ref, v.opt);
        Row r(v.name, v.tol);
        for (std::size_t i = 0; i < qt.size(); ++i) {
            double e = std::max({std::fabs(got[i].x - ref[i].x), std::fabs(got[i].y - ref[i].y),
                                 std::fabs(got[i].z - ref[i].z), std::fabs(got[i].w - ref[i].w)});
            r.add(e, i,
                  [&] { return "time " + std::to_string(qt[i]) + " gpu " + fmt(got[i]) + " cpu " + fmt(qf(ref[i])); });
        }
        rows.push_back(r.done(qt.size()));
    }
    // Rotation splines (scipy's RotationSpline): well-spaced keys at 600 s, queries inside and up
    // to one interval outside (extend, scipy's behaviour); rotations, and rates and accelerations
    // (error / (1e-6 + 1e-5 |vector|), tolerance 1).
    {
        std::vector<std::uint32_t> koff{0}, qoff{0};
        std::vector<double> times, qt;
        std::vector<Quat> keys;
        std::uniform_int_distribution<int> nk(2, 30), nq(0, 30);
        std::uniform_real_distribution<double> gap(0.2, 1.0), u(0, 1);
        const std::size_t tracks = std::max<std::size_t>(opt.n / 16, 8);
        for (std::size_t j = 0; j < tracks; ++j) {
            const int k = nk(rng);
            double t = 600 + 10 * u(rng);
            Quatd q = randomUnit(rng);
            for (int i = 0; i < k; ++i) {
                times.push_back(t);
                keys.push_back(qf(q));
                t += gap(rng);
                q = mul(q, axisAngle(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5, 1.2 * u(rng)));
            }
            koff.push_back(std::uint32_t(keys.size()));
            const double ta = times[koff[j]], tb = times.back();
            const int m = nq(rng);
            for (int i = 0; i < m; ++i) qt.push_back(ta - 0.5 + (tb - ta + 1.0) * u(rng));
            qoff.push_back(std::uint32_t(qt.size()));
        }
        const RotationSplines sp = cpu::fitRotationSplines(KeyframeTracks{koff, times, keys});
        std::vector<Quat> got(qt.size());
        std::vector<Vec3> gw(qt.size()), ga(qt.size());
        std::vector<Quatd> ref(qt.size());
        std::vector<Vec3d> rw(qt.size()), ra(qt.size());
        gpu::sampleRotationSplines(ctx, sp, qoff, qt, got, gw, ga, Extrapolate::extend);
        cpu::sampleRotationSplines(sp, qoff, qt, ref, rw, ra, Extrapolate::extend);
        Row r("rotation spline", kSplineTol), rr("rotation spline rates", 1.0);
        for (std::size_t i = 0; i < qt.size(); ++i) {
            double e = std::max({std::fabs(got[i].x - ref[i].x), std::fabs(got[i].y - ref[i].y),
                                 std::fabs(got[i].z - ref[i].z), std::fabs(got[i].w - ref[i].w)});
            r.add(e, i,
                  [&] { return "time " + std::to_string(qt[i]) + " gpu " + fmt(got[i]) + " cpu " + fmt(qf(ref[i])); });
            rr.add(std::max(compare::splineRate(gw[i], rw[i]), compare::splineAcceleration(ga[i], ra[i], rw[i])), i,
                   [&] { return "time " + std::to_string(qt[i]); });
        }
        rows.push_back(r.done(qt.size()));
        rows.push_back(rr.done(qt.size()));
    }
}

}  // namespace quatvk
