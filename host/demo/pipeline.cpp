#include "pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

#include "poses_robust.hpp"
#include "qmath.hpp"
#include "quatvk/align.hpp"
#include "quatvk/align_robust.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/ransac.hpp"
#include "quatvk/slerp.hpp"
#include "quatvk/tolerances.hpp"

namespace quatvk::demo {

// ---- the one place the demo calls gpu::sampleTracks (times are double in the library) -------------
void sampleTracksGpu(Context& ctx, std::span<const std::uint32_t> keyOffsets, std::span<const double> keyTimes,
                     std::span<const Quat> keys, std::span<const std::uint32_t> queryOffsets,
                     std::span<const double> queryTimes, std::span<Quat> out, bool clamp) {
    KeyframeTracks tracks{keyOffsets, keyTimes, keys};
    gpu::sampleTracks(ctx, tracks, queryOffsets, queryTimes, out, clamp);
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kSigmas = 7.0;

/// Smallest eigenvalue of the symmetric 3x3 matrix (a00, a11, a22, a01, a02, a12).
double minEigen3(double a00, double a11, double a22, double a01, double a02, double a12) {
    double p1 = a01 * a01 + a02 * a02 + a12 * a12;
    double q = (a00 + a11 + a22) / 3;
    if (p1 <= 1e-300) return std::min({a00, a11, a22});
    double p2 = (a00 - q) * (a00 - q) + (a11 - q) * (a11 - q) + (a22 - q) * (a22 - q) + 2 * p1;
    double p = std::sqrt(p2 / 6);
    double b00 = (a00 - q) / p, b11 = (a11 - q) / p, b22 = (a22 - q) / p, b01 = a01 / p, b02 = a02 / p, b12 = a12 / p;
    double det = b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02) + b02 * (b01 * b12 - b11 * b02);
    double r = std::clamp(det / 2, -1.0, 1.0);
    double phi = std::acos(r) / 3;
    return q + 2 * p * std::cos(phi + 2 * std::numbers::pi / 3);
}

struct Accum {  // truth errors against per-item bounds
    std::vector<double> err;
    double boundMax = 0, worst = 0;
    std::size_t over = 0;
    void add(double e, double bound) {
        err.push_back(e);
        check(e, bound);
    }
    void check(double e, double bound) {
        boundMax = std::max(boundMax, bound);
        double r = bound > 0 ? e / bound : (e > 0 ? kInf : 0);
        if (!(r <= 1)) ++over;
        if (!(r <= worst)) worst = r;  // NaN-sticky
    }
    void into(StageRow& row) {
        row.hasTruth = true;
        row.truthBoundMax = boundMax;
        row.worstTruthRatio = worst;
        row.truthOver = over;
        if (!err.empty()) {
            auto pick = [&](double f) {
                std::size_t k = std::min(err.size() - 1, std::size_t(f * double(err.size() - 1) + 0.5));
                std::nth_element(err.begin(), err.begin() + std::ptrdiff_t(k), err.end());
                return err[k];
            };
            row.truthMax = *std::max_element(err.begin(), err.end());
            row.truthP99 = pick(0.99);
            row.truthMedian = pick(0.5);
        }
        if (over) row.ok = false;
        err.clear();
        err.shrink_to_fit();
    }
};

struct CpuAccum {  // GPU vs CPU errors against per-item tolerances
    double maxErr = 0, worst = 0;
    std::size_t over = 0;
    void add(double e, double tol) {
        if (!(e <= maxErr)) maxErr = e;
        double r = e / tol;
        if (!(r <= 1)) ++over;
        if (!(r <= worst)) worst = r;
    }
    void into(StageRow& row, double tol, const char* unit) {
        row.maxErrVsCpu = maxErr;
        row.tolVsCpu = tol;
        row.worstCpuRatio = worst;
        row.errUnit = unit;
        if (over) {
            row.ok = false;
            row.note += (row.note.empty() ? "" : "; ") + std::to_string(over) +
                        " item(s) out of tolerance vs the CPU reference";
        }
    }
};

/// Quaternion components, sign-invariant (a track's arc decides the sign, both paths follow it).
double quatDiff(const Quat& g, const Quatd& r) {
    double a = std::max({std::fabs(g.x - r.x), std::fabs(g.y - r.y), std::fabs(g.z - r.z), std::fabs(g.w - r.w)});
    double b = std::max({std::fabs(g.x + r.x), std::fabs(g.y + r.y), std::fabs(g.z + r.z), std::fabs(g.w + r.w)});
    return std::min(a, b);
}

std::vector<Quatd> toD(std::span<const Quat> q) {
    std::vector<Quatd> d(q.size());
    for (std::size_t i = 0; i < q.size(); ++i) d[i] = toQd(q[i]);
    return d;
}

}  // namespace

