#include "poses_robust.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include "qmath.hpp"
#include "quatvk/align_robust.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/ransac.hpp"
#include "quatvk/tolerances.hpp"

namespace quatvk::demo {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDeg = 57.29577951308232;

double ms(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

struct Quantiles {
    double median = 0, p99 = 0, max = 0;
    std::size_t n = 0;
};
Quantiles quantiles(std::vector<double> e) {  // the pick rule of the other stages' rows
    Quantiles q;
    q.n = e.size();
    if (e.empty()) return q;
    auto pick = [&](double f) {
        std::size_t k = std::min(e.size() - 1, std::size_t(f * double(e.size() - 1) + 0.5));
        std::nth_element(e.begin(), e.begin() + std::ptrdiff_t(k), e.end());
        return e[k];
    };
    q.max = *std::max_element(e.begin(), e.end());
    q.p99 = pick(0.99);
    q.median = pick(0.5);
    return q;
}

/// The rigid map x -> R x + t of a fit (R from its quaternion, normalised), for residuals of many points.
struct Rigid {
    double m[9], t[3];
    Rigid(const Quatd& q0, const Vec3d& tr) {
        const Quatd q = qnormalized(q0);
        const double x = q.x, y = q.y, z = q.z, w = q.w;
        const double r[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - z * w),     2 * (x * z + y * w),
                             2 * (x * y + z * w),     1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                             2 * (x * z - y * w),     2 * (y * z + x * w),     1 - 2 * (x * x + y * y)};
        std::copy(r, r + 9, m);
        t[0] = tr.x, t[1] = tr.y, t[2] = tr.z;
    }
    /// |b - (R a + t)|^2
    double residual2(const Vec3& a, const Vec3& b) const {
        const double ax = a.x, ay = a.y, az = a.z;
        const double dx = b.x - (m[0] * ax + m[1] * ay + m[2] * az + t[0]);
        const double dy = b.y - (m[3] * ax + m[4] * ay + m[5] * az + t[1]);
        const double dz = b.z - (m[6] * ax + m[7] * ay + m[8] * az + t[2]);
        return dx * dx + dy * dy + dz * dz;
    }
};

}  // namespace

std::string describeAngles(std::vector<double> rad) {
    if (rad.empty()) return "none";
    Quantiles q = quantiles(std::move(rad));
    char b[120];
    std::snprintf(b, sizeof b, "median %.3g / p99 %.3g / max %.3g deg", q.median * kDeg, q.p99 * kDeg, q.max * kDeg);
    return b;
}

std::string describeMetres(std::vector<double> m) {
    if (m.empty()) return "none";
    Quantiles q = quantiles(std::move(m));
    char b[120];
    std::snprintf(b, sizeof b, "median %.2g / max %.2g m", q.median, q.max);
    return b;
}

