// The SLERP, NLERP and keyframe-track bench cases (pairs, the sampler modes, rotation splines).
#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "lib/cases.hpp"
#include "quatvk/align.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/slerp.hpp"
#include "quatvk/tolerances.hpp"

namespace quatvk::bench {
namespace {

// ---- tracks: the one place that calls sampleTracks (key and query times are double) --------------
using TrackTime = double;
struct TracksData {
    std::vector<std::uint32_t> koff{0}, qoff{0};
    std::vector<TrackTime> times, qt;
    std::vector<Quat> keys, out, cout;
    std::vector<glm::quat> gkeys, gout;
};
KeyframeTracks tracksView(const TracksData& d) { return KeyframeTracks{d.koff, d.times, d.keys}; }
void tracksGpu(Context& ctx, TracksData& d) { gpu::sampleTracks(ctx, tracksView(d), d.qoff, d.qt, d.out); }
void tracksGpuWs(gpu::SlerpWorkspace& ws, TracksData& d) { ws.sampleTracks(tracksView(d), d.qoff, d.qt, d.out); }
void tracksCpuRef(TracksData& d) { cpu::sampleTracks<float>(tracksView(d), d.qoff, d.qt, d.cout); }
/// The double reference of the first `tracks` tracks.
std::vector<Quatd> tracksRefD(const TracksData& d, std::size_t tracks) {
    const std::size_t nk = d.koff[tracks], nq = d.qoff[tracks];
    std::vector<double> td(d.times.begin(), d.times.begin() + std::ptrdiff_t(nk)),
        qd(d.qt.begin(), d.qt.begin() + std::ptrdiff_t(nq));
    std::vector<Quatd> kd(nk), out(nq);
    for (std::size_t i = 0; i < nk; ++i) kd[i] = D(d.keys[i]);
    std::span<const std::uint32_t> ko(d.koff.data(), tracks + 1), qo(d.qoff.data(), tracks + 1);
    cpu::sampleTracks<double>(KeyframeTracksd{ko, td, kd}, qo, std::span<const double>(qd), std::span<Quatd>(out));
    return out;
}

// ---- tracks_step / tracks_cubicspline / tracks_spline: the sampler modes and rotation splines ----
// ceil(n / 256) tracks of 64 keys from 600 s, 0.2 .. 0.7 s apart; the keys a random walk (steps of
// up to maxStep rad, 1 or 0.5, so consecutive keys are sign-consistent: dot >= cos(maxStep / 2)), in- and out-tangents
// with components in [-0.1, 0.1] (moderate, as exporters write them); n queries inside the ranges.
struct ModesData {
    std::vector<std::uint32_t> koff{0}, qoff{0};
    std::vector<double> times, qt;
    std::vector<Quat> keys, tin, tout, out, cout;
    std::vector<Quatd> outd;          // spline cpu_ref (double)
    std::vector<Vec3> rates, acc;     // spline GPU
    std::vector<Vec3d> ratesd, accd;  // spline cpu_ref
    RotationSplines splines;          // spline: fitted once on the host (not timed)
    std::unique_ptr<gpu::SlerpWorkspace> ws;
    KeyframeTracks view() const { return KeyframeTracks{koff, times, keys, tin, tout}; }
    /// The first tracks holding up to 2^20 queries (at least one): the checked part.
    std::size_t checkedTracks() const {
        std::size_t tr = 0;
        while (tr + 1 < koff.size() && qoff[tr + 1] <= (1u << 20)) ++tr;
        return std::max<std::size_t>(tr, 1);
    }
};
void makeModes(ModesData& d, std::size_t n, std::uint64_t seed, double maxStep) {
    Rng r{seed};
    const std::size_t T = std::max<std::size_t>(1, (n + 255) / 256), K = 64;
    for (std::size_t j = 0; j < T; ++j) {
        double tk = 600 + 20 * r.u();
        Quatd q = unitd(r);
        for (std::size_t k = 0; k < K; ++k) {
            d.times.push_back(tk);
            d.keys.push_back({float(q.x), float(q.y), float(q.z), float(q.w)});
            d.tin.push_back({float(0.1 * r.s()), float(0.1 * r.s()), float(0.1 * r.s()), float(0.1 * r.s())});
            d.tout.push_back({float(0.1 * r.s()), float(0.1 * r.s()), float(0.1 * r.s()), float(0.1 * r.s())});
            tk += 0.2 + 0.5 * r.u();
            // q <- q * (axis, angle): a step of up to 1 rad about a random axis
            double ax = r.s(), ay = r.s(), az = r.s(), an = std::sqrt(ax * ax + ay * ay + az * az);
            if (an < 1e-3) ax = 1, ay = az = 0, an = 1;
            const double h = 0.5 * maxStep * r.u(), s = std::sin(h) / an;
            const Quatd st{ax * s, ay * s, az * s, std::cos(h)};
            q = {q.w * st.x + q.x * st.w + q.y * st.z - q.z * st.y, q.w * st.y - q.x * st.z + q.y * st.w + q.z * st.x,
                 q.w * st.z + q.x * st.y - q.y * st.x + q.z * st.w, q.w * st.w - q.x * st.x - q.y * st.y - q.z * st.z};
        }
        d.koff.push_back(std::uint32_t(d.keys.size()));
        const double ta = d.times[d.koff[j]], tb = d.times.back();
        const std::size_t nq = (j + 1) * n / T - j * n / T;
        for (std::size_t g = 0; g < nq; ++g) d.qt.push_back(ta + (tb - ta) * r.u());
        d.qoff.push_back(std::uint32_t(d.qt.size()));
    }
    d.out.resize(n), d.cout.resize(n);
}
/// The double reference of the first `tracks` tracks in mode o.
std::vector<Quatd> modesRefD(const ModesData& d, std::size_t tracks, TrackOptions o) {
    const std::size_t nk = d.koff[tracks], nq = d.qoff[tracks];
    std::vector<Quatd> kd(nk), ad(nk), bd(nk), out(nq);
    for (std::size_t i = 0; i < nk; ++i) kd[i] = D(d.keys[i]), ad[i] = D(d.tin[i]), bd[i] = D(d.tout[i]);
    std::span<const std::uint32_t> ko(d.koff.data(), tracks + 1), qo(d.qoff.data(), tracks + 1);
    cpu::sampleTracks<double>(KeyframeTracksd{ko, std::span<const double>(d.times.data(), nk), kd, ad, bd}, qo,
                              std::span<const double>(d.qt.data(), nq), std::span<Quatd>(out), o);
    return out;
}
Quat normalized(const Quat& q) {
    const float k = 1.0f / std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
    return {q.x * k, q.y * k, q.z * k, q.w * k};
}

std::optional<Case> build(const std::string& op, Context& ctx, std::size_t n) {
    const double bpi = bytesPerItem(op);
    if (op == "slerp" || op == "nlerp") {
        struct Dt {
            std::vector<Quat> a, b, out, cout;
            std::vector<float> t;
            std::vector<glm::quat> ga, gb, gout;
            std::unique_ptr<gpu::SlerpWorkspace> ws;
        };
        auto d = std::make_shared<Dt>();
        Dt* p = d.get();
        Rng r{17};
        d->a = quats(n, 18);
        for (auto& e : d->a) d->ga.push_back(G(e));
        Case c;
        c.keep = d;
        c.items = double(n);
        c.bytes = bpi * double(n);
        d->b = quats(n, 19);
        for (auto& e : d->b) d->gb.push_back(G(e));
        d->out.resize(n), d->cout.resize(n), d->gout.resize(n);
        // slerp / nlerp
        const bool nl = op == "nlerp";
        d->t.resize(n);
        for (auto& e : d->t) e = float(r.u());
        d->ws = std::make_unique<gpu::SlerpWorkspace>(ctx);
        if (nl) {
            c.gpu = [p] { p->ws->nlerp(p->a, p->b, p->t, p->out); };
            c.gpuE2e = [p, &ctx] { gpu::nlerp(ctx, p->a, p->b, p->t, p->out); };
        } else {
            c.gpu = [p] { p->ws->slerp(p->a, p->b, p->t, p->out); };
            c.gpuE2e = [p, &ctx] { gpu::slerp(ctx, p->a, p->b, p->t, p->out); };
        }
        c.check = [p, nl, g = c.gpu, g2 = c.gpuE2e] {
            CheckResult worst{0, kSlerpTol, nl ? "nlerp quaternion components" : "slerp quaternion components"};
            for (auto* f : {&g, &g2}) {  // both paths
                (*f)();
                for (auto i : sampleIdx(p->a.size())) {
                    const Quatd a = D(p->a[i]), b = D(p->b[i]);
                    double e = nl ? compare::nlerp(p->out[i], a, b, p->t[i]) : compare::slerp(p->out[i], a, b, p->t[i]);
                    if (std::isnan(e) || e > worst.worst) worst.worst = std::isnan(e) ? INFINITY : e;
                }
            }
            return worst;
        };
        if (nl) {
            c.baselines.push_back({"cpu_ref", [p] { cpu::nlerp<float>(p->a, p->b, p->t, p->cout); }});
            c.baselines.push_back(
                {"plain_loop", [p] {  // shortest arc, lerp, normalise, float
                     for (std::size_t i = 0; i < p->a.size(); ++i) {
                         const Quat &a = p->a[i], &b = p->b[i];
                         const float t = p->t[i];
                         const float s = (a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w) < 0 ? -t : t, u = 1 - t;
                         Quat q{u * a.x + s * b.x, u * a.y + s * b.y, u * a.z + s * b.z, u * a.w + s * b.w};
                         const float k = 1.0f / std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
                         p->cout[i] = {q.x * k, q.y * k, q.z * k, q.w * k};
                     }
                 }});
        } else {
            c.baselines.push_back({"cpu_ref", [p] { cpu::slerp<float>(p->a, p->b, p->t, p->cout); }});
            c.baselines.push_back({"glm", [p] {
                                       for (std::size_t i = 0; i < p->ga.size(); ++i)
                                           p->gout[i] = glm::slerp(p->ga[i], p->gb[i], p->t[i]);
                                   }});
        }
        return c;
    }
    if (op == "tracks") {
        // ceil(n / 256) tracks of 64 keys at non-uniform times, n queries spread over them.
        struct Dt : TracksData {
            std::unique_ptr<gpu::SlerpWorkspace> ws;
        };
        auto d = std::make_shared<Dt>();
        Dt* p = d.get();
        Rng r{20};
        const std::size_t T = std::max<std::size_t>(1, (n + 255) / 256), K = 64;
        for (std::size_t j = 0; j < T; ++j) {
            double tk = r.u();
            for (std::size_t k = 0; k < K; ++k) {
                d->times.push_back(TrackTime(tk));
                d->keys.push_back(unit(r));
                tk += 0.01 + 0.09 * r.u();
            }
            d->koff.push_back(std::uint32_t(d->keys.size()));
            const double ta = double(d->times[d->koff[j]]), tb = double(d->times.back());
            const std::size_t nq = (j + 1) * n / T - j * n / T;
            for (std::size_t q = 0; q < nq; ++q) d->qt.push_back(TrackTime(ta + (tb - ta) * r.u()));
            d->qoff.push_back(std::uint32_t(d->qt.size()));
        }
        d->out.resize(n), d->cout.resize(n), d->gout.resize(n);
        for (auto& k : d->keys) d->gkeys.push_back(G(k));
        d->ws = std::make_unique<gpu::SlerpWorkspace>(ctx);
        Case c;
        c.keep = d;
        c.items = double(n);
        c.bytes = bpi * double(n);
        c.gpu = [p] { tracksGpuWs(*p->ws, *p); };
        c.gpuE2e = [p, &ctx] { tracksGpu(ctx, *p); };
        c.check = [p, g = c.gpu, g2 = c.gpuE2e] {
            std::size_t tr = 0;  // the first tracks holding up to 2^20 queries
            while (tr + 1 < p->koff.size() && p->qoff[tr + 1] <= (1u << 20)) ++tr;
            tr = std::max<std::size_t>(tr, 1);
            auto ref = tracksRefD(*p, tr);
            CheckResult w{0, kSlerpTol, "track sample quaternion components"};
            for (auto* f : {&g, &g2}) {
                (*f)();
                for (std::size_t i = 0; i < ref.size(); ++i) {
                    double e = compare::quat(p->out[i], ref[i], false);
                    if (std::isnan(e) || e > w.worst) w.worst = std::isnan(e) ? INFINITY : e;
                }
            }
            return w;
        };
        c.baselines.push_back({"cpu_ref", [p] { tracksCpuRef(*p); }});
        c.baselines.push_back({"glm", [p] {  // per track: std::upper_bound + glm::slerp
                                   for (std::size_t j = 0; j + 1 < p->koff.size(); ++j) {
                                       const TrackTime* b = p->times.data() + p->koff[j];
                                       const TrackTime* e = p->times.data() + p->koff[j + 1] - 1;
                                       for (std::size_t g = p->qoff[j]; g < p->qoff[j + 1]; ++g) {
                                           const TrackTime x = p->qt[g];
                                           std::size_t i = std::size_t(std::upper_bound(b, e, x) - p->times.data()) - 1;
                                           float u = float((x - p->times[i]) / (p->times[i + 1] - p->times[i]));
                                           p->gout[g] = glm::slerp(p->gkeys[i], p->gkeys[i + 1], u);
                                       }
                                   }
                               }});
        return c;
    }
    if (op == "tracks_step" || op == "tracks_cubicspline") {
        const bool cubic = op == "tracks_cubicspline";
        const TrackOptions o{cubic ? Interp::cubicspline : Interp::step, Extrapolate::error};
        auto d = std::make_shared<ModesData>();
        ModesData* p = d.get();
        makeModes(*d, n, cubic ? 25 : 24, 1.0);
        d->ws = std::make_unique<gpu::SlerpWorkspace>(ctx);
        Case c;
        c.keep = d;
        c.items = double(n);
        c.bytes = bpi * double(n);
        c.gpu = [p, o] { p->ws->sampleTracks(p->view(), p->qoff, p->qt, p->out, o); };
        c.gpuE2e = [p, o, &ctx] { gpu::sampleTracks(ctx, p->view(), p->qoff, p->qt, p->out, o); };
        // tracks.hpp: step <= kSlerpTol; cubicspline <= 2e-6 for sign-consistent keys, moderate tangents
        c.check = [p, o, cubic, g = c.gpu, g2 = c.gpuE2e] {
            auto ref = modesRefD(*p, p->checkedTracks(), o);
            CheckResult w{0, cubic ? kSplineTol : kSlerpTol,
                          cubic ? "cubicspline sample quaternion components" : "step sample quaternion components"};
            for (auto* f : {&g, &g2}) {
                (*f)();
                for (std::size_t i = 0; i < ref.size(); ++i) {
                    double e = compare::quat(p->out[i], ref[i], false);
                    if (std::isnan(e) || e > w.worst) w.worst = std::isnan(e) ? INFINITY : e;
                }
            }
            return w;
        };
        c.baselines.push_back({"cpu_ref", [p, o] { cpu::sampleTracks<float>(p->view(), p->qoff, p->qt, p->cout, o); }});
        if (!cubic) {
            c.baselines.push_back(
                {"plain_loop", [p] {  // per track: std::upper_bound, the key at or before, normalised (float)
                     for (std::size_t j = 0; j + 1 < p->koff.size(); ++j) {
                         const double* b = p->times.data() + p->koff[j];
                         const double* e = p->times.data() + p->koff[j + 1];
                         for (std::size_t g = p->qoff[j]; g < p->qoff[j + 1]; ++g) {
                             std::size_t i = std::size_t(std::upper_bound(b, e, p->qt[g]) - p->times.data()) - 1;
                             p->cout[g] = normalized(p->keys[i]);
                         }
                     }
                 }});
        } else {
            c.baselines.push_back(
                {"plain_loop", [p] {  // per track: std::upper_bound, the glTF Hermite in float, normalised
                     for (std::size_t j = 0; j + 1 < p->koff.size(); ++j) {
                         const double* b = p->times.data() + p->koff[j];
                         const double* e = p->times.data() + p->koff[j + 1] - 1;
                         for (std::size_t g = p->qoff[j]; g < p->qoff[j + 1]; ++g) {
                             const double x = p->qt[g];
                             std::size_t i = std::size_t(std::upper_bound(b, e, x) - p->times.data()) - 1;
                             const double dt = p->times[i + 1] - p->times[i];
                             const float u = float((x - p->times[i]) / dt), len = float(dt), u2 = u * u, u3 = u2 * u;
                             const float h0 = 2 * u3 - 3 * u2 + 1, h1 = len * (u3 - 2 * u2 + u), h2 = -2 * u3 + 3 * u2,
                                         h3 = len * (u3 - u2);
                             const Quat &v0 = p->keys[i], &b0 = p->tout[i], &v1 = p->keys[i + 1], &a1 = p->tin[i + 1];
                             p->cout[g] = normalized({h0 * v0.x + h1 * b0.x + h2 * v1.x + h3 * a1.x,
                                                      h0 * v0.y + h1 * b0.y + h2 * v1.y + h3 * a1.y,
                                                      h0 * v0.z + h1 * b0.z + h2 * v1.z + h3 * a1.z,
                                                      h0 * v0.w + h1 * b0.w + h2 * v1.w + h3 * a1.w});
                         }
                     }
                 }});
        }
        return c;
    }
    if (op == "tracks_spline") {
        // Rotation splines with rates and accelerations (scipy's spline(t, 0..2)); fitted once on
        // the host (untimed), sampled by gpu::sampleRotationSplines (no workspace: gpu is the call).
        auto d = std::make_shared<ModesData>();
        ModesData* p = d.get();
        makeModes(*d, n, 26, 0.5);  // steps of up to 0.5 rad: see below
        d->splines = cpu::fitRotationSplines(d->view());
        d->rates.resize(n), d->acc.resize(n), d->outd.resize(n), d->ratesd.resize(n), d->accd.resize(n);
        Case c;
        c.keep = d;
        c.items = double(n);
        c.bytes = bpi * double(n);
        c.gpu = [p, &ctx] { gpu::sampleRotationSplines(ctx, p->splines, p->qoff, p->qt, p->out, p->rates, p->acc); };
        // tracks.hpp / tracks_modes_test: rotations <= 2e-6 (components, vs the double CPU
        // evaluation); rates, accelerations <= 1e-6 + 1e-5 |ref| (max component error). The check
        // reports the worst of the three as a fraction of its tolerance. (With steps of up to 1 rad
        // 0.2 .. 0.7 s apart, rates to ~3.4 rad/s, the GPU's acceleration error reached 1.3e-6 where
        // the acceleration is near zero: an absolute error ~1e-7 |rate|^2 the bound does not cover.)
        c.check = [p, g = c.gpu] {
            g();
            const std::size_t tr = p->checkedTracks(), nq = p->qoff[tr];
            RotationSplines s;  // the checked tracks' splines
            s.keyOffsets.assign(p->splines.keyOffsets.begin(), p->splines.keyOffsets.begin() + std::ptrdiff_t(tr + 1));
            const std::size_t nk = s.keyOffsets.back();
            s.times.assign(p->splines.times.begin(), p->splines.times.begin() + std::ptrdiff_t(nk));
            s.keys.assign(p->splines.keys.begin(), p->splines.keys.begin() + std::ptrdiff_t(nk));
            s.coeffs.assign(p->splines.coeffs.begin(), p->splines.coeffs.begin() + std::ptrdiff_t(3 * (nk - tr)));
            std::vector<Quatd> ref(nq);
            std::vector<Vec3d> rw(nq), ra(nq);
            cpu::sampleRotationSplines(s, std::span<const std::uint32_t>(p->qoff.data(), tr + 1),
                                       std::span<const double>(p->qt.data(), nq), ref, rw, ra);
            CheckResult w{0, 1.0,
                          "spline (rotation components / 2e-6, rates and accelerations / their bounds) worst fraction"};
            for (std::size_t i = 0; i < nq; ++i) {
                double e =
                    std::max({compare::quat(p->out[i], ref[i], false) / 2e-6, compare::splineRate(p->rates[i], rw[i]),
                              compare::splineAcceleration(p->acc[i], ra[i], rw[i])});
                if (std::isnan(e) || e > w.worst) w.worst = std::isnan(e) ? INFINITY : e;
            }
            return w;
        };
        // The one-thread baseline is the CPU reference itself: cpu::sampleRotationSplines (double,
        // one thread, rotations + rates + accelerations); no separate plain loop.
        c.baselines.push_back(
            {"cpu_ref", [p] { cpu::sampleRotationSplines(p->splines, p->qoff, p->qt, p->outd, p->ratesd, p->accd); }});
        return c;
    }
    return std::nullopt;
}

}  // namespace

const std::vector<std::string>& slerpOps() {
    static const std::vector<std::string> ops = {"slerp",        "nlerp", "tracks", "tracks_step", "tracks_cubicspline",
                                                 "tracks_spline"};
    return ops;
}

bool slerpCase(const std::string& op, Context& ctx, std::size_t n, Case& out) {
    std::optional<Case> c = build(op, ctx, n);
    if (!c) return false;
    out = std::move(*c);
    return true;
}

}  // namespace quatvk::bench