PoseBound poseBound(const Vec3* src, const float* weight, std::size_t n, double sigma) {
    double cx = 0, cy = 0, cz = 0;
    std::size_t k = 0;
    for (std::size_t i = 0; i < n; ++i)
        if (weight[i] > 0) cx += src[i].x, cy += src[i].y, cz += src[i].z, ++k;
    if (k < 3) return {kInf, kInf};
    cx /= double(k), cy /= double(k), cz /= double(k);
    double sxx = 0, syy = 0, szz = 0, sxy = 0, sxz = 0, syz = 0;
    for (std::size_t i = 0; i < n; ++i) {
        if (!(weight[i] > 0)) continue;
        double x = src[i].x - cx, y = src[i].y - cy, z = src[i].z - cz;
        sxx += x * x, syy += y * y, szz += z * z, sxy += x * y, sxz += x * z, syz += y * z;
    }
    // J = sum |c|^2 I - c c^T
    double lmin = minEigen3(syy + szz, sxx + szz, sxx + syy, -sxy, -sxz, -syz);
    if (!(lmin > 0)) return {kInf, kInf};
    double rot = kSigmas * sigma / std::sqrt(lmin);
    double abar = std::sqrt(cx * cx + cy * cy + cz * cz);
    return {rot, kSigmas * sigma / std::sqrt(double(k)) + rot * abar};
}

