// The rigid-transform bench cases (catalog rows pose_apply, pose_compose, pose_to_exp_coords,
// pose_from_exp_coords): random unit rotations with translations and points in [-1, 1]^3 (the
// tolerances are relative to max(1, |result|): with |t| and |p| far above the result's magnitude,
// float32 cancellation in R p + t alone exceeds kPointRelTol), checked against the double reference
// with the catalog's tolerance and metric. Baselines: cpu_ref and a plain
// one-thread float loop a user would write with GLM (pose apply and compose: glm's quaternion
// products; exp and log: the closed forms of the left Jacobian of SO(3), with its series near 0).
#include <cmath>
#include <memory>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "catalog/catalog.hpp"
#include "catalog/metric.hpp"
#include "lib/cases.hpp"
#include "quatvk/pose.hpp"

namespace quatvk::bench {
namespace {

std::vector<Pose> poses(std::size_t n, std::uint64_t seed) {
    std::vector<Quat> q = quats(n, seed);
    Rng r{seed + 1};
    std::vector<Pose> p(n);
    for (std::size_t i = 0; i < n; ++i) p[i] = {q[i], {float(r.s()), float(r.s()), float(r.s())}};
    return p;
}
Posed DP(const Pose& p) { return {D(p.q), D(p.t)}; }
ExpCoordsd DE(const ExpCoords& e) { return {D(e.rotvec), D(e.v)}; }

struct GlmPose {
    glm::quat q;
    glm::vec3 t;
};
std::vector<GlmPose> glmPoses(const std::vector<Pose>& p) {
    std::vector<GlmPose> g;
    g.reserve(p.size());
    for (const Pose& e : p) g.push_back({G(e.q), glm::vec3(e.t.x, e.t.y, e.t.z)});
    return g;
}

/// log: the rotation vector phi of q (w >= 0) and v = J_l(phi)^-1 t, in float.
ExpCoords plainLog(const Pose& p) {
    glm::vec3 u(p.q.x, p.q.y, p.q.z), t(p.t.x, p.t.y, p.t.z);
    float w = p.q.w;
    if (w < 0) u = -u, w = -w;
    const float s = glm::length(u), th = 2 * std::atan2(s, w);
    const glm::vec3 phi = s > 0 ? (th / s) * u : 2.0f * u;
    const float t2 = th * th;
    // J_l^-1 = I - phi^/2 + c phi^2, c = (1 - (th/2) cot(th/2)) / th^2
    const float c = th < 1e-2f ? 1.0f / 12 + t2 / 720 : (1 - 0.5f * th * w / s) / t2;
    const glm::vec3 pt = glm::cross(phi, t), v = t - 0.5f * pt + c * glm::cross(phi, pt);
    return {{phi.x, phi.y, phi.z}, {v.x, v.y, v.z}};
}

/// exp: q = (sin(th/2) phi/th, cos(th/2)), t = J_l(phi) v, in float.
Pose plainExp(const ExpCoords& e) {
    const glm::vec3 phi(e.rotvec.x, e.rotvec.y, e.rotvec.z), v(e.v.x, e.v.y, e.v.z);
    const float t2 = glm::dot(phi, phi), th = std::sqrt(t2);
    const float h = th > 0 ? std::sin(0.5f * th) / th : 0.5f, w = std::cos(0.5f * th);
    // J_l = I + a phi^ + b phi^2, a = (1 - cos th) / th^2 = 2 h^2, b = (th - sin th) / th^3
    const float a = 2 * h * h;
    const float b = th < 0.1f ? 1.0f / 6 - t2 * (1.0f / 120 - t2 / 5040) : (th - std::sin(th)) / (t2 * th);
    const glm::vec3 pv = glm::cross(phi, v), t = v + a * pv + b * glm::cross(phi, pv);
    return {{h * phi.x, h * phi.y, h * phi.z, w}, {t.x, t.y, t.z}};
}

}  // namespace

bool poseCase(const std::string& op, Context& ctx, std::size_t n, Case& out) {
    const catalog::Entry* e = catalog::find(op);
    if (!e) return false;
    const double bpi = e->bytesPerItem(), tol = e->tolerance;
    const catalog::Metric metric = e->metric;
    if (op == "pose_apply") {
        struct Dt {
            std::vector<Pose> a;
            std::vector<Vec3> p, out, cout;
            std::vector<GlmPose> ga;
            std::vector<glm::vec3> gp, gout;
        };
        auto d = std::make_shared<Dt>();
        Dt* p = d.get();
        d->a = poses(n, 31);
        Rng r{33};
        d->p.resize(n);
        for (auto& x : d->p) x = {float(r.s()), float(r.s()), float(r.s())};
        d->ga = glmPoses(d->a);
        for (auto& x : d->p) d->gp.push_back(glm::vec3(x.x, x.y, x.z));
        d->out.resize(n), d->cout.resize(n), d->gout.resize(n);
        Case c;
        c.keep = d;
        c.items = double(n);
        c.bytes = bpi * double(n);
        c.gpu = [p, &ctx] { gpu::poseApply(ctx, p->a, p->p, p->out); };
        c.check = [p, g = c.gpu, tol, metric] {
            g();
            auto idx = sampleIdx(p->a.size());
            auto ad = gather(p->a, idx, DP);
            auto pd = gather(p->p, idx, [](const Vec3& x) { return D(x); });
            std::vector<Vec3d> o(idx.size());
            cpu::poseApply<double>(ad, pd, o);
            return worstOf(
                p->out, idx, o, [metric](const Vec3& x, const Vec3d& y) { return catalog::errorOf(metric, x, y); }, tol,
                "transformed points (relative)");
        };
        c.baselines.push_back({"cpu_ref", [p] { cpu::poseApply<float>(p->a, p->p, p->cout); }});
        c.baselines.push_back({"glm", [p] {
                                   for (std::size_t i = 0; i < p->ga.size(); ++i)
                                       p->gout[i] = p->ga[i].q * p->gp[i] + p->ga[i].t;
                               }});
        out = std::move(c);
        return true;
    }
    if (op == "pose_compose") {
        struct Dt {
            std::vector<Pose> a, b, out, cout;
            std::vector<GlmPose> ga, gb, gout;
        };
        auto d = std::make_shared<Dt>();
        Dt* p = d.get();
        d->a = poses(n, 35), d->b = poses(n, 37);
        d->ga = glmPoses(d->a), d->gb = glmPoses(d->b);
        d->out.resize(n), d->cout.resize(n), d->gout.resize(n);
        Case c;
        c.keep = d;
        c.items = double(n);
        c.bytes = bpi * double(n);
        c.gpu = [p, &ctx] { gpu::poseCompose(ctx, p->a, p->b, p->out); };
        c.check = [p, g = c.gpu, tol, metric] {
            g();
            auto idx = sampleIdx(p->a.size());
            auto ad = gather(p->a, idx, DP), bd = gather(p->b, idx, DP);
            std::vector<Posed> o(idx.size());
            cpu::poseCompose<double>(ad, bd, o);
            return worstOf(
                p->out, idx, o, [metric](const Pose& x, const Posed& y) { return catalog::errorOf(metric, x, y); }, tol,
                "poses (translation relative)");
        };
        c.baselines.push_back({"cpu_ref", [p] { cpu::poseCompose<float>(p->a, p->b, p->cout); }});
        c.baselines.push_back({"glm", [p] {
                                   for (std::size_t i = 0; i < p->ga.size(); ++i) {
                                       const GlmPose &x = p->ga[i], &y = p->gb[i];
                                       p->gout[i] = {x.q * y.q, x.t + x.q * y.t};
                                   }
                               }});
        out = std::move(c);
        return true;
    }
    if (op == "pose_to_exp_coords") {
        Case c = unaryCase<Pose, ExpCoords>(
            ctx, poses(n, 39), bpi,
            [](Context& cx, std::span<const Pose> i, std::span<ExpCoords> o) { gpu::poseToExpCoords(cx, i, o); },
            [](std::span<const Pose> i, std::span<ExpCoords> o) { cpu::poseToExpCoords<float>(i, o); },
            [](const std::vector<Pose>& in, const std::vector<std::size_t>& idx) {
                auto d = gather(in, idx, DP);
                std::vector<ExpCoordsd> o(d.size());
                cpu::poseToExpCoords<double>(d, o);
                return o;
            },
            [metric](const ExpCoords& g, const ExpCoordsd& r) { return catalog::errorOf(metric, g, r); }, tol,
            "exponential coordinates");
        auto* p = static_cast<Unary<Pose, ExpCoords>*>(c.keep.get());
        c.baselines.push_back({"plain_loop", [p] {
                                   for (std::size_t i = 0; i < p->in.size(); ++i) p->cout[i] = plainLog(p->in[i]);
                               }});
        out = std::move(c);
        return true;
    }
    if (op == "pose_from_exp_coords") {
        std::vector<ExpCoords> x(n);
        cpu::poseToExpCoords<float>(poses(n, 41), x);
        Case c = unaryCase<ExpCoords, Pose>(
            ctx, std::move(x), bpi,
            [](Context& cx, std::span<const ExpCoords> i, std::span<Pose> o) { gpu::poseFromExpCoords(cx, i, o); },
            [](std::span<const ExpCoords> i, std::span<Pose> o) { cpu::poseFromExpCoords<float>(i, o); },
            [](const std::vector<ExpCoords>& in, const std::vector<std::size_t>& idx) {
                auto d = gather(in, idx, DE);
                std::vector<Posed> o(d.size());
                cpu::poseFromExpCoords<double>(d, o);
                return o;
            },
            [metric](const Pose& g, const Posed& r) { return catalog::errorOf(metric, g, r); }, tol,
            "poses (translation relative)");
        auto* p = static_cast<Unary<ExpCoords, Pose>*>(c.keep.get());
        c.baselines.push_back({"plain_loop", [p] {
                                   for (std::size_t i = 0; i < p->in.size(); ++i) p->cout[i] = plainExp(p->in[i]);
                               }});
        out = std::move(c);
        return true;
    }
    return false;
}

}  // namespace quatvk::bench
