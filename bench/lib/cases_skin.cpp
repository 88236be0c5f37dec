// The skinning bench cases: skin_lbs, skin_dqs: n vertices with 4 influences each over 64 bones,
// one character. Baselines: the CPU reference (double) and a plain one-thread loop in float doing
// the same (3 x 4 bone matrices for linear blend, unit dual quaternions for dual quaternion).
#include <algorithm>
#include <cmath>
#include <memory>

#include "lib/cases.hpp"
#include "quatvk/skin.hpp"

namespace quatvk::bench {
namespace {

constexpr std::size_t kK = 4, kB = 64;

struct SkinData {
    std::vector<Vec3> v, g, c;
    std::vector<std::uint32_t> idx;
    std::vector<float> w, t;
    std::vector<float> mat, dq;  // the plain loop's bones: 12 floats (rows [R | t]) or 8 (real, dual)
    SkinRig rig() const { return {v, idx, w, kK, kB}; }
};

std::shared_ptr<SkinData> makeSkin(std::size_t n) {
    auto d = std::make_shared<SkinData>();
    Rng r{77};
    d->v.resize(n);
    for (auto& p : d->v) p = {float(r.s()), float(r.s()), float(r.s())};
    for (std::size_t i = 0; i < n; ++i) {
        double w[kK], s = 0;
        for (double& x : w) s += (x = 0.05 + r.u());
        for (std::size_t k = 0; k < kK; ++k) {
            d->idx.push_back(std::uint32_t(r.next() % kB));
            d->w.push_back(float(w[k] / s));
        }
    }
    for (std::size_t b = 0; b < kB; ++b) {
        const Quatd q = unitd(r);
        const double t[3] = {r.s(), r.s(), r.s()};
        d->t.insert(d->t.end(),
                    {float(q.x), float(q.y), float(q.z), float(q.w), float(t[0]), float(t[1]), float(t[2])});
        const double x = q.x, y = q.y, z = q.z, w = q.w;
        const double m[12] = {1 - 2 * (y * y + z * z), 2 * (x * y - z * w),     2 * (x * z + y * w),     t[0],
                              2 * (x * y + z * w),     1 - 2 * (x * x + z * z), 2 * (y * z - x * w),     t[1],
                              2 * (x * z - y * w),     2 * (y * z + x * w),     1 - 2 * (x * x + y * y), t[2]};
        for (double e : m) d->mat.push_back(float(e));
        // dual part 0.5 (t, 0) q
        const double dx = 0.5 * (t[0] * w + t[1] * z - t[2] * y), dy = 0.5 * (-t[0] * z + t[1] * w + t[2] * x),
                     dz = 0.5 * (t[0] * y - t[1] * x + t[2] * w), dw = -0.5 * (t[0] * x + t[1] * y + t[2] * z);
        d->dq.insert(d->dq.end(), {float(x), float(y), float(z), float(w), float(dx), float(dy), float(dz), float(dw)});
    }
    d->g.resize(n), d->c.resize(n);
    return d;
}

/// The plain one-thread loop in float: linear blend.
void plainLbs(SkinData& d) {
    for (std::size_t i = 0; i < d.v.size(); ++i) {
        const Vec3 v = d.v[i];
        float p[3] = {0, 0, 0};
        for (std::size_t k = 0; k < kK; ++k) {
            const float* m = d.mat.data() + 12 * d.idx[i * kK + k];
            const float w = d.w[i * kK + k];
            for (int r = 0; r < 3; ++r)
                p[r] += w * (m[4 * r] * v.x + m[4 * r + 1] * v.y + m[4 * r + 2] * v.z + m[4 * r + 3]);
        }
        d.c[i] = {p[0], p[1], p[2]};
    }
}

/// The plain one-thread loop in float: dual quaternion.
void plainDqs(SkinData& d) {
    for (std::size_t i = 0; i < d.v.size(); ++i) {
        const float* f = d.dq.data() + 8 * d.idx[i * kK];
        float b[8] = {0, 0, 0, 0, 0, 0, 0, 0};
        for (std::size_t k = 0; k < kK; ++k) {
            const float* q = d.dq.data() + 8 * d.idx[i * kK + k];
            float w = d.w[i * kK + k];
            if (f[0] * q[0] + f[1] * q[1] + f[2] * q[2] + f[3] * q[3] < 0) w = -w;
            for (int j = 0; j < 8; ++j) b[j] += w * q[j];
        }
        const float s = 1 / std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2] + b[3] * b[3]);
        for (float& e : b) e *= s;
        const Vec3 v = d.v[i];
        const float x = b[0], y = b[1], z = b[2], w = b[3];
        // v + 2 u x (u x v + w v), then 2 (w d - dw u + u x d)
        const float cx = y * v.z - z * v.y + w * v.x, cy = z * v.x - x * v.z + w * v.y;
        const float cz = x * v.y - y * v.x + w * v.z;
        const float tx = 2 * (w * b[4] - b[7] * x + y * b[6] - z * b[5]);
        const float ty = 2 * (w * b[5] - b[7] * y + z * b[4] - x * b[6]);
        const float tz = 2 * (w * b[6] - b[7] * z + x * b[5] - y * b[4]);
        d.c[i] = {v.x + 2 * (y * cz - z * cy) + tx, v.y + 2 * (z * cx - x * cz) + ty, v.z + 2 * (x * cy - y * cx) + tz};
    }
}

}  // namespace