namespace {

/// The first dispatch of each pipeline compiles its shader: keep that out of the timings.
void warmUp(Context& ctx) {
    {
        std::vector<Vec3> a = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
        std::vector<std::uint32_t> off = {0, 3};
        std::vector<AlignResult> ar(1);
        AlignOptions ao;
        ao.rmsdPass = false;
        gpu::alignGroups(ctx, a, a, off, ar, {}, ao);
        RobustOptions ro;
        ro.loss = RobustLoss::tls;
        ro.threshold = 1e-3;
        gpu::alignGroupsRobust(ctx, a, a, off, ar, {}, ao, ro);
        RansacOptions rs;
        rs.threshold = 1e-3;
        gpu::alignRansac(ctx, a, a, off, ar, {}, rs);
        std::vector<Quat> q = {Quat::identity()}, o(1);
        std::vector<float> t = {0.5f};
        gpu::nlerp(ctx, q, q, t, o);
        gpu::inverse(ctx, q, o);
        gpu::multiply(ctx, q, q, o);
        std::vector<Vec3> e(1);
        std::vector<std::uint8_t> lock(1);
        gpu::toEuler(ctx, q, EulerSeq::parse("YXZ"), e, lock);
        std::vector<MeanResult> mr(1);
        std::vector<std::uint32_t> moff = {0, 1};
        gpu::meanGroups(ctx, q, moff, mr);
        std::vector<std::uint32_t> ko = {0, 1}, qo = {0, 1};
        std::vector<double> kt = {0.0}, qt = {0.0};
        sampleTracksGpu(ctx, ko, kt, q, qo, qt, o, true);
    }
}

/// Stage 1: markers -> segment poses, checked against the CPU and the truth; flags vs visibility.
void stagePoses(Context& ctx, const Take& take, PipelineResult& R) {
    const std::size_t G = take.groups();
    const double sigma = take.noise;  // float32 rounding is added below
    StageRow s1;
    s1.name = "1 poses";
    s1.calls = "alignGroups";
    s1.items = G;
    R.poseQ.resize(G);
    R.poseT.resize(G);
    R.poseFlags.resize(G);
    R.flagged.resize(G);
    R.poseErr.assign(G, 0);
    R.poseBound.assign(G, 0);
    R.plainErr.assign(G, std::numeric_limits<double>::quiet_NaN());
    AlignOptions ao;
    ao.rmsdPass = false;
    {
        std::vector<AlignResult> res(G);
        s1.gpuMs = timeMs([&] { gpu::alignGroups(ctx, take.src, take.dst, take.offsets, res, take.weight, ao); });
        s1.deviceMs = ctx.lastDeviceTimeNs() / 1e6;
        for (std::size_t g = 0; g < G; ++g) {
            R.poseQ[g] = toQf(res[g].q);
            R.poseT[g] = toVf(res[g].translation);
            R.poseFlags[g] = res[g].flags;
        }
    }
    // The CPU reference in slices (same inputs; its results are compared and dropped slice by slice).
    CpuAccum c1;
    std::size_t flagMismatch = 0;
    {
        const std::size_t slice = 1 << 16;
        std::vector<AlignResult> ref;
        std::vector<std::uint32_t> off;
        for (std::size_t g0 = 0; g0 < G; g0 += slice) {
            std::size_t n = std::min(slice, G - g0);
            std::uint32_t base = take.offsets[g0], end = take.offsets[g0 + n];
            off.resize(n + 1);
            for (std::size_t i = 0; i <= n; ++i) off[i] = take.offsets[g0 + i] - base;
            ref.resize(n);
            std::span<const Vec3> src(take.src.data() + base, end - base), dst(take.dst.data() + base, end - base);
            std::span<const float> w(take.weight.data() + base, end - base);
            s1.cpuMs += timeMs([&] { cpu::alignGroups<float>(src, dst, off, ref, w, ao); });
            for (std::size_t i = 0; i < n; ++i) {
                std::size_t g = g0 + i;
                if (ref[i].flags != R.poseFlags[g]) ++flagMismatch;
                if (ref[i].flags) continue;
                // The library's bound, wherever the marker cluster sits (the sums are centred exactly);
                // with marker faults scaled by the problem's conditioning (compare::alignAllowance).
                c1.add(qangle(R.poseQ[g], ref[i].q),
                       kAlignRotationTol * (take.faulty(g) ? compare::alignAllowance(ref[i].eigenvalues) : 1.0));
            }
        }
    }
    c1.into(s1, kAlignRotationTol, "rad");
    if (flagMismatch) {
        s1.ok = false;
        s1.note +=
            (s1.note.empty() ? "" : "; ") + std::to_string(flagMismatch) + " flag(s) differ from the CPU reference";
    }
    // Truth, flags vs visibility. Groups with marker faults: the error counts, the bound is not held.
    Accum t1, t1t;
    std::vector<double> faultyErr, faultyErrT;
    double posMax = 0;
    for (const auto& t : take.trueT)
        posMax = std::max(posMax, std::max({std::fabs(t.x), std::fabs(t.y), std::fabs(t.z)}) + 1.0);
    // float32 positions: rounding of up to 2^-24 |p| per coordinate (uniform: / sqrt 3), plus the
    // float sums of the GPU path: counted as another such rounding
    double sigmaEff = std::sqrt(sigma * sigma + 2 * std::pow(posMax * 0x1.0p-24, 2));
    for (std::size_t g = 0; g < G; ++g) {
        std::size_t n = take.offsets[g + 1] - take.offsets[g];
        bool few = take.visible(g) < 3;
        R.flagged[g] = R.poseFlags[g] != 0;
        R.fewMarkerCount += few;
        R.flaggedCount += R.flagged[g];
        if (R.flagged[g] != few) R.flaggedMatchesVisibility = false;
        if (R.flagged[g]) continue;
        PoseBound b = poseBound(take.src.data() + take.offsets[g], take.weight.data() + take.offsets[g], n, sigmaEff);
        double e = qangle(R.poseQ[g], take.trueQ[g]);
        R.poseErr[g] = R.plainErr[g] = e;
        R.poseBound[g] = b.rotation;
        double et = vnorm(vsub(toVd(R.poseT[g]), take.trueT[g]));
        if (take.faulty(g)) {
            faultyErr.push_back(e), faultyErrT.push_back(et);
            continue;
        }
        t1.add(e, b.rotation);
        t1t.add(et, b.translation);
    }
    {
        StageRow tmp;
        t1t.into(tmp);
        char buf[200];
        std::snprintf(buf, sizeof buf, "translation error median %.2g m, max %.2g m (bound %.2g m)", tmp.truthMedian,
                      tmp.truthMax, tmp.truthBoundMax);
        s1.note += (s1.note.empty() ? "" : "; ") + std::string(buf);
        if (!tmp.ok) s1.ok = false;
    }
    if (!faultyErr.empty())  // what the faults do to a plain fit: reported, not held to the noise bound
        s1.note += (s1.note.empty() ? "" : "; ") + std::string("truth error of the ") +
                   std::to_string(faultyErr.size()) +
                   " groups with marker faults (not in the truth columns): " + describeAngles(faultyErr) +
                   ", translation " + describeMetres(faultyErrT);
    t1.into(s1);
    {
        char buf[160];
        std::snprintf(buf, sizeof buf, "%zu flagged (%zu with < 3 visible markers)%s", R.flaggedCount, R.fewMarkerCount,
                      R.flaggedMatchesVisibility ? "" : ": MISMATCH");
        s1.note = std::string(buf) + "; " + s1.note;
        if (!R.flaggedMatchesVisibility) s1.ok = false;
    }
    R.rows.push_back(s1);
    R.plainQ = R.poseQ;
    stagePosesRobust(ctx, take, ao, sigmaEff, R);  // replaces the poses (and flags) that stages 2-4 use
}

/// Stage 2: keyframe tracks at ~30 Hz resampled at 240 Hz (SLERP, NLERP); fills the flagged frames.
void stageResample(Context& ctx, const Take& take, const PipelineOptions& opt, PipelineResult& R) {
    const std::size_t P = take.performers, F = take.frames, S = take.segments(), G = take.groups();
    const std::size_t T = P * S;
    // every step-th frame is a key (step in double first: a header may claim any frame rate)
    const double ratio = std::round(take.rate / opt.keyRate);
    const std::size_t step = ratio >= double(std::max<std::size_t>(F, 1))
                                 ? std::max<std::size_t>(F, 1)
                                 : std::max<std::size_t>(1, std::size_t(ratio > 0 ? ratio : 1));
    R.keyRateActual = take.rate / double(step);
    const double dur = take.duration();
    const std::size_t Q = std::size_t(std::floor(dur * opt.queryRate + 1e-9)) + 1;
    R.gridQueries = Q;
    std::vector<double> trackKeyBound(T, 0);
    std::vector<Quatd> trueKeys;
    R.keyOffsets.assign(1, 0);
    R.queryOffsets.assign(1, 0);
    std::vector<std::size_t> fillQuery(G, SIZE_MAX);
    for (std::size_t p = 0; p < P; ++p)
        for (std::size_t s = 0; s < S; ++s) {
            std::size_t j = p * S + s, before = R.keys.size();
            for (std::size_t f = 0; f < F; ++f) {
                if (f % step != 0 && f != F - 1) continue;
                std::size_t g = take.group(p, f, s);
                if (R.flagged[g]) continue;
                R.keys.push_back(R.poseQ[g]);
                R.keyTimes.push_back(double(f) / take.rate);
                trueKeys.push_back(take.trueQ[g]);
                trackKeyBound[j] = std::max(trackKeyBound[j], R.poseBound[g]);
            }
            if (R.keys.size() == before) {  // every key frame flagged: keep frame 0 (untrusted, no bound)
                std::size_t g = take.group(p, 0, s);
                R.keys.push_back(R.poseQ[g]);
                R.keyTimes.push_back(0);
                trueKeys.push_back(take.trueQ[g]);
                trackKeyBound[j] = kInf;
            }
            R.keyOffsets.push_back(std::uint32_t(R.keys.size()));
            for (std::size_t i = 0; i < Q; ++i) R.queryTimes.push_back(double(i) / opt.queryRate);
            for (std::size_t f = 0; f < F; ++f)
                if (R.flagged[take.group(p, f, s)]) {
                    fillQuery[take.group(p, f, s)] = R.queryTimes.size();
                    R.queryTimes.push_back(double(f) / take.rate);
                }
            R.queryOffsets.push_back(std::uint32_t(R.queryTimes.size()));
        }
    const std::size_t NQ = R.queryTimes.size();
    StageRow s2a, s2b;
    s2a.name = "2 resample SLERP";
    s2a.calls = "sampleTracks";
    s2b.name = "2 resample NLERP";
    s2b.calls = "nlerp";
    s2a.items = s2b.items = NQ;
    R.slerpOut.resize(NQ);
    s2a.gpuMs = timeMs([&] {
        sampleTracksGpu(ctx, R.keyOffsets, R.keyTimes, R.keys, R.queryOffsets, R.queryTimes, R.slerpOut, true);
    });
    s2a.deviceMs = ctx.lastDeviceTimeNs() / 1e6;
    // NLERP over the same key intervals (the host finds each query's interval).
    std::vector<Quat> q0(NQ), q1(NQ);
    std::vector<float> u(NQ);
    std::vector<std::uint32_t> keyA(NQ);  // each query's first key (for the truth-key NLERP below)
    double searchMs = timeMs([&] {
        for (std::size_t j = 0; j < T; ++j) {
            std::size_t k0 = R.keyOffsets[j], k1 = R.keyOffsets[j + 1];
            auto tb = R.keyTimes.begin() + std::ptrdiff_t(k0), te = R.keyTimes.begin() + std::ptrdiff_t(k1);
            for (std::size_t i = R.queryOffsets[j]; i < R.queryOffsets[j + 1]; ++i) {
                double t = std::clamp(R.queryTimes[i], *tb, *(te - 1));
                std::size_t k = std::size_t(std::upper_bound(tb, te, t) - tb);
                k = k == 0 ? 0 : k - 1;
                if (k0 + k + 1 >= k1) k = k1 - k0 >= 2 ? k1 - k0 - 2 : 0;
                std::size_t a = k0 + k, b = std::min(a + 1, k1 - 1);
                double span = R.keyTimes[b] - R.keyTimes[a];
                u[i] = float(span > 0 ? (t - R.keyTimes[a]) / span : 0.0);
                q0[i] = R.keys[a], q1[i] = R.keys[b];
                keyA[i] = std::uint32_t(a);
            }
        }
    });
    R.nlerpOut.resize(NQ);
    s2b.gpuMs = timeMs([&] { gpu::nlerp(ctx, q0, q1, u, R.nlerpOut); });
    s2b.deviceMs = ctx.lastDeviceTimeNs() / 1e6;
    s2b.note = "the host's search of each query's key interval (" + std::to_string(int(std::lround(searchMs))) +
               " ms) is not counted";
    {
        std::vector<Quatd> keysD = toD(R.keys), ref(NQ);
        KeyframeTracksd tr{R.keyOffsets, R.keyTimes, keysD};
        s2a.cpuMs = timeMs([&] { cpu::sampleTracks<double>(tr, R.queryOffsets, R.queryTimes, ref, true); });
        CpuAccum c;
        for (std::size_t i = 0; i < NQ; ++i) c.add(quatDiff(R.slerpOut[i], ref[i]), kSlerpTol);
        c.into(s2a, kSlerpTol, "component");
        std::vector<Quatd> d0 = toD(q0), d1 = toD(q1);
        std::vector<double> ud(u.begin(), u.end());
        s2b.cpuMs = timeMs([&] { cpu::nlerp<double>(d0, d1, ud, ref); });
        CpuAccum cn;
        for (std::size_t i = 0; i < NQ; ++i) cn.add(quatDiff(R.nlerpOut[i], ref[i]), kSlerpTol);
        cn.into(s2b, kSlerpTol, "component");
    }
    {
        // Truth at the query times, and what interpolation alone (exact keys) leaves.
        R.truthAtQuery.resize(NQ);
        std::vector<Quatd> buf(S);
        for (std::size_t p = 0; p < P; ++p) {
            for (std::size_t i = 0; i < Q; ++i) {
                take.truthAt(p, double(i) / opt.queryRate, buf.data());
                for (std::size_t s = 0; s < S; ++s) R.truthAtQuery[R.queryOffsets[p * S + s] + i] = buf[s];
            }
            for (std::size_t s = 0; s < S; ++s)
                for (std::size_t i = R.queryOffsets[p * S + s] + Q; i < R.queryOffsets[p * S + s + 1]; ++i) {
                    take.truthAt(p, R.queryTimes[i], buf.data());
                    R.truthAtQuery[i] = buf[s];
                }
        }
        std::vector<Quatd> interp(NQ);
        KeyframeTracksd tr{R.keyOffsets, R.keyTimes, trueKeys};
        cpu::sampleTracks<double>(tr, R.queryOffsets, R.queryTimes, interp, true);
        Accum ta, tb;
        for (std::size_t j = 0; j < T; ++j)
            for (std::size_t i = R.queryOffsets[j]; i < R.queryOffsets[j + 1]; ++i) {
                ta.add(qangle(R.slerpOut[i], R.truthAtQuery[i]),
                       qangle(interp[i], R.truthAtQuery[i]) + trackKeyBound[j]);
                std::uint32_t a = keyA[i], b = std::min(a + 1, R.keyOffsets[j + 1] - 1);
                Quatd n = cpu::nlerpOne(trueKeys[a], trueKeys[b], double(u[i]));  // NLERP of the exact keys
                tb.add(qangle(R.nlerpOut[i], R.truthAtQuery[i]), qangle(n, R.truthAtQuery[i]) + trackKeyBound[j]);
            }
        ta.into(s2a);
        tb.into(s2b);
        // Fill the flagged stage-1 frames from the SLERP track.
        R.filled = R.poseQ;
        for (std::size_t p = 0; p < P; ++p)
            for (std::size_t s = 0; s < S; ++s)
                for (std::size_t f = 0; f < F; ++f) {
                    std::size_t g = take.group(p, f, s), i = fillQuery[g];
                    if (i == SIZE_MAX) continue;
                    R.filled[g] = R.slerpOut[i];
                    R.poseErr[g] = qangle(R.filled[g], take.trueQ[g]);
                    R.poseBound[g] = qangle(interp[i], R.truthAtQuery[i]) + trackKeyBound[p * S + s];
                }
    }
    char kr[200];
    std::snprintf(kr, sizeof kr,
                  "%zu tracks, keys at %.3g Hz (%zu, flagged frames dropped), %zu queries at %.0f Hz + %zu fills", T,
                  R.keyRateActual, R.keys.size(), Q * T, opt.queryRate, NQ - Q * T);
    s2a.note = std::string(kr) + (s2a.note.empty() ? "" : "; " + s2a.note);
    R.rows.push_back(s2a);
    R.rows.push_back(s2b);
    if (opt.keepInputs) R.nlerpQ0 = std::move(q0), R.nlerpQ1 = std::move(q1), R.nlerpT = std::move(u);
    q0 = {}, q1 = {}, u = {}, keyA = {};
}

/// Stage 3: joint rotations parent^-1 * child, Euler angles of three joints.
void stageJoints(Context& ctx, const Take& take, const PipelineOptions& opt, PipelineResult& R) {
    const std::size_t P = take.performers, F = take.frames, S = take.segments(), G = take.groups();
    for (std::size_t s = 0; s < S; ++s)
        if (take.skeleton.parent[s] >= 0) R.jointSeg.push_back(int(s));
    const std::size_t J = R.jointSeg.size(), NJ = P * F * J;
    StageRow s3a, s3b;
    s3a.name = "3 joints";
    s3a.calls = "inverse, multiply";
    s3a.items = NJ;
    std::vector<Quat> inv(G), A(NJ), B(NJ);
    R.relative.resize(NJ);
    s3a.gpuMs = timeMs([&] { gpu::inverse(ctx, R.filled, inv); });
    s3a.deviceMs = ctx.lastDeviceTimeNs() / 1e6;
    for (std::size_t pf = 0; pf < P * F; ++pf)
        for (std::size_t j = 0; j < J; ++j) {
            std::size_t s = std::size_t(R.jointSeg[j]), par = std::size_t(take.skeleton.parent[s]);
            A[pf * J + j] = inv[pf * S + par];
            B[pf * J + j] = R.filled[pf * S + s];
        }
    s3a.gpuMs += timeMs([&] { gpu::multiply(ctx, A, B, R.relative); });
    s3a.deviceMs += ctx.lastDeviceTimeNs() / 1e6;
    std::vector<Quatd> relTrue(NJ);
    std::vector<double> relBound(NJ);
    {
        std::vector<Quatd> fd = toD(R.filled), invD(G), ad(NJ), bd(NJ), ref(NJ);
        s3a.cpuMs = timeMs([&] { cpu::inverse<double>(fd, invD); });
        for (std::size_t pf = 0; pf < P * F; ++pf)
            for (std::size_t j = 0; j < J; ++j) {
                std::size_t s = std::size_t(R.jointSeg[j]), par = std::size_t(take.skeleton.parent[s]);
                ad[pf * J + j] = invD[pf * S + par];
                bd[pf * J + j] = fd[pf * S + s];
            }
        s3a.cpuMs += timeMs([&] { cpu::multiply<double>(ad, bd, ref); });
        CpuAccum c;
        for (std::size_t i = 0; i < NJ; ++i) c.add(compare::quat(R.relative[i], ref[i], false), kQuatTol);
        c.into(s3a, kQuatTol, "component");
        Accum t;
        for (std::size_t pf = 0; pf < P * F; ++pf)
            for (std::size_t j = 0; j < J; ++j) {
                std::size_t s = std::size_t(R.jointSeg[j]), par = std::size_t(take.skeleton.parent[s]);
                std::size_t i = pf * J + j;
                relTrue[i] = qmul(qconj(take.trueQ[pf * S + par]), take.trueQ[pf * S + s]);
                relBound[i] = R.poseBound[pf * S + par] + R.poseBound[pf * S + s];
                t.add(qangle(R.relative[i], relTrue[i]), relBound[i]);
            }
        t.into(s3a);
    }
    if (opt.keepInputs) R.jointA = std::move(A), R.jointB = std::move(B);
    inv = {}, A = {}, B = {};
    R.rows.push_back(s3a);

    // Euler angles of three joints.
    EulerSeq seq = EulerSeq::parse(!opt.eulerSeq.empty()    ? opt.eulerSeq
                                   : !take.eulerSeq.empty() ? take.eulerSeq
                                                            : "YXZ");
    R.eulerSeq = seq.name();
    std::vector<int> pick = !opt.eulerJoints.empty() ? opt.eulerJoints : take.eulerSegments;
    if (pick.empty())
        for (const char* n : {"left_shank", "left_thigh", "left_upper_arm"})
            if (int s = take.skeleton.find(n); s > 0) pick.push_back(s);
    for (std::size_t j = 0; j < J && pick.size() < 3; ++j)
        if (std::find(pick.begin(), pick.end(), R.jointSeg[j]) == pick.end()) pick.push_back(R.jointSeg[j]);
    if (pick.size() > 3) pick.resize(3);
    for (int s : pick) {
        auto it = std::find(R.jointSeg.begin(), R.jointSeg.end(), s);
        if (it == R.jointSeg.end())
            throw InvalidArgument("segment " + std::to_string(s) + " has no parent: not a joint");
        R.eulerJoints.push_back(int(it - R.jointSeg.begin()));
    }
    const std::size_t K = R.eulerJoints.size(), NE = K * P * F;
    std::vector<Quat> ein(NE);
    std::vector<Quatd> etrueIn(NE);
    std::vector<double> ebound(NE);
    for (std::size_t k = 0; k < K; ++k)
        for (std::size_t pf = 0; pf < P * F; ++pf) {
            std::size_t i = pf * J + std::size_t(R.eulerJoints[k]);
            ein[k * P * F + pf] = R.relative[i];
            etrueIn[k * P * F + pf] = relTrue[i];
            ebound[k * P * F + pf] = relBound[i];
        }
    relTrue = {};
    relBound = {};
    s3b.name = "3 Euler " + R.eulerSeq;
    s3b.calls = "toEuler";
    s3b.items = NE;
    R.euler.resize(NE);
    R.gimbal.resize(NE);
    s3b.gpuMs = timeMs([&] { gpu::toEuler(ctx, ein, seq, R.euler, R.gimbal); });
    s3b.deviceMs = ctx.lastDeviceTimeNs() / 1e6;
    if (opt.keepInputs) R.eulerIn = ein;
    {
        std::vector<Quatd> ed = toD(ein);
        std::vector<Vec3d> ref(NE), tru(NE);
        std::vector<std::uint8_t> rl(NE), tl(NE);
        s3b.cpuMs = timeMs([&] { cpu::toEuler<double>(ed, seq, ref, rl); });
        cpu::toEuler<double>(etrueIn, seq, tru, tl);
        CpuAccum c;
        Accum t;
        R.eulerTruth.resize(NE);
        for (std::size_t i = 0; i < NE; ++i) {
            c.add(compare::euler(R.euler[i], R.gimbal[i], ref[i], rl[i], seq), kAngleTol);
            R.eulerTruth[i] = toVf(tru[i]);
            R.gimbalCount += R.gimbal[i] != 0;
            double lock = seq.proper() ? std::fabs(std::sin(tru[i].y)) : std::fabs(std::cos(tru[i].y));
            R.nearLockCount += lock < std::sin(15 * std::numbers::pi / 180);
            // the first and third angles move by up to 1 / (distance to lock) of the rotation's error
            t.add(compare::euler(R.euler[i], R.gimbal[i], tru[i], tl[i], seq),
                  ebound[i] * (1 + 2 / std::max(lock, 1e-6)));
        }
        c.into(s3b, kAngleTol, "rad");
        t.into(s3b);
    }
    {
        std::string names;
        for (std::size_t k = 0; k < K; ++k)
            names += (k ? ", " : "") + take.skeleton.names[std::size_t(R.jointSeg[std::size_t(R.eulerJoints[k])])];
        s3b.note = "joints " + names + "; " + std::to_string(R.gimbalCount) + " gimbal-lock flag(s), " +
                   std::to_string(R.nearLockCount) + " frame(s) within 15 deg of lock";
    }
    R.rows.push_back(s3b);
}

/// Stage 4: session means per segment and crowd means per frame, in one meanGroups call.
void stageMeans(Context& ctx, const Take& take, const PipelineOptions& opt, PipelineResult& R) {
    const std::size_t P = take.performers, F = take.frames, S = take.segments();
    int crowd = take.skeleton.find("head");
    R.crowdSegment = crowd < 0 ? 0 : crowd;
    const std::size_t NM = P * S + F;
    std::vector<Quat> mq(P * S * F + F * P);
    std::vector<Quatd> mtrue(mq.size());
    std::vector<double> mbound(mq.size());
    std::vector<std::uint32_t> moff(NM + 1);
    std::size_t at = 0;
    for (std::size_t p = 0; p < P; ++p)
        for (std::size_t s = 0; s < S; ++s) {
            moff[p * S + s] = std::uint32_t(at);
            for (std::size_t f = 0; f < F; ++f, ++at) {
                std::size_t g = take.group(p, f, s);
                mq[at] = R.filled[g], mtrue[at] = take.trueQ[g], mbound[at] = R.poseBound[g];
            }
        }
    for (std::size_t f = 0; f < F; ++f) {
        moff[P * S + f] = std::uint32_t(at);
        for (std::size_t p = 0; p < P; ++p, ++at) {
            std::size_t g = take.group(p, f, std::size_t(R.crowdSegment));
            mq[at] = R.filled[g], mtrue[at] = take.trueQ[g], mbound[at] = R.poseBound[g];
        }
    }
    moff[NM] = std::uint32_t(at);
    StageRow s4;
    s4.name = "4 means";
    s4.calls = "meanGroups";
    s4.items = NM;
    R.means.resize(NM);
    s4.gpuMs = timeMs([&] { gpu::meanGroups(ctx, mq, moff, R.means); });
    s4.deviceMs = ctx.lastDeviceTimeNs() / 1e6;
    if (opt.keepInputs) R.meanIn = mq, R.meanOffsets = moff;
    {
        std::vector<Quatd> md = toD(mq);
        std::vector<MeanResult> ref(NM), tru(NM);
        s4.cpuMs = timeMs([&] { cpu::meanGroups<double>(md, moff, ref); });
        cpu::meanGroups<double>(mtrue, moff, tru);
        CpuAccum c;
        Accum t;
        for (std::size_t m = 0; m < NM; ++m) {
            double allowance = compare::alignAllowance(ref[m].eigenvalues);
            c.add(qangle(R.means[m].q, ref[m].q), kAlignRotationTol * allowance);
            double worst = 0;
            for (std::uint32_t i = moff[m]; i < moff[m + 1]; ++i) worst = std::max(worst, mbound[i]);
            double gap = (tru[m].eigenvalues[0] - tru[m].eigenvalues[1]) / std::max(tru[m].weight, 1e-300);
            t.add(qangle(R.means[m].q, tru[m].q), 4 * worst / std::max(gap, 1e-12));
        }
        c.into(s4, kAlignRotationTol, "rad");
        t.into(s4);
    }
    s4.note = std::to_string(P * S) + " session means (every segment of every performer over " + std::to_string(F) +
              " frames), " + std::to_string(F) + " crowd means of " + take.skeleton.names[std::size_t(R.crowdSegment)] +
              " (over " + std::to_string(P) + " performers, per frame)";
    R.rows.push_back(s4);
}

/// Stage 5: the validation summary over every row.
void stageSummary(PipelineResult& R) {
    StageRow s5;
    s5.name = "6 validation";
    s5.calls = "CPU reference + truth";
    for (const auto& r : R.rows) {
        s5.items += r.items;
        s5.gpuMs += r.gpuMs;
        s5.deviceMs += r.deviceMs;
        s5.cpuMs += r.cpuMs;
        s5.worstCpuRatio = std::max(s5.worstCpuRatio, r.worstCpuRatio);
        s5.worstTruthRatio = std::max(s5.worstTruthRatio, r.worstTruthRatio);
        s5.truthOver += r.truthOver;
        s5.ok = s5.ok && r.ok;
    }
    s5.maxErrVsCpu = s5.worstCpuRatio;
    s5.tolVsCpu = 1;
    s5.errUnit = "x tol";
    s5.note = "worst error / tolerance vs CPU " + std::to_string(s5.worstCpuRatio).substr(0, 6) +
              ", worst truth error / bound " + std::to_string(s5.worstTruthRatio).substr(0, 6);
    R.rows.push_back(s5);
    R.ok = s5.ok;
}

}  // namespace