void stagePosesRobust(Context& ctx, const Take& take, const AlignOptions& ao, double sigmaEff, PipelineResult& R) {
    const std::size_t G = take.groups(), N = take.src.size();
    StageRow s;
    s.name = "1 poses robust";
    s.calls = "alignRansac + alignGroupsRobust (tls)";
    s.items = G;
    RobustOptions ro;
    ro.loss = RobustLoss::tls;
    ro.threshold = kRobustSigmas * sigmaEff;
    const double c = *ro.threshold;
    R.robustThreshold = c;
    R.robustFlags.assign(G, 0);
    R.robustRefit.assign(G, 0);
    std::vector<std::uint8_t> inl(N, 0);

    // Which groups need the robust fit: those whose plain fit leaves a visible marker beyond c. The
    // others are the TLS fit's fixed point already (every marker within c keeps weight 1: the refit is
    // the plain fit), so they keep the plain pose and all their visible markers as inliers. The refitted
    // groups are gathered with their visible markers only (RANSAC takes no weights).
    auto t0 = std::chrono::steady_clock::now();
    std::vector<std::uint32_t> pick, pointOf, off{0};
    std::vector<Vec3> src, dst;
    for (std::size_t g = 0; g < G; ++g) {
        const std::uint32_t o = take.offsets[g], e = take.offsets[g + 1];
        if (R.poseFlags[g]) {  // fewer than 3 visible markers: as the robust call, no fit
            R.robustFlags[g] = R.poseFlags[g] | kAlignRobustFailed;
            continue;
        }
        const Rigid fit(toQd(R.poseQ[g]), toVd(R.poseT[g]));
        bool beyond = false;
        for (std::uint32_t i = o; i < e; ++i) {
            if (!(take.weight[i] > 0)) continue;
            inl[i] = 1;
            beyond = beyond || !(fit.residual2(take.src[i], take.dst[i]) <= c * c);
        }
        if (!beyond) continue;
        pick.push_back(std::uint32_t(g));
        for (std::uint32_t i = o; i < e; ++i)
            if (take.weight[i] > 0) pointOf.push_back(i), src.push_back(take.src[i]), dst.push_back(take.dst[i]);
        off.push_back(std::uint32_t(src.size()));
    }
    const double selectMs = ms(t0);
    const std::size_t M = pick.size();
    std::vector<AlignResult> start(M), res(M);
    std::vector<std::uint8_t> subInl(src.size());
    RansacOptions rs;
    rs.threshold = c;
    // 64 hypotheses: a group of 5 markers has 10 triples, one of 8 with a swap 20 clean ones among 56.
    // One refinement: the TLS iterations that follow re-select the inliers anyway.
    rs.hypotheses = 64;
    rs.refineIterations = 1;
    rs.seed = take.group(0, 0, 0) + 0x5eed;
    ro.start = start;
    double ransacMs = 0, robustMs = 0;
    if (M) {
        auto t1 = std::chrono::steady_clock::now();
        gpu::alignRansac(ctx, src, dst, off, start, {}, rs);
        ransacMs = ms(t1);
        s.deviceMs = ctx.lastDeviceTimeNs() / 1e6;
        t1 = std::chrono::steady_clock::now();
        gpu::alignGroupsRobust(ctx, src, dst, off, res, {}, ao, ro, {}, subInl);
        robustMs = ms(t1);
        s.deviceMs += ctx.lastDeviceTimeNs() / 1e6;
    }
    // Ambiguity, from the data alone: another rigid fit that explains as many visible markers within c
    // (e.g. 3 clean markers and a swapped pair that, with a clean marker half way between them, fits a
    // half turn as well). Such a group cannot be decided from its frame: flagged, not trusted. A rival
    // inlier set shares at most 2 markers with the fit's k inliers, so only groups with n >= 2k - 2
    // visible markers can have one; their triples not within the inliers are fitted (cpu::alignGroups)
    // and scored on all n markers.
    std::vector<std::uint8_t> ambiguous(M, 0);
    double ambiguityMs = 0;
    std::size_t rivalTriples = 0;
    if (M) {
        auto t1 = std::chrono::steady_clock::now();
        std::vector<Vec3> ts, td;
        std::vector<std::uint32_t> toff{0}, tgroup;
        for (std::size_t j = 0; j < M; ++j) {
            const std::uint32_t o = off[j], n = off[j + 1] - o;
            std::uint32_t k = 0;
            for (std::uint32_t i = o; i < o + n; ++i) k += subInl[i] != 0;
            if (res[j].flags || k < 3 || n + 2 < 2 * k) continue;
            for (std::uint32_t a = o; a < o + n; ++a)
                for (std::uint32_t b = a + 1; b < o + n; ++b)
                    for (std::uint32_t d = b + 1; d < o + n; ++d) {
                        if (subInl[a] && subInl[b] && subInl[d]) continue;
                        for (std::uint32_t i : {a, b, d}) ts.push_back(src[i]), td.push_back(dst[i]);
                        toff.push_back(std::uint32_t(ts.size()));
                        tgroup.push_back(std::uint32_t(j));
                    }
        }
        rivalTriples = tgroup.size();
        // in slices: an AlignResult is about 0.5 kB
        const std::size_t slice = 1 << 14;
        std::vector<AlignResult> tr(std::min(slice, rivalTriples));
        std::vector<std::uint32_t> soff;
        for (std::size_t t0 = 0; t0 < rivalTriples; t0 += slice) {
            const std::size_t nt = std::min(slice, rivalTriples - t0);
            soff.assign(nt + 1, 0);
            for (std::size_t i = 0; i <= nt; ++i) soff[i] = toff[t0 + i] - toff[t0];
            std::span<const Vec3> a(ts.data() + toff[t0], 3 * nt), d(td.data() + toff[t0], 3 * nt);
            cpu::alignGroups<float>(a, d, soff, std::span(tr.data(), nt), {}, ao);  // a check of the data, in double
            for (std::size_t u = 0; u < nt; ++u) {
                const std::size_t j = tgroup[t0 + u];
                if (tr[u].flags || ambiguous[j]) continue;
                const Rigid fit(tr[u].q, tr[u].translation);
                std::uint32_t k = 0, count = 0;
                bool same = true;
                for (std::uint32_t i = off[j]; i < off[j + 1]; ++i) {
                    const bool in = fit.residual2(src[i], dst[i]) <= c * c;
                    k += subInl[i] != 0, count += in, same = same && in == (subInl[i] != 0);
                }
                if (!same && count >= k) ambiguous[j] = 1;
            }
        }
        ambiguityMs = ms(t1);
    }
    s.gpuMs = selectMs + ransacMs + robustMs + ambiguityMs;
    R.robustAmbiguous.assign(G, 0);
    R.ambiguousCount = 0;
    for (std::size_t j = 0; j < M; ++j) {
        R.robustAmbiguous[pick[j]] = ambiguous[j];
        R.ambiguousCount += ambiguous[j];
    }
    for (std::size_t j = 0; j < M; ++j) {
        const std::size_t g = pick[j];
        R.poseQ[g] = toQf(res[j].q);
        R.poseT[g] = toVf(res[j].translation);
        R.robustFlags[g] = res[j].flags;
        R.robustRefit[g] = 1;
        for (std::uint32_t k = off[j]; k < off[j + 1]; ++k) inl[pointOf[k]] = subInl[k];
    }
    R.robustRefitCount = M;

    // The CPU twin on the same problems from the same start, held to the plain fit's bound with the
    // conditioning allowance of the weighted problem it ends at (and the same flags).
    std::size_t over = 0, flagMismatch = 0;
    double worstCpu = 0;
    if (M) {
        std::vector<AlignResult> ref(M);
        auto t1 = std::chrono::steady_clock::now();
        cpu::alignGroupsRobust<float>(src, dst, off, ref, {}, ao, ro);
        s.cpuMs = selectMs + ms(t1);
        for (std::size_t j = 0; j < M; ++j) {
            if (ref[j].flags != res[j].flags) ++flagMismatch;
            if (ref[j].flags) continue;
            double e = qangle(res[j].q, ref[j].q);
            double tol = kAlignRotationTol * compare::alignAllowance(ref[j].eigenvalues);
            if (!(e <= s.maxErrVsCpu)) s.maxErrVsCpu = e;
            if (!(e / tol <= worstCpu)) worstCpu = e / tol;
            if (!(e <= tol)) ++over;
        }
    }
    s.tolVsCpu = kAlignRotationTol;
    s.worstCpuRatio = worstCpu;
    s.errUnit = "rad";
    std::string notes;
    auto note = [&](const std::string& t) { notes += (notes.empty() ? "" : "; ") + t; };
    {
        char b[300];
        std::snprintf(b, sizeof b,
                      "threshold %.3g mm (%.0f sigma); refitted: the %zu groups with a visible marker beyond it "
                      "under the plain fit (RANSAC, %u hypotheses, then TLS from its fit; GPU ms: selection %.0f, "
                      "alignRansac %.0f, alignGroupsRobust %.0f), the others keep the plain fit",
                      c * 1000, kRobustSigmas, M, rs.hypotheses, selectMs, ransacMs, robustMs);
        note(b);
    }
    if (over) s.ok = false, note(std::to_string(over) + " item(s) out of tolerance vs the CPU reference");
    if (flagMismatch) s.ok = false, note(std::to_string(flagMismatch) + " flag(s) differ from the CPU reference");

    // Truth: each trusted robust pose within the noise bound of the clean markers it kept. Groups with
    // fewer than 3 clean visible markers cannot be fitted from the data: flagged here (from the truth)
    // and counted, whether the fit flagged them or not.
    R.faultyGroup.assign(G, 0);
    R.unfittable.assign(G, 0);
    R.faultyCount = R.unfittableCount = R.robustFlaggedCount = R.flaggedCount = 0;
    std::vector<double> errAll, errFaultyRobust, errFaultyPlain;
    std::vector<float> w;
    std::size_t truthOver = 0, lost = 0, unflaggedUnfittable = 0, rejected = 0;
    std::size_t rejectedClean = 0, trustedClean = 0, rejectedFaulty = 0, fittableFaulty = 0;
    double boundMax = 0, worst = 0;
    for (std::size_t g = 0; g < G; ++g) {
        const std::uint32_t o = take.offsets[g], n = take.offsets[g + 1] - o;
        std::size_t vis = 0, bad = 0, inliers = 0;
        w.assign(n, 0.0f);
        for (std::uint32_t i = 0; i < n; ++i) {
            bool v = take.weight[o + i] > 0, f = !take.fault.empty() && take.fault[o + i] != 0;
            vis += v, bad += v && f, inliers += v && inl[o + i];
            if (v && !f && inl[o + i]) w[i] = take.weight[o + i];
        }
        const std::size_t clean = vis - bad;
        R.faultyGroup[g] = bad > 0;
        R.faultyCount += bad > 0;
        const bool plainFlag = R.poseFlags[g] != 0;
        R.unfittable[g] = !plainFlag && bad > 0 && clean < 3;
        R.unfittableCount += R.unfittable[g];
        const bool robustFlag = !plainFlag && (R.robustFlags[g] != 0 || inliers < 3 || R.robustAmbiguous[g]);
        R.robustFlaggedCount += robustFlag;
        rejected += robustFlag && !R.unfittable[g];
        if (!plainFlag && !bad) trustedClean += 1, rejectedClean += robustFlag;
        if (!plainFlag && bad && !R.unfittable[g]) fittableFaulty += 1, rejectedFaulty += robustFlag;
        if (R.unfittable[g] && !robustFlag) ++unflaggedUnfittable;
        R.flagged[g] = plainFlag || robustFlag || R.unfittable[g];
        R.flaggedCount += R.flagged[g];
        if (R.flagged[g]) {
            R.poseErr[g] = 0, R.poseBound[g] = 0;
            continue;
        }
        PoseBound b = poseBound(take.src.data() + o, w.data(), n, sigmaEff);
        double e = qangle(R.poseQ[g], take.trueQ[g]);
        R.poseErr[g] = e;
        R.poseBound[g] = b.rotation;
        errAll.push_back(e);
        if (bad) errFaultyRobust.push_back(e), errFaultyPlain.push_back(R.plainErr[g]);
        if (!(b.rotation < kInf)) {  // fewer than 3 clean markers kept: the fit lost the clean ones
            ++lost, ++truthOver;
            continue;
        }
        boundMax = std::max(boundMax, b.rotation);
        double r = b.rotation > 0 ? e / b.rotation : (e > 0 ? kInf : 0);
        if (!(r <= 1)) ++truthOver;
        if (!(r <= worst)) worst = r;
    }
    Quantiles qa = quantiles(errAll);
    s.hasTruth = true;
    s.truthMedian = qa.median, s.truthP99 = qa.p99, s.truthMax = qa.max;
    s.truthBoundMax = boundMax;
    s.worstTruthRatio = lost ? kInf : worst;
    s.truthOver = truthOver;
    if (truthOver) s.ok = false;
    {
        char b[400];
        std::snprintf(b, sizeof b,
                      "faults: %zu label swaps, %zu ghost markers, in %zu groups; %zu flagged: by the fit (< 3 "
                      "inliers, no consensus) or ambiguous (%zu: another rigid fit explains as many markers; %zu "
                      "triples tried, %.0f ms); %zu unfittable (fewer than 3 clean visible markers) flagged, %zu of "
                      "them not by the fit itself",
                      take.swapCount, take.ghostCount, R.faultyCount, R.robustFlaggedCount, R.ambiguousCount,
                      rivalTriples, ambiguityMs, R.unfittableCount, unflaggedUnfittable);
        note(b);
    }
    // A fit that rejects fittable groups gives no wrong pose, but one that rejects many is no use (a
    // threshold far below the actual noise rejects nearly every group). Groups without faults: at most 1%;
    // fittable groups with faults (some are ambiguous by nature, more at higher fault rates): at most 25%.
    {
        char b[300];
        std::snprintf(b, sizeof b,
                      "%zu fittable group(s) flagged: %zu of the %zu trusted groups without faults (at most 1%%), %zu "
                      "of the %zu fittable groups with faults (at most 25%%)",
                      rejected, rejectedClean, trustedClean, rejectedFaulty, fittableFaulty);
        if (double(rejectedClean) > 0.01 * double(trustedClean) ||
            double(rejectedFaulty) > 0.25 * double(fittableFaulty))
            s.ok = false, note(std::string(b) + ": TOO MANY");
        else if (rejected) note(b);
    }
    if (lost) note(std::to_string(lost) + " fit(s) kept fewer than 3 clean markers");
    if (truthOver) note(std::to_string(truthOver) + " fit(s) beyond the noise bound of the clean markers kept");
    if (!errFaultyRobust.empty()) {
        note("on the " + std::to_string(errFaultyRobust.size()) + " fitted faulty groups: plain " +
             describeAngles(errFaultyPlain) + ", robust " + describeAngles(errFaultyRobust));
    }
    s.note = notes;
    R.rows.push_back(s);
}

}  // namespace quatvk::demo
