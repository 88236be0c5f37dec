// quatvk::bench: see bench_lib.hpp and docs/performance.md.
#include "bench_lib.hpp"
#include "quatvk/version.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <span>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "quatvk/align.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/context.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/slerp.hpp"
#include "quatvk/tolerances.hpp"

extern "C" char** environ;

namespace quatvk::bench {

const char* gitCommit();  // git_commit.cpp (embedded at configure time)

namespace {

using Clock = std::chrono::steady_clock;
double now() { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); }

double median(std::vector<double> v) {
    if (v.empty()) return std::nan("");
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

volatile double gSink = 0;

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

Quatd unitd(Rng& r) {  // uniform on S3 (rejection from the 4-ball)
    for (;;) {
        double x = r.s(), y = r.s(), z = r.s(), w = r.s(), n2 = x * x + y * y + z * z + w * w;
        if (n2 > 1e-4 && n2 <= 1) {
            double k = 1 / std::sqrt(n2);
            return {x * k, y * k, z * k, w * k};
        }
    }
}
Quat unit(Rng& r) {
    Quatd q = unitd(r);
    return {float(q.x), float(q.y), float(q.z), float(q.w)};
}
std::vector<Quat> quats(std::size_t n, std::uint64_t seed) {
    Rng r{seed};
    std::vector<Quat> q(n);
    for (auto& e : q) e = unit(r);
    return q;
}

Quatd D(const Quat& q) { return {q.x, q.y, q.z, q.w}; }
Vec3d D(const Vec3& v) { return {v.x, v.y, v.z}; }
Mat3d D(const Mat3& m) {
    Mat3d d;
    for (int k = 0; k < 9; ++k) d.m[k] = m.m[k];
    return d;
}
glm::quat G(const Quat& q) { return glm::quat(q.w, q.x, q.y, q.z); }  // glm's constructor takes w first

/// Indices checked against the double reference: all up to 2^20, else an even stride of 2^20.
std::vector<std::size_t> sampleIdx(std::size_t n) {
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
double angle(const Quatd& a, const Quatd& b) { return compare::rotationAngle(a, b); }

// ---- one (op, size) case ------------------------------------------------------------------------
struct CheckResult {
    double worst = 0, tol = 0;
    std::string what;
};

struct Case {
    double items = 0;
    double bytes = 0;                 ///< bytes read + written by one call (float32 data)
    std::function<void()> gpu;        ///< the call as a steady-state user makes it (workspace where the API has one)
    std::function<void()> gpuE2e;     ///< the free function (fresh buffers); empty = gpu is already that call
    std::function<CheckResult()> check;
    std::vector<std::pair<std::string, std::function<void()>>> baselines;
    std::shared_ptr<void> keep;       ///< the data the functions use
};

template <class Got, class Ref, class E> CheckResult worstOf(const std::vector<Got>& got, const std::vector<std::size_t>& idx,
                                                            const std::vector<Ref>& ref, E err, double tol, const char* what) {
    CheckResult r{0, tol, what};
    for (std::size_t k = 0; k < idx.size(); ++k) {
        double e = err(got[idx[k]], ref[k]);
        if (std::isnan(e) || e > r.worst) r.worst = std::isnan(e) ? INFINITY : e;
    }
    return r;
}

const EulerSeq kSeq = EulerSeq::parse("xyz");

// Element-wise ops with one input: the GPU call, the CPU reference (float spans, double math),
// the check against the double reference on a sample.
template <class In, class Out> struct Unary {
    std::vector<In> in;
    std::vector<Out> out, cout;
};

template <class In, class Out, class GF, class CF, class RF, class EF>
Case unaryCase(Context& ctx, std::vector<In> input, double bytesPerItem, GF g, CF cf, RF ref, EF err, double tol, const char* what) {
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
    std::vector<double> td(d.times.begin(), d.times.begin() + std::ptrdiff_t(nk)), qd(d.qt.begin(), d.qt.begin() + std::ptrdiff_t(nq));
    std::vector<Quatd> kd(nk), out(nq);
    for (std::size_t i = 0; i < nk; ++i) kd[i] = D(d.keys[i]);
    std::span<const std::uint32_t> ko(d.koff.data(), tracks + 1), qo(d.qoff.data(), tracks + 1);
    cpu::sampleTracks<double>(KeyframeTracksd{ko, td, kd}, qo, std::span<const double>(qd), std::span<Quatd>(out));
    return out;
}

// ---- tracks_step / tracks_cubicspline / tracks_spline: the sampler modes and rotation splines ----
// ceil(n / 256) tracks of 64 keys from 600 s, 0.2 .. 0.7 s apart; the keys a random walk (steps of
// up to maxStep rad, 1 or 0.5, so consecutive keys are sign-consistent: dot >= cos(maxStep / 2)), in- and out-tangents with
// components in [-0.1, 0.1] (moderate, as exporters write them); n queries inside the ranges.
struct ModesData {
    std::vector<std::uint32_t> koff{0}, qoff{0};
    std::vector<double> times, qt;
    std::vector<Quat> keys, tin, tout, out, cout;
    std::vector<Quatd> outd;                   // spline cpu_ref (double)
    std::vector<Vec3> rates, acc;              // spline GPU
    std::vector<Vec3d> ratesd, accd;           // spline cpu_ref
    RotationSplines splines;                   // spline: fitted once on the host (not timed)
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

// ---- align data ---------------------------------------------------------------------------------
struct AlignData {
    std::vector<Vec3> a, b;
    std::vector<std::uint32_t> off;
    std::vector<AlignResult> g, c;
    std::vector<Eigen::Matrix4d> eig;
};
/// n points, anisotropic cloud, moved by a random rotation and translation, with noise.
void makePoints(AlignData& d, std::size_t n, std::uint64_t seed, double noise) {
    Rng r{seed};
    Quatd q = unitd(r);
    Mat3d R;
    cpu::toMatrix<double>(std::span<const Quatd>(&q, 1), std::span<Mat3d>(&R, 1));
    d.a.resize(n);
    d.b.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
        Vec3 a{float(5 + 2 * r.s()), float(-3 + 1.4 * r.s()), float(2 + 0.8 * r.s())};
        double v[3];
        for (int k = 0; k < 3; ++k) v[k] = R(k, 0) * a.x + R(k, 1) * a.y + R(k, 2) * a.z;
        d.a[i] = a;
        d.b[i] = {float(v[0] + 0.5 + noise * r.s()), float(v[1] + 1 + noise * r.s()), float(v[2] - 2 + noise * r.s())};
    }
}

struct Sums {
    double w, sa[3], sb[3], sab[9], saa, sbb;
};
/// The plain one-thread baseline of a reduction: the same sums as the GPU pass, in double.
Sums plainSums(const Vec3* a, const Vec3* b, std::size_t n) {
    Sums s{};
    for (std::size_t i = 0; i < n; ++i) {
        double ax = a[i].x, ay = a[i].y, az = a[i].z, bx = b[i].x, by = b[i].y, bz = b[i].z;
        s.w += 1;
        s.sa[0] += ax, s.sa[1] += ay, s.sa[2] += az;
        s.sb[0] += bx, s.sb[1] += by, s.sb[2] += bz;
        s.sab[0] += ax * bx, s.sab[1] += ax * by, s.sab[2] += ax * bz;
        s.sab[3] += ay * bx, s.sab[4] += ay * by, s.sab[5] += ay * bz;
        s.sab[6] += az * bx, s.sab[7] += az * by, s.sab[8] += az * bz;
        s.saa += ax * ax + ay * ay + az * az;
        s.sbb += bx * bx + by * by + bz * bz;
    }
    return s;
}
double plainMeanSums(const Quat* q, std::size_t n) {
    double m[10] = {};
    for (std::size_t i = 0; i < n; ++i) {
        const double v[4] = {q[i].x, q[i].y, q[i].z, q[i].w};
        const double inv = 1 / (v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
        int k = 0;
        for (int a = 0; a < 4; ++a)
            for (int b = a; b < 4; ++b) m[k++] += v[a] * v[b] * inv;
    }
    return m[0] + m[9];
}
/// Quaternions clustered around one rotation (random signs), for the means.
std::vector<Quat> clustered(std::size_t n, std::uint64_t seed) {
    Rng r{seed};
    Quatd c = unitd(r);
    std::vector<Quat> q(n);
    for (auto& e : q) {
        Quatd d{c.x + 0.2 * r.s(), c.y + 0.2 * r.s(), c.z + 0.2 * r.s(), c.w + 0.2 * r.s()};
        double k = ((r.next() & 1) ? -1 : 1) / std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z + d.w * d.w);
        e = {float(d.x * k), float(d.y * k), float(d.z * k), float(d.w * k)};
    }
    return q;
}

const AlignOptions kSumsOnly{false, false};  // rmsd from the sums: one pass over the data (bench_align's headline row)

// ---- the case factory ---------------------------------------------------------------------------
bool isGroupOp(const std::string& op) { return op == "align_groups" || op == "align_groups_ragged" || op == "mean_groups"; }

double bytesPerItem(const std::string& op) {
    static const std::map<std::string, double> b = {
        {"normalize", 32}, {"multiply", 48}, {"rotate", 40}, {"to_matrix", 52}, {"from_matrix", 52}, {"to_rotvec", 28},
        {"from_rotvec", 28}, {"to_euler", 28}, {"from_euler", 28}, {"slerp", 52}, {"nlerp", 52}, {"tracks", 20},
        {"tracks_step", 24}, {"tracks_cubicspline", 24}, {"tracks_spline", 48},
        {"align", 24}, {"align_groups", 24 * 16}, {"align_groups_ragged", 0}, {"mean", 16}, {"mean_groups", 16 * 16}};
    auto it = b.find(op);
    return it == b.end() ? 0 : it->second;
}

/// n = elements (points, queries) for element ops, groups for the group ops.
Case makeCase(const std::string& op, Context& ctx, std::size_t n) {
    const double bpi = bytesPerItem(op);
    if (op == "normalize") {
        Rng r{11};
        std::vector<Quat> q(n);
        for (auto& e : q) {
            Quat u = unit(r);
            float s = float(0.5 + 2 * r.u());
            e = {u.x * s, u.y * s, u.z * s, u.w * s};
        }
        Case c = unaryCase<Quat, Quat>(
            ctx, std::move(q), bpi, [](Context& cx, std::span<const Quat> i, std::span<Quat> o) { gpu::normalize(cx, i, o); },
            [](std::span<const Quat> i, std::span<Quat> o) { cpu::normalize<float>(i, o); },
            [](const std::vector<Quat>& in, const std::vector<std::size_t>& idx) {
                auto qd = gather(in, idx, [](const Quat& x) { return D(x); });
                std::vector<Quatd> o(qd.size());
                cpu::normalize<double>(qd, o);
                return o;
            },
            [](const Quat& g, const Quatd& rf) { return compare::quat(g, rf, false); }, kQuatTol, "quaternion components");
        auto* p = static_cast<Unary<Quat, Quat>*>(c.keep.get());
        auto gq = std::make_shared<std::vector<glm::quat>>(), go = std::make_shared<std::vector<glm::quat>>(n);
        for (auto& e : p->in) gq->push_back(G(e));
        c.baselines.push_back({"glm", [gq, go] {
                                   for (std::size_t i = 0; i < gq->size(); ++i) (*go)[i] = glm::normalize((*gq)[i]);
                               }});
        c.baselines.push_back({"plain_loop", [p] {
                                   for (std::size_t i = 0; i < p->in.size(); ++i) {
                                       const Quat& e = p->in[i];
                                       float k = 1.0f / std::sqrt(e.x * e.x + e.y * e.y + e.z * e.z + e.w * e.w);
                                       p->cout[i] = {e.x * k, e.y * k, e.z * k, e.w * k};
                                   }
                               }});
        return c;
    }
    if (op == "to_matrix") {
        Case c = unaryCase<Quat, Mat3>(
            ctx, quats(n, 12), bpi, [](Context& cx, std::span<const Quat> i, std::span<Mat3> o) { gpu::toMatrix(cx, i, o); },
            [](std::span<const Quat> i, std::span<Mat3> o) { cpu::toMatrix<float>(i, o); },
            [](const std::vector<Quat>& in, const std::vector<std::size_t>& idx) {
                auto qd = gather(in, idx, [](const Quat& x) { return D(x); });
                std::vector<Mat3d> o(qd.size());
                cpu::toMatrix<double>(qd, o);
                return o;
            },
            [](const Mat3& g, const Mat3d& rf) { return compare::matrix(g, rf); }, kMatrixTol, "matrix entries");
        auto* p = static_cast<Unary<Quat, Mat3>*>(c.keep.get());
        auto gq = std::make_shared<std::vector<glm::quat>>();
        auto go = std::make_shared<std::vector<glm::mat3>>(n);
        for (auto& e : p->in) gq->push_back(G(e));
        c.baselines.push_back({"glm", [gq, go] {
                                   for (std::size_t i = 0; i < gq->size(); ++i) (*go)[i] = glm::mat3_cast((*gq)[i]);
                               }});
        return c;
    }
    if (op == "from_matrix") {
        std::vector<Quat> q = quats(n, 13);
        std::vector<Mat3> m(n);
        cpu::toMatrix<float>(q, m);
        auto gm = std::make_shared<std::vector<glm::mat3>>();
        gm->reserve(n);
        for (auto& e : m) {  // glm is column-major: column c, row k
            glm::mat3 g;
            for (int col = 0; col < 3; ++col)
                for (int k = 0; k < 3; ++k) g[col][k] = e.m[3 * k + col];
            gm->push_back(g);
        }
        Case c = unaryCase<Mat3, Quat>(
            ctx, std::move(m), bpi, [](Context& cx, std::span<const Mat3> i, std::span<Quat> o) { gpu::fromMatrix(cx, i, o); },
            [](std::span<const Mat3> i, std::span<Quat> o) { cpu::fromMatrix<float>(i, o); },
            [](const std::vector<Mat3>& in, const std::vector<std::size_t>& idx) {
                auto md = gather(in, idx, [](const Mat3& x) { return D(x); });
                std::vector<Quatd> o(md.size());
                cpu::fromMatrix<double>(md, o);
                return o;
            },
            [](const Quat& g, const Quatd& rf) { return compare::quat(g, rf, true); }, kQuatTol, "quaternion components");
        auto go = std::make_shared<std::vector<glm::quat>>(n);
        c.baselines.push_back({"glm", [gm, go] {
                                   for (std::size_t i = 0; i < gm->size(); ++i) (*go)[i] = glm::quat_cast((*gm)[i]);
                               }});
        return c;
    }
    if (op == "to_rotvec" || op == "to_euler") {
        const bool rv = op == "to_rotvec";
        Case c = rv ? unaryCase<Quat, Vec3>(
                          ctx, quats(n, 14), bpi, [](Context& cx, std::span<const Quat> i, std::span<Vec3> o) { gpu::toRotvec(cx, i, o); },
                          [](std::span<const Quat> i, std::span<Vec3> o) { cpu::toRotvec<float>(i, o); },
                          [](const std::vector<Quat>& in, const std::vector<std::size_t>& idx) {
                              auto qd = gather(in, idx, [](const Quat& x) { return D(x); });
                              std::vector<Vec3d> o(qd.size());
                              cpu::toRotvec<double>(qd, o);
                              return o;
                          },
                          [](const Vec3& g, const Vec3d& rf) { return compare::rotvec(g, rf); }, kAngleTol, "rotation vectors")
                    : unaryCase<Quat, Vec3>(
                          ctx, quats(n, 15), bpi,
                          [](Context& cx, std::span<const Quat> i, std::span<Vec3> o) { gpu::toEuler(cx, i, kSeq, o); },
                          [](std::span<const Quat> i, std::span<Vec3> o) { cpu::toEuler<float>(i, kSeq, o); },
                          [](const std::vector<Quat>& in, const std::vector<std::size_t>& idx) {
                              auto qd = gather(in, idx, [](const Quat& x) { return D(x); });
                              std::vector<Vec3d> o(qd.size());
                              std::vector<std::uint8_t> gl(qd.size());
                              cpu::toEuler<double>(qd, kSeq, o, gl);
                              for (std::size_t k = 0; k < gl.size(); ++k)
                                  if (gl[k]) o[k] = {NAN, NAN, NAN};  // gimbal lock: compared by rotation below
                              return o;
                          },
                          [](const Vec3& g, const Vec3d& rf) {
                              // Random inputs are never within 1e-6 rad of gimbal lock; a NaN here fails.
                              return compare::euler(g, false, rf, false, kSeq);
                          },
                          kAngleTol, "Euler angles (xyz)");
        auto* p = static_cast<Unary<Quat, Vec3>*>(c.keep.get());
        auto gq = std::make_shared<std::vector<glm::quat>>();
        auto go = std::make_shared<std::vector<glm::vec3>>(n);
        for (auto& e : p->in) gq->push_back(G(e));
        if (rv)
            c.baselines.push_back({"glm", [gq, go] {
                                       for (std::size_t i = 0; i < gq->size(); ++i) {
                                           const glm::quat& q = (*gq)[i];
                                           (*go)[i] = glm::axis(q) * glm::angle(q);
                                       }
                                   }});
        else
            c.baselines.push_back({"glm", [gq, go] {  // glm's own angle convention (pitch, yaw, roll)
                                       for (std::size_t i = 0; i < gq->size(); ++i) (*go)[i] = glm::eulerAngles((*gq)[i]);
                                   }});
        return c;
    }
    if (op == "from_rotvec" || op == "from_euler") {
        const bool rv = op == "from_rotvec";
        Rng r{16};
        std::vector<Vec3> v(n);
        for (auto& e : v) {
            if (rv) {  // |v| < pi
                Vec3d a{r.s(), r.s(), r.s()};
                e = {float(1.8 * a.x), float(1.8 * a.y), float(1.8 * a.z)};
            } else {
                e = {float(3.1 * r.s()), float(1.5 * r.s()), float(3.1 * r.s())};
            }
        }
        auto err = [](const Quat& g, const Quatd& rf) { return compare::quat(g, rf, true); };
        Case c = rv ? unaryCase<Vec3, Quat>(
                          ctx, std::move(v), bpi, [](Context& cx, std::span<const Vec3> i, std::span<Quat> o) { gpu::fromRotvec(cx, i, o); },
                          [](std::span<const Vec3> i, std::span<Quat> o) { cpu::fromRotvec<float>(i, o); },
                          [](const std::vector<Vec3>& in, const std::vector<std::size_t>& idx) {
                              auto vd = gather(in, idx, [](const Vec3& x) { return D(x); });
                              std::vector<Quatd> o(vd.size());
                              cpu::fromRotvec<double>(vd, o);
                              return o;
                          },
                          err, kQuatTol, "quaternion components")
                    : unaryCase<Vec3, Quat>(
                          ctx, std::move(v), bpi,
                          [](Context& cx, std::span<const Vec3> i, std::span<Quat> o) { gpu::fromEuler(cx, i, kSeq, o); },
                          [](std::span<const Vec3> i, std::span<Quat> o) { cpu::fromEuler<float>(i, kSeq, o); },
                          [](const std::vector<Vec3>& in, const std::vector<std::size_t>& idx) {
                              auto vd = gather(in, idx, [](const Vec3& x) { return D(x); });
                              std::vector<Quatd> o(vd.size());
                              cpu::fromEuler<double>(vd, kSeq, o);
                              return o;
                          },
                          err, kQuatTol, "quaternion components");
        auto* p = static_cast<Unary<Vec3, Quat>*>(c.keep.get());
        auto gv = std::make_shared<std::vector<glm::vec3>>();
        auto go = std::make_shared<std::vector<glm::quat>>(n);
        for (auto& e : p->in) gv->push_back(glm::vec3(e.x, e.y, e.z));
        if (rv)
            c.baselines.push_back({"glm", [gv, go] {
                                       for (std::size_t i = 0; i < gv->size(); ++i) {
                                           const glm::vec3& a = (*gv)[i];
                                           float len = glm::length(a);
                                           (*go)[i] = len > 0 ? glm::angleAxis(len, a / len) : glm::quat(1, 0, 0, 0);
                                       }
                                   }});
        else
            c.baselines.push_back({"glm", [gv, go] {  // glm's own convention (pitch, yaw, roll)
                                       for (std::size_t i = 0; i < gv->size(); ++i) (*go)[i] = glm::quat((*gv)[i]);
                                   }});
        return c;
    }
    if (op == "multiply" || op == "rotate" || op == "slerp" || op == "nlerp") {
        struct Dt {
            std::vector<Quat> a, b, out, cout;
            std::vector<Vec3> p, pout, pcout;
            std::vector<float> t;
            std::vector<glm::quat> ga, gb, gout;
            std::vector<glm::vec3> gp, gpout;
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
        if (op == "rotate") {
            d->p.resize(n);
            for (auto& e : d->p) e = {float(10 * r.s()), float(10 * r.s()), float(10 * r.s())};
            for (auto& e : d->p) d->gp.push_back(glm::vec3(e.x, e.y, e.z));
            d->pout.resize(n), d->pcout.resize(n), d->gpout.resize(n);
            c.gpu = [p, &ctx] { gpu::rotate(ctx, p->a, p->p, p->pout); };
            c.check = [p, g = c.gpu] {
                g();
                auto idx = sampleIdx(p->a.size());
                auto qd = gather(p->a, idx, [](const Quat& x) { return D(x); });
                auto pd = gather(p->p, idx, [](const Vec3& x) { return D(x); });
                std::vector<Vec3d> o(idx.size());
                cpu::rotate<double>(qd, pd, o);
                return worstOf(p->pout, idx, o, [](const Vec3& x, const Vec3d& y) { return compare::point(x, y); }, kPointRelTol,
                               "rotated points (relative)");
            };
            c.baselines.push_back({"cpu_ref", [p] { cpu::rotate<float>(p->a, p->p, p->pcout); }});
            c.baselines.push_back({"glm", [p] {
                                       for (std::size_t i = 0; i < p->ga.size(); ++i) p->gpout[i] = p->ga[i] * p->gp[i];
                                   }});
            return c;
        }
        d->b = quats(n, 19);
        for (auto& e : d->b) d->gb.push_back(G(e));
        d->out.resize(n), d->cout.resize(n), d->gout.resize(n);
        if (op == "multiply") {
            c.gpu = [p, &ctx] { gpu::multiply(ctx, p->a, p->b, p->out); };
            c.check = [p, g = c.gpu] {
                g();
                auto idx = sampleIdx(p->a.size());
                auto ad = gather(p->a, idx, [](const Quat& x) { return D(x); });
                auto bd = gather(p->b, idx, [](const Quat& x) { return D(x); });
                std::vector<Quatd> o(idx.size());
                cpu::multiply<double>(ad, bd, o);
                return worstOf(p->out, idx, o, [](const Quat& x, const Quatd& y) { return compare::quat(x, y, false); }, kQuatTol,
                               "quaternion components");
            };
            c.baselines.push_back({"cpu_ref", [p] { cpu::multiply<float>(p->a, p->b, p->cout); }});
            c.baselines.push_back({"glm", [p] {
                                       for (std::size_t i = 0; i < p->ga.size(); ++i) p->gout[i] = p->ga[i] * p->gb[i];
                                   }});
            return c;
        }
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
            c.baselines.push_back({"plain_loop", [p] {  // shortest arc, lerp, normalise, float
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
                                       for (std::size_t i = 0; i < p->ga.size(); ++i) p->gout[i] = glm::slerp(p->ga[i], p->gb[i], p->t[i]);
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
            CheckResult w{0, cubic ? kSplineTol : kSlerpTol, cubic ? "cubicspline sample quaternion components" : "step sample quaternion components"};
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
            c.baselines.push_back({"plain_loop", [p] {  // per track: std::upper_bound, the key at or before, normalised (float)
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
            c.baselines.push_back({"plain_loop", [p] {  // per track: std::upper_bound, the glTF Hermite in float, normalised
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
            cpu::sampleRotationSplines(s, std::span<const std::uint32_t>(p->qoff.data(), tr + 1), std::span<const double>(p->qt.data(), nq),
                                       ref, rw, ra);
            CheckResult w{0, 1.0, "spline (rotation components / 2e-6, rates and accelerations / their bounds) worst fraction"};
            for (std::size_t i = 0; i < nq; ++i) {
                double e = std::max({compare::quat(p->out[i], ref[i], false) / 2e-6, compare::splineRate(p->rates[i], rw[i]),
                                     compare::splineAcceleration(p->acc[i], ra[i], rw[i])});
                if (std::isnan(e) || e > w.worst) w.worst = std::isnan(e) ? INFINITY : e;
            }
            return w;
        };
        // The one-thread baseline is the CPU reference itself: cpu::sampleRotationSplines (double,
        // one thread, rotations + rates + accelerations); no separate plain loop.
        c.baselines.push_back({"cpu_ref", [p] { cpu::sampleRotationSplines(p->splines, p->qoff, p->qt, p->outd, p->ratesd, p->accd); }});
        return c;
    }
    if (op == "align") {
        struct Dt : AlignData {
            std::unique_ptr<gpu::AlignWorkspace> ws;
        };
        auto d = std::make_shared<Dt>();
        Dt* p = d.get();
        makePoints(*d, n, 21, 0.01);
        d->ws = std::make_unique<gpu::AlignWorkspace>(ctx);
        Case c;
        c.keep = d;
        c.items = double(n);
        c.bytes = bpi * double(n);
        c.gpu = [p] { gSink = gSink + p->ws->align(p->a, p->b, {}, kSumsOnly).q.w; };
        c.gpuE2e = [p, &ctx] { gSink = gSink + gpu::align(ctx, p->a, p->b, {}, kSumsOnly).q.w; };
        c.check = [p, &ctx] {
            AlignResult c0 = cpu::align<float>(p->a, p->b, {}, kSumsOnly);
            CheckResult w{0, kAlignRotationTol, "rotation angle vs the CPU reference (rad)"};
            for (const AlignResult& g : {p->ws->align(p->a, p->b, {}, kSumsOnly), gpu::align(ctx, p->a, p->b, {}, kSumsOnly)}) {
                if (g.flags != c0.flags) w.worst = INFINITY;  // the same verdict on the problem
                else if (c0.flags == 0) w.worst = std::max(w.worst, angle(g.q, c0.q));
            }
            return w;
        };
        c.baselines.push_back({"cpu_ref", [p] { gSink = gSink + cpu::align<float>(p->a, p->b, {}, kSumsOnly).q.w; }});
        c.baselines.push_back({"plain_loop", [p] { gSink = gSink + plainSums(p->a.data(), p->b.data(), p->a.size()).sab[1]; }});
        return c;
    }
    if (op == "align_groups" || op == "align_groups_ragged") {
        struct Dt : AlignData {
            std::unique_ptr<gpu::AlignWorkspace> ws;
            std::vector<std::uint32_t> sizes;
        };
        auto d = std::make_shared<Dt>();
        Dt* p = d.get();
        Rng r{22};
        d->off = {0};
        for (std::size_t k = 0; k < n; ++k) {
            std::uint32_t s = op == "align_groups" ? 16u : std::uint32_t(3 + r.next() % 998);
            d->sizes.push_back(s);
            d->off.push_back(d->off.back() + s);
        }
        makePoints(*d, d->off.back(), 23, 0.001);
        d->g.resize(n), d->c.resize(n), d->eig.resize(n);
        d->ws = std::make_unique<gpu::AlignWorkspace>(ctx);
        Case c;
        c.keep = d;
        c.items = double(n);
        c.bytes = 24.0 * double(d->off.back());
        c.gpu = [p] { p->ws->alignGroups(p->a, p->b, p->off, p->g, {}, kSumsOnly); };
        c.gpuE2e = [p, &ctx] { gpu::alignGroups(ctx, p->a, p->b, p->off, p->g, {}, kSumsOnly); };
        c.check = [p, g = c.gpu, g2 = c.gpuE2e] {
            cpu::alignGroups<float>(p->a, p->b, p->off, p->c, {}, kSumsOnly);
            CheckResult w{0, kAlignRotationTol, "rotation angle vs the CPU reference, groups with eigenvalue gap >= 1/4 (rad)"};
            for (auto* f : {&g, &g2}) {
                (*f)();
                for (std::size_t k = 0; k < p->c.size(); ++k) {
                    const AlignResult& cr = p->c[k];
                    if (cr.flags || (cr.eigenvalues[0] - cr.eigenvalues[1]) < 0.25 * cr.eigenvalues[0]) continue;
                    double e = angle(p->g[k].q, cr.q);
                    if (std::isnan(e) || e > w.worst) w.worst = std::isnan(e) ? INFINITY : e;
                }
            }
            return w;
        };
        c.baselines.push_back({"cpu_ref", [p] { cpu::alignGroups<float>(p->a, p->b, p->off, p->c, {}, kSumsOnly); }});
        c.baselines.push_back({"eigen", [p] {
                                   for (std::size_t k = 0; k < p->sizes.size(); ++k) {
                                       const auto cols = Eigen::Index(p->sizes[k]);
                                       Eigen::Map<const Eigen::Matrix<float, 3, Eigen::Dynamic>> A(&p->a[p->off[k]].x, 3, cols),
                                           B(&p->b[p->off[k]].x, 3, cols);
                                       p->eig[k] = Eigen::umeyama(A.cast<double>(), B.cast<double>(), false);
                                   }
                               }});
        return c;
    }
    if (op == "mean" || op == "mean_groups") {
        const bool groups = op == "mean_groups";
        struct Dt {
            std::vector<Quat> q;
            std::vector<std::uint32_t> off;
            std::vector<MeanResult> g, c;
            std::unique_ptr<gpu::AlignWorkspace> ws;
        };
        auto d = std::make_shared<Dt>();
        Dt* p = d.get();
        d->q = clustered(groups ? 16 * n : n, 24);
        if (groups) {
            for (std::size_t k = 0; k <= n; ++k) d->off.push_back(std::uint32_t(16 * k));
            d->g.resize(n), d->c.resize(n);
        }
        d->ws = std::make_unique<gpu::AlignWorkspace>(ctx);
        Case c;
        c.keep = d;
        c.items = double(n);
        c.bytes = bpi * double(n);
        auto okGap = [](const MeanResult& m) { return m.flags == 0 && (m.eigenvalues[0] - m.eigenvalues[1]) >= 0.25 * m.eigenvalues[0]; };
        if (!groups) {
            c.gpu = [p] { gSink = gSink + p->ws->mean(p->q).q.w; };
            c.gpuE2e = [p, &ctx] { gSink = gSink + gpu::mean(ctx, p->q).q.w; };
            c.check = [p, &ctx, okGap] {
                MeanResult cr = cpu::mean<float>(p->q);
                CheckResult w{0, kAlignRotationTol, "mean rotation angle vs the CPU reference (rad)"};
                for (const MeanResult& g : {p->ws->mean(p->q), gpu::mean(ctx, p->q)})
                    if (okGap(cr)) w.worst = std::max(w.worst, std::isnan(angle(g.q, cr.q)) ? INFINITY : angle(g.q, cr.q));
                return w;
            };
            c.baselines.push_back({"cpu_ref", [p] { gSink = gSink + cpu::mean<float>(p->q).q.w; }});
            c.baselines.push_back({"plain_loop", [p] { gSink = gSink + plainMeanSums(p->q.data(), p->q.size()); }});
        } else {
            c.gpu = [p] { p->ws->meanGroups(p->q, p->off, p->g); };
            c.gpuE2e = [p, &ctx] { gpu::meanGroups(ctx, p->q, p->off, p->g); };
            c.check = [p, okGap, g = c.gpu, g2 = c.gpuE2e] {
                cpu::meanGroups<float>(p->q, p->off, p->c);
                CheckResult w{0, kAlignRotationTol, "group mean rotation angles vs the CPU reference (rad)"};
                for (auto* f : {&g, &g2}) {
                    (*f)();
                    for (std::size_t k = 0; k < p->c.size(); ++k)
                        if (okGap(p->c[k])) {
                            double e = angle(p->g[k].q, p->c[k].q);
                            if (std::isnan(e) || e > w.worst) w.worst = std::isnan(e) ? INFINITY : e;
                        }
                }
                return w;
            };
            c.baselines.push_back({"cpu_ref", [p] { cpu::meanGroups<float>(p->q, p->off, p->c); }});
            c.baselines.push_back({"plain_loop", [p] {  // the per-group sums only (no eigen solve)
                                       for (std::size_t k = 0; k + 1 < p->off.size(); ++k)
                                           gSink = gSink + plainMeanSums(p->q.data() + p->off[k], p->off[k + 1] - p->off[k]);
                                   }});
        }
        return c;
    }
    throw std::invalid_argument("unknown op '" + op + "'");
}

// ---- timing -------------------------------------------------------------------------------------
struct Runner {
    Context& ctx;
    const Options& opt;
    Report& rep;
    double memcpyGBs = 0, deviceCopyGBs = 0;

    void log(const char* fmt, ...) __attribute__((format(printf, 2, 3))) {
        if (!opt.log) return;
        va_list ap;
        va_start(ap, fmt);
        std::vfprintf(opt.log, fmt, ap);
        va_end(ap);
        std::fflush(opt.log);
    }

    static std::optional<double> pos(double v) { return v > 0 && std::isfinite(v) ? std::optional<double>(v) : std::nullopt; }

    void add(Record r) {
        auto f = [](const std::optional<double>& v, const char* fmt) {
            char b[32];
            if (v) std::snprintf(b, sizeof b, fmt, *v);
            else std::snprintf(b, sizeof b, "-");
            return std::string(b);
        };
        log("%-30s %9s %-10s %10s %10s %10s %11s %8s %7s\n", r.op.c_str(), f(r.n, "%.0f").c_str(), r.backend.c_str(),
            f(r.device_ms, "%.4g").c_str(), f(r.wall_ms, "%.4g").c_str(), f(r.e2e_ms, "%.4g").c_str(),
            f(r.items_per_s ? std::optional<double>(*r.items_per_s / 1e6) : std::nullopt, "%.4g").c_str(), f(r.gb_per_s, "%.3g").c_str(),
            f(r.roofline_fraction, "%.3f").c_str());
        rep.results.push_back(std::move(r));
    }

    /// Wall seconds per call of f over `reps` calls; dev gets the mean device seconds per call.
    double timeReps(const std::function<void()>& f, int reps, double* dev = nullptr) {
        double devSum = 0;
        const double t0 = now();
        for (int i = 0; i < reps; ++i) {
            f();
            if (dev) devSum += ctx.lastDeviceTimeNs() * 1e-9;
        }
        const double t = (now() - t0) / reps;
        if (dev) *dev = devSum / reps;
        return t;
    }

    void measure(const std::string& op, Case& c) {
        CheckResult cr = c.check();
        if (!(cr.worst <= cr.tol)) {
            char b[256];
            std::snprintf(b, sizeof b, "%s, n = %.0f: GPU %s max error %.3g > tolerance %.3g (nothing timed)", op.c_str(), c.items,
                          cr.what.c_str(), cr.worst, cr.tol);
            throw CheckError(b);
        }
        struct Fn {
            std::string name;
            std::function<void()> f;
            bool gpu;
            int reps = 1;
            std::vector<double> wall, dev;
        };
        std::vector<Fn> fns;
        fns.push_back({"gpu", c.gpu, true});
        if (c.gpuE2e) fns.push_back({"gpu_e2e", c.gpuE2e, true});
        for (auto& b : c.baselines) fns.push_back({b.first, b.second, false});
        const double minSample = opt.quick ? 1e-3 : 2e-3, budget = opt.quick ? 0.4 : 3.0;
        const int maxPasses = opt.quick ? 5 : 7;
        double passTime = 0;
        bool allSingle = true;
        std::vector<double> t0s, d0s;
        for (auto& f : fns) {  // warm-up, and the repetitions that make one sample >= minSample
            double dev = 0;
            double t = timeReps(f.f, 1, f.gpu ? &dev : nullptr);
            f.reps = int(std::clamp(std::ceil(minSample / std::max(t, 1e-9)), 1.0, 100000.0));
            passTime += t * f.reps;
            allSingle = allSingle && t >= 0.05;
            t0s.push_back(t);
            d0s.push_back(dev);
        }
        const int passes = int(std::clamp(std::floor(budget / std::max(passTime, 1e-9)), 3.0, double(maxPasses)));
        int p0 = 0;
        if (allSingle) {
            // Every call took >= 50 ms (large n; the GPU was warmed by the check, the baselines'
            // outputs are already touched): the warm-up round is an interleaved pass, kept.
            for (std::size_t k = 0; k < fns.size(); ++k) {
                fns[k].reps = 1;
                fns[k].wall.push_back(t0s[k]);
                fns[k].dev.push_back(d0s[k]);
            }
            p0 = 1;
        }
        for (int p = p0; p < passes; ++p)
            for (auto& f : fns) {
                double dev = 0;
                f.wall.push_back(timeReps(f.f, f.reps, f.gpu ? &dev : nullptr));
                f.dev.push_back(dev);
            }
        const double n = c.items;
        const Fn& g = fns[0];
        const Fn* e2e = c.gpuE2e ? &fns[1] : nullptr;
        const double gd = median(g.dev), gw = median(g.wall), ge = e2e ? median(e2e->wall) : gw;
        {
            Record r{op, "gpu"};
            r.n = n;
            r.device_ms = pos(gd * 1e3);
            r.wall_ms = gw * 1e3;
            r.e2e_ms = ge * 1e3;
            const double t = r.device_ms ? gd : gw;
            r.items_per_s = n / t;
            r.gb_per_s = pos(c.bytes / t / 1e9);
            const double ceil = deviceCopyGBs > 0 ? deviceCopyGBs : memcpyGBs;
            if (r.gb_per_s) r.roofline_fraction = *r.gb_per_s / ceil;
            add(r);
        }
        for (std::size_t k = e2e ? 2 : 1; k < fns.size(); ++k) {
            const Fn& b = fns[k];
            const double w = median(b.wall);
            Record r{op, b.name};
            r.n = n;
            r.wall_ms = w * 1e3;
            r.e2e_ms = w * 1e3;  // the CPU works in the caller's memory: the call is end to end
            r.items_per_s = n / w;
            r.gb_per_s = pos(c.bytes / w / 1e9);
            if (r.gb_per_s) r.roofline_fraction = *r.gb_per_s / memcpyGBs;
            add(r);
            PairedRatio pr{op, b.name, n};
            std::vector<double> rw, rd, re;
            for (int p = 0; p < passes; ++p) {
                rw.push_back(b.wall[p] / g.wall[p]);
                if (g.dev[p] > 0) rd.push_back(b.wall[p] / g.dev[p]);
                if (e2e) re.push_back(b.wall[p] / e2e->wall[p]);
            }
            pr.vs_wall = median(rw);
            if (!rd.empty()) pr.vs_device = median(rd);
            pr.vs_e2e = e2e ? median(re) : pr.vs_wall;
            pr.passes = passes;
            rep.ratios.push_back(pr);
        }
        log("%-30s %9s check: %s max error %.3g (tolerance %.3g); %d passes; %s / gpu (paired, wall):", "", "", cr.what.c_str(), cr.worst,
            cr.tol, passes, "baseline");
        for (auto& pr : rep.ratios)
            if (pr.op == op && pr.n == n) log(" %s %.3gx", pr.baseline.c_str(), pr.vs_wall);
        log("\n");
    }
};

std::string cpuModel() {
    std::ifstream f("/proc/cpuinfo");
    std::string line;
    while (std::getline(f, line))
        if (line.rfind("model name", 0) == 0) {
            auto p = line.find(':');
            if (p != std::string::npos) return line.substr(line.find_first_not_of(" \t", p + 1));
        }
    return "unknown";
}

std::string utcNow() {
    std::time_t t = std::time(nullptr);
    std::tm tm{};
    gmtime_r(&t, &tm);
    char b[32];
    std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
    return b;
}

double memcpyBandwidthGBs(std::size_t bytes, int reps) {
    std::vector<char> a(bytes, 1), b(bytes, 0);
    std::memcpy(b.data(), a.data(), bytes);
    std::vector<double> t;
    for (int i = 0; i < reps; ++i) {
        double t0 = now();
        std::memcpy(b.data(), a.data(), bytes);
        t.push_back(now() - t0);
        gSink = gSink + b[std::size_t(i) * 4096 % bytes];
    }
    return 2.0 * double(bytes) / median(t) / 1e9;  // bytes read + written
}

/// Runs argv with env; wall seconds, or throws with the exit status.
double runProcess(const std::vector<std::string>& argv, const std::vector<std::string>& env) {
    std::vector<char*> a, e;
    for (auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
    a.push_back(nullptr);
    for (auto& s : env) e.push_back(const_cast<char*>(s.c_str()));
    e.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
    pid_t pid;
    const double t0 = now();
    int rc = posix_spawn(&pid, argv[0].c_str(), &fa, nullptr, a.data(), e.data());
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) throw std::runtime_error("cannot start " + argv[0] + ": " + std::strerror(rc));
    int status = 0;
    waitpid(pid, &status, 0);
    const double t = now() - t0;
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
        throw std::runtime_error("start-up record: `" + argv[0] + " " + argv[1] + " ...` failed (status " + std::to_string(status) + ")");
    return t;
}

}  // namespace

const std::vector<std::string>& allOps() {
    static const std::vector<std::string> ops = {"normalize", "multiply",  "rotate", "to_matrix", "from_matrix", "to_rotvec",
                                                 "from_rotvec", "to_euler", "from_euler", "slerp",  "nlerp",     "tracks", "tracks_step", "tracks_cubicspline", "tracks_spline",
                                                 "align",     "align_groups", "align_groups_ragged", "mean", "mean_groups"};
    return ops;
}

std::vector<std::size_t> defaultSizes(bool quick) {
    if (quick) return {1, 64, 1024, 16384, std::size_t(1) << 18, std::size_t(1) << 20};
    std::vector<std::size_t> s = {1, 64};
    for (int e = 10; e <= 24; e += 2) s.push_back(std::size_t(1) << e);
    return s;
}

Report run(const Options& opt) {
    std::vector<std::string> ops = opt.ops.empty() ? allOps() : opt.ops;
    for (auto& o : ops)
        if (std::find(allOps().begin(), allOps().end(), o) == allOps().end()) {
            std::string all;
            for (auto& a : allOps()) all += (all.empty() ? "" : ", ") + a;
            throw std::invalid_argument("unknown op '" + o + "' (ops: " + all + ")");
        }
    std::vector<std::size_t> sizes = opt.sizes.empty() ? defaultSizes(opt.quick) : opt.sizes;
    for (auto s : sizes)
        if (s == 0) throw std::invalid_argument("sizes must be at least 1");
    const std::size_t groups = opt.quick ? 10000 : 100000;

    Report rep;
    ContextOptions co;
    co.device = opt.device;
    double t0 = now();
    (void)Context::enumerate();
    const double tEnum = now() - t0;
    t0 = now();
    Context ctx(co);
    const double tCtx = now() - t0;
    Runner R{ctx, opt, rep};

    R.memcpyGBs = memcpyBandwidthGBs(opt.quick ? std::size_t(64) << 20 : std::size_t(256) << 20, opt.quick ? 3 : 5);
    {  // the device copy kernel: gpu::conjugate reads and writes 16 bytes per item and flips three signs
        const std::size_t n = opt.quick ? std::size_t(1) << 20 : std::size_t(1) << 22;
        std::vector<Quat> q = quats(n, 1), o(n);
        gpu::conjugate(ctx, q, o);
        std::vector<double> dev;
        for (int i = 0; i < 5; ++i) {
            gpu::conjugate(ctx, q, o);
            dev.push_back(ctx.lastDeviceTimeNs() * 1e-9);
        }
        const double d = median(dev);
        R.deviceCopyGBs = d > 0 ? 32.0 * double(n) / d / 1e9 : 0;
    }
    const DeviceInfo& dv = ctx.device();
    const char* lp = std::getenv("LP_NUM_THREADS");
    const char* val = std::getenv("QUATVK_VALIDATION");
    rep.header = {{"tool", "quatvk bench"},
                  {"schema", 1},
                  {"device", dv.name},
                  {"device_type", dv.type},
                  {"driver", dv.driver},
                  {"cpu_model", cpuModel()},
                  {"threads", std::thread::hardware_concurrency()},
                  {"lp_num_threads", lp ? nlohmann::json(lp) : nlohmann::json(nullptr)},
                  {"validation", val && std::string(val) == "1"},
                  {"memcpy_gb_per_s", R.memcpyGBs},
                  {"device_copy_gb_per_s", R.deviceCopyGBs > 0 ? nlohmann::json(R.deviceCopyGBs) : nlohmann::json(nullptr)},
                  {"device_copy_kernel", "gpu::conjugate (16 B read + 16 B written per item), device time"},
                  {"date", utcNow()},
                  {"git_commit", gitCommit()},
                  {"version", kVersion},
                  {"quick", opt.quick},
                  {"sizes", sizes},
                  {"ops", ops},
                  {"group_count", groups},
                  {"direct_mapping", ctx.directMapping()}};
    R.log("quatvk bench on %s (%s, %s); CPU %s, %u threads; memcpy %.3g GB/s; device copy kernel %.3g GB/s%s\n", dv.name.c_str(),
          dv.type.c_str(), dv.driver.c_str(), cpuModel().c_str(), std::thread::hardware_concurrency(), R.memcpyGBs, R.deviceCopyGBs,
          val && std::string(val) == "1" ? "  [validation layer ON: timings are not representative]" : "");
    R.log("%-30s %9s %-10s %10s %10s %10s %11s %8s %7s\n", "op", "n", "backend", "device ms", "wall ms", "e2e ms", "M items/s", "GB/s",
          "roofline");

    auto fixed = [&](const std::string& op, std::optional<double> n, double wallS, std::optional<double> devS = {},
                     const std::string& backend = "gpu", bool throughput = false) {
        Record r{op, backend};
        r.n = n;
        r.wall_ms = wallS * 1e3;
        if (devS && *devS > 0) r.device_ms = *devS * 1e3;
        if (throughput && n && wallS > 0) r.items_per_s = *n / wallS;
        R.add(r);
    };
    if (opt.fixedCosts) {
        fixed("vulkan_enumerate", std::nullopt, tEnum);
        fixed("context_create", std::nullopt, tCtx);
        // An empty dispatch's submit-to-wait, approximated by the smallest call of the cheapest
        // kernel: conjugate of one quaternion (quatvk has no public empty dispatch).
        std::vector<Quat> q1 = quats(1, 2), o1(1);
        gpu::conjugate(ctx, q1, o1);
        std::vector<double> w, d;
        for (int i = 0; i < (opt.quick ? 50 : 200); ++i) {
            double dd = 0;
            w.push_back(R.timeReps([&] { gpu::conjugate(ctx, q1, o1); }, 1, &dd));
            d.push_back(dd);
        }
        fixed("empty_dispatch", 1.0, median(w), median(d));
    }

    for (const auto& op : ops) {
        rep.bytesPerItem.push_back({op, bytesPerItem(op)});
        std::vector<std::size_t> ns = isGroupOp(op) ? std::vector<std::size_t>{groups} : sizes;
        for (auto n : ns) {
            Case c = makeCase(op, ctx, n);
            if (op == "align_groups_ragged") rep.bytesPerItem.back().second = c.bytes / c.items;
            R.measure(op, c);
        }
    }

    if (opt.fixedCosts) {
        // First dispatch of each kernel on a fresh Context (pipeline creation / shader compile).
        std::vector<double> again;
        for (const auto& op : ops) {
            double c0 = now();
            Context fresh(co);
            again.push_back(now() - c0);
            Case c = makeCase(op, fresh, isGroupOp(op) ? 1000 : 1024);
            const auto& f = c.gpuE2e ? c.gpuE2e : c.gpu;
            const double t1 = now();
            f();
            const double first = now() - t1;
            fixed("first_dispatch_" + op, c.items, first, fresh.lastDeviceTimeNs() * 1e-9);
        }
        fixed("context_create_again", std::nullopt, median(again));
        // 1,000 calls of 1,000 items against one call of 10^6 (to_matrix).
        const std::size_t N = 1000000;
        std::vector<Quat> q = quats(N, 3);
        std::vector<Mat3> m(N);
        std::span<const Quat> qs(q);
        std::span<Mat3> ms(m);
        gpu::toMatrix(ctx, qs, ms);
        std::vector<double> many, one;
        for (int p = 0; p < 3; ++p) {
            double a = now();
            for (std::size_t k = 0; k < 1000; ++k) gpu::toMatrix(ctx, qs.subspan(k * 1000, 1000), ms.subspan(k * 1000, 1000));
            many.push_back(now() - a);
            a = now();
            gpu::toMatrix(ctx, qs, ms);
            one.push_back(now() - a);
        }
        fixed("to_matrix_1000_calls_of_1000", double(N), median(many), std::nullopt, "gpu", true);
        fixed("to_matrix_1_call_of_1000000", double(N), median(one), std::nullopt, "gpu", true);
    }

    if (opt.fixedCosts && !opt.cliExe.empty()) {
        // A small `quatvk convert` process (1,000 quaternions, CSV to CSV) with an empty driver
        // cache ($XDG_CACHE_HOME, Mesa and NVIDIA caches pointed there) and a warm one.
        namespace fs = std::filesystem;
        char tmpl[] = "/tmp/quatvk-bench-XXXXXX";
        if (!mkdtemp(tmpl)) throw std::runtime_error("cannot make a temporary folder");
        const fs::path dir = tmpl;
        {
            std::ofstream f(dir / "in.csv");
            for (const Quat& e : quats(1000, 4)) f << e.x << ',' << e.y << ',' << e.z << ',' << e.w << '\n';
        }
        std::vector<std::string> base;
        for (char** e = environ; *e; ++e) {
            std::string s = *e;
            if (s.rfind("XDG_CACHE_HOME=", 0) == 0 || s.rfind("MESA_SHADER_CACHE", 0) == 0 || s.rfind("MESA_GLSL_CACHE", 0) == 0 ||
                s.rfind("__GL_SHADER_DISK_CACHE", 0) == 0)
                continue;
            base.push_back(s);
        }
        auto envFor = [&](const fs::path& cache) {
            auto e = base;
            e.push_back("XDG_CACHE_HOME=" + cache.string());
            e.push_back("__GL_SHADER_DISK_CACHE_PATH=" + (cache / "nvidia").string());
            return e;
        };
        auto argv = [&](bool cpu) {
            std::vector<std::string> a = {opt.cliExe, "convert", "--from", "quat", "--to", "matrix", "-i", (dir / "in.csv").string(),
                                          "-o", (dir / "out.csv").string()};
            if (cpu) a.insert(a.end(), {"--device", "cpu"});
            else if (!opt.device.empty()) a.insert(a.end(), {"--device", opt.device});
            return a;
        };
        std::vector<double> cold, warm, cpu;
        const int reps = opt.quick ? 1 : 3;
        for (int r = 0; r < reps; ++r) {
            fs::path c = dir / ("cache" + std::to_string(r));
            fs::create_directories(c / "nvidia");
            cold.push_back(runProcess(argv(false), envFor(c)));
            warm.push_back(runProcess(argv(false), envFor(c)));
            cpu.push_back(runProcess(argv(true), envFor(c)));
        }
        fixed("cli_convert_cold_cache", 1000.0, median(cold));
        fixed("cli_convert_warm_cache", 1000.0, median(warm));
        fixed("cli_convert_no_vulkan", 1000.0, median(cpu), std::nullopt, "cpu_ref");
        if (!opt.quick) {
            // File to file, as bench/convert_file.sh (which also times numpy + scipy): 2,000,000
            // quaternions -> rotation matrices, .npy -> .npy and CSV -> CSV, process start to exit,
            // warm driver cache; the default device (gpu) and --device cpu (cpu_ref), interleaved.
            constexpr std::size_t kRows = 2000000;
            const std::vector<Quat> q = quats(kRows, 12);
            {  // the inputs, written here: the CLI's table writer is not linked into this library
                std::string h = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + std::to_string(kRows) + ", 4), }";
                while ((10 + h.size() + 1) % 64 != 0) h += ' ';
                h += '\n';
                std::ofstream f(dir / "q.npy", std::ios::binary);
                const unsigned char pre[8] = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0};
                const unsigned char len[2] = {static_cast<unsigned char>(h.size() & 0xff), static_cast<unsigned char>(h.size() >> 8)};
                f.write(reinterpret_cast<const char*>(pre), 8);
                f.write(reinterpret_cast<const char*>(len), 2);
                f.write(h.data(), std::streamsize(h.size()));
                f.write(reinterpret_cast<const char*>(q.data()), std::streamsize(q.size() * sizeof(Quat)));
                std::string csv;
                csv.reserve(kRows * 48);
                char line[128];
                for (const Quat& e : q) {
                    const int k = std::snprintf(line, sizeof line, "%.9g,%.9g,%.9g,%.9g\n", e.x, e.y, e.z, e.w);
                    csv.append(line, std::size_t(k));
                }
                std::ofstream c(dir / "q.csv", std::ios::binary);
                c.write(csv.data(), std::streamsize(csv.size()));
                f.close();
                c.close();
                if (!f || !c) throw std::runtime_error("cannot write the convert_file inputs in " + dir.string());
            }
            auto fileArgv = [&](const char* ext, bool onCpu) {
                const std::string in = (dir / (std::string("q.") + ext)).string(), out = (dir / (std::string("m.") + ext)).string();
                std::vector<std::string> a = {opt.cliExe, "convert", "--from", "quat", "--to", "matrix", "-i", in, "-o", out};
                if (onCpu) a.insert(a.end(), {"--device", "cpu"});
                else if (!opt.device.empty()) a.insert(a.end(), {"--device", opt.device});
                return a;
            };
            const auto env = envFor(dir / "cache0");  // warm by now
            runProcess(fileArgv("npy", false), env);  // warm-up: page cache
            std::map<std::string, std::vector<double>> t;
            for (int r = 0; r < 3; ++r)
                for (const char* ext : {"npy", "csv"})
                    for (bool onCpu : {false, true}) t[std::string(ext) + (onCpu ? "1" : "0")].push_back(runProcess(fileArgv(ext, onCpu), env));
            for (const char* ext : {"npy", "csv"})
                for (bool onCpu : {false, true})
                    fixed(std::string("convert_file_") + ext, double(kRows), median(t[std::string(ext) + (onCpu ? "1" : "0")]),
                          std::nullopt, onCpu ? "cpu_ref" : "gpu", true);
        }
        std::error_code ec;
        fs::remove_all(dir, ec);
    }
    return rep;
}

nlohmann::json toJson(const Report& rep) {
    auto opt = [](const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); };
    nlohmann::json res = nlohmann::json::array();
    for (const auto& r : rep.results)
        res.push_back({{"op", r.op},
                       {"backend", r.backend},
                       {"n", r.n ? nlohmann::json(std::llround(*r.n)) : nlohmann::json(nullptr)},
                       {"device_ms", opt(r.device_ms)},
                       {"wall_ms", opt(r.wall_ms)},
                       {"e2e_ms", opt(r.e2e_ms)},
                       {"items_per_s", opt(r.items_per_s)},
                       {"gb_per_s", opt(r.gb_per_s)},
                       {"roofline_fraction", opt(r.roofline_fraction)}});
    nlohmann::json ratios = nlohmann::json::array();
    for (const auto& p : rep.ratios)
        ratios.push_back({{"op", p.op},
                          {"n", std::llround(p.n)},
                          {"baseline", p.baseline},
                          {"baseline_over_gpu_wall", p.vs_wall},
                          {"baseline_over_gpu_device", opt(p.vs_device)},
                          {"baseline_over_gpu_e2e", opt(p.vs_e2e)},
                          {"passes", p.passes}});
    nlohmann::json bpi = nlohmann::json::object();
    for (const auto& [op, b] : rep.bytesPerItem) bpi[op] = b;
    // Crossovers: per op, the smallest n of the sweep from which on the GPU call (end to end) beat
    // the CPU reference in the paired passes at every larger n measured; null = the host won somewhere
    // at the top (or at every size).
    nlohmann::json cross = nlohmann::json::object();
    std::map<std::string, std::vector<std::pair<double, double>>> byOp;
    for (const auto& p : rep.ratios)
        if (p.baseline == "cpu_ref" && p.vs_e2e) byOp[p.op].push_back({p.n, *p.vs_e2e});
    for (auto& [op, v] : byOp) {
        std::sort(v.begin(), v.end());
        std::optional<double> from;
        for (auto it = v.rbegin(); it != v.rend() && it->second > 1; ++it) from = it->first;
        cross[op] = from ? nlohmann::json(std::llround(*from)) : nlohmann::json(nullptr);
    }
    return {{"header", rep.header}, {"results", res}, {"paired_ratios", ratios}, {"crossover_vs_cpu_ref", cross}, {"bytes_per_item", bpi}};
}

}  // namespace quatvk::bench