const std::vector<std::string>& skinOps() {
    static const std::vector<std::string> ops = {"skin_lbs", "skin_dqs"};
    return ops;
}

bool skinCase(const std::string& op, Context& ctx, std::size_t n, Case& out) {
    if (op != "skin_lbs" && op != "skin_dqs") return false;
    const SkinMethod m = op == "skin_lbs" ? SkinMethod::linear : SkinMethod::dualQuaternion;
    auto d = makeSkin(n);
    SkinData* p = d.get();
    Case c;
    c.keep = d;
    c.items = double(n);
    c.bytes = bytesPerItem(op) * double(n);
    c.gpu = [p, &ctx, m] { gpu::skin(ctx, m, p->rig(), p->t, p->g); };
    c.check = [p, &ctx, m] {
        gpu::skin(ctx, m, p->rig(), p->t, p->g);
        const std::size_t s = std::min<std::size_t>(p->v.size(), 4096);
        std::vector<Vec3d> v(s), ref(s);
        for (std::size_t i = 0; i < s; ++i) v[i] = {p->v[i].x, p->v[i].y, p->v[i].z};
        const std::vector<double> w(p->w.begin(), p->w.begin() + std::ptrdiff_t(s * kK)), t(p->t.begin(), p->t.end());
        cpu::skin<double>(m, SkinRigT<double>{v, std::span(p->idx).first(s * kK), w, kK, kB}, t, ref);
        CheckResult r{0, kSkinRelTol, "skinned points vs the CPU reference (per max(1, |p|))"};
        for (std::size_t i = 0; i < s; ++i) {
            const Vec3& g = p->g[i];
            const Vec3d& q = ref[i];
            const double e = std::max({std::fabs(g.x - q.x), std::fabs(g.y - q.y), std::fabs(g.z - q.z)}) /
                             std::max(1.0, std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z));
            if (std::isnan(e) || e > r.worst) r.worst = std::isnan(e) ? INFINITY : e;
        }
        return r;
    };
    c.baselines.push_back({"cpu_ref", [p, m] { cpu::skin<float>(m, p->rig(), p->t, p->c); }});
    c.baselines.push_back({"plain_loop", [p, m] { m == SkinMethod::linear ? plainLbs(*p) : plainDqs(*p); }});
    out = std::move(c);
    return true;
}

}  // namespace quatvk::bench
