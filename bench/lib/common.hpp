// Shared by the bench case families and the runner: data generators, the reference check, Case.
// Internal to quatvk_bench_lib.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "quatvk/compare.hpp"
#include "quatvk/context.hpp"
#include "quatvk/types.hpp"

namespace quatvk::bench {

using Clock = std::chrono::steady_clock;
inline double now() { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); }

inline double median(std::vector<double> v) {
    if (v.empty()) return std::nan("");
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

inline volatile double gSink = 0;

// ---- data ---------------------------------------------------------------------------------------
struct Rng {  // splitmix64: fast enough for 2^24-element inputs
    std::uint64_t state;
    std::uint64_t next() {
        std::uint64_t z = (state += 0x9e3779b97f4a7c15ull);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
        return z ^ (z >> 31);
    }
    double u() { return double(next() >> 11) * 0x1.0p-53; }  // [0, 1)
    double s() { return 2 * u() - 1; }                       // [-1, 1)
};

inline Quatd unitd(Rng& r) {  // uniform on S3 (rejection from the 4-ball)
    for (;;) {
        double x = r.s(), y = r.s(), z = r.s(), w = r.s(), n2 = x * x + y * y + z * z + w * w;
        if (n2 > 1e-4 && n2 <= 1) {
            double k = 1 / std::sqrt(n2);
            return {x * k, y * k, z * k, w * k};
        }
    }
}
inline Quat unit(Rng& r) {
    Quatd q = unitd(r);
    return {float(q.x), float(q.y), float(q.z), float(q.w)};
}
inline std::vector<Quat> quats(std::size_t n, std::uint64_t seed) {
    Rng r{seed};
    std::vector<Quat> q(n);
    for (auto& e : q) e = unit(r);
    return q;
}

inline Quatd D(const Quat& q) { return {q.x, q.y, q.z, q.w}; }
inline Vec3d D(const Vec3& v) { return {v.x, v.y, v.z}; }
inline Mat3d D(const Mat3& m) {
    Mat3d d;
    for (int k = 0; k < 9; ++k) d.m[k] = m.m[k];
    return d;
}
inline AxisAngled D(const AxisAngle& a) { return {a.x, a.y, a.z, a.angle}; }
inline glm::quat G(const Quat& q) { return glm::quat(q.w, q.x, q.y, q.z); }  // glm's constructor takes w first

/// Indices checked against the double reference: all up to 2^20, else an even stride of 2^20.
inline std::vector<std::size_t> sampleIdx(std::size_t n) {
    const std::size_t step = std::max<std::size_t>(1, n >> 20);
    std::vector<std::size_t> i;
    for (std::size_t k = 0; k < n; k += step) i.push_back(k);
    return i;
}
template <class T, class F> auto gather(const std::vector<T>& v, const std::vector<std::size_t>& idx, F f) {
    std::vector<decltype(f(v[0]))> o;
    o.reserve(idx.size());
    for (auto i : idx) o.push_back(f(v[v.size() == 1 ? 0 : i]));
    return o;
}

/// Rotation angle of a^-1 b, sign-invariant, accurate near 0.
inline double angle(const Quatd& a, const Quatd& b) { return compare::rotationAngle(a, b); }

// ---- one (op, size) case ------------------------------------------------------------------------
struct CheckResult {
    double worst = 0, tol = 0;
    std::string what;
};

struct Case {
    double items = 0;
    double bytes = 0;              ///< bytes read + written by one call (float32 data)
    std::function<void()> gpu;     ///< the call as a steady-state user makes it (workspace where the API has one)
    std::function<void()> gpuE2e;  ///< the free function (fresh buffers); empty = gpu is already that call
    std::function<CheckResult()> check;
    std::vector<std::pair<std::string, std::function<void()>>> baselines;
    std::shared_ptr<void> keep;  ///< the data the functions use
};

template <class Got, class Ref, class E>
CheckResult worstOf(const std::vector<Got>& got, const std::vector<std::size_t>& idx, const std::vector<Ref>& ref,
                    E err, double tol, const char* what) {
    CheckResult r{0, tol, what};
    for (std::size_t k = 0; k < idx.size(); ++k) {
        double e = err(got[idx[k]], ref[k]);
        if (std::isnan(e) || e > r.worst) r.worst = std::isnan(e) ? INFINITY : e;
    }
    return r;
}

inline const EulerSeq kSeq = EulerSeq::parse("xyz");

// Element-wise ops with one input: the GPU call, the CPU reference (float spans, double math),
// the check against the double reference on a sample.
template <class In, class Out> struct Unary {
    std::vector<In> in;
    std::vector<Out> out, cout;
};

template <class In, class Out, class GF, class CF, class RF, class EF>
Case unaryCase(Context& ctx, std::vector<In> input, double bytesPerItem, GF g, CF cf, RF ref, EF err, double tol,
               const char* what) {
    auto d = std::make_shared<Unary<In, Out>>();
    d->in = std::move(input);
    const std::size_t n = d->in.size();
    d->out.resize(n);
    d->cout.resize(n);
    Case c;
    c.keep = d;
    c.items = double(n);
    c.bytes = bytesPerItem * double(n);
    Unary<In, Out>* p = d.get();
    c.gpu = [p, &ctx, g] { g(ctx, std::span<const In>(p->in), std::span<Out>(p->out)); };
    c.check = [p, gpuFn = c.gpu, ref, err, tol, what] {
        gpuFn();
        auto idx = sampleIdx(p->in.size());
        return worstOf(p->out, idx, ref(p->in, idx), err, tol, what);
    };
    c.baselines.push_back({"cpu_ref", [p, cf] { cf(std::span<const In>(p->in), std::span<Out>(p->cout)); }});
    return c;
}

}  // namespace quatvk::bench