double gridQueries(double tracks, double seconds, const PipelineOptions& opt) {
    return tracks * (std::floor(seconds * opt.queryRate + 1e-9) + 1);
}

PipelineResult runPipeline(Context& ctx, const Take& take, const PipelineOptions& opt) {
    if (take.segments() < 2) throw InvalidArgument("the pipeline needs at least 2 segments (a joint)");
    if (const double q = gridQueries(double(take.performers) * double(take.segments()), take.duration(), opt);
        !(q <= kMaxGridQueries)) {
        char b[300];
        std::snprintf(
            b, sizeof b,
            "the take lasts %.6g s: resampled at %.6g Hz, its %zu tracks would need %.3g grid points; at most %.3g",
            take.duration(), opt.queryRate, take.performers * take.segments(), q, kMaxGridQueries);
        throw InvalidArgument(b);
    }
    PipelineResult R;
    R.rows = take.prepRows;
    auto progress = [&](const char* name, int done) {
        if (opt.progress) opt.progress(name, done / 5.0);
    };
    warmUp(ctx);
    progress("1 poses (alignGroups, alignGroupsRobust)", 0);
    stagePoses(ctx, take, R);
    progress("2 resample (sampleTracks, nlerp)", 1);
    stageResample(ctx, take, opt, R);
    progress("3 joints (inverse, multiply, toEuler)", 2);
    stageJoints(ctx, take, opt, R);
    progress("4 means (meanGroups)", 3);
    stageMeans(ctx, take, opt, R);
    progress("5 skin (skin: LBS, DQS)", 4);
    SkinOptions so = opt.skin;
    so.keepInputs = so.keepInputs || opt.keepInputs;
    if (so.enabled) stageSkin(ctx, take, so, R);
    stageSummary(R);
    progress("done", 5);
    return R;
}

}  // namespace quatvk::demo
