#include "poses_robust.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include "qmath.hpp"
#include "quatvk/align_robust.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/tolerances.hpp"

namespace quatvk::demo {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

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

std::string describe(const char* what, const Quantiles& q) {
    char b[200];
    std::snprintf(b, sizeof b, "%s median %.3g / p99 %.3g / max %.3g deg", what, q.median * 57.29577951308232,
                  q.p99 * 57.29577951308232, q.max * 57.29577951308232);
    return b;
}

}  // namespace

void stagePosesRobust(Context& ctx, const Take& take, const AlignOptions& ao, double sigmaEff, PipelineResult& R) {
    const std::size_t G = take.groups(), N = take.src.size();
    StageRow s;
    s.name = "1 poses robust";
    s.calls = "alignGroupsRobust (tls)";
    s.items = G;
    RobustOptions ro;
    ro.loss = RobustLoss::tls;
    ro.threshold = kRobustSigmas * sigmaEff;
    R.robustThreshold = *ro.threshold;
    std::vector<AlignResult> res(G);
    std::vector<std::uint8_t> inl(N);
    auto t0 = std::chrono::steady_clock::now();
    gpu::alignGroupsRobust(ctx, take.src, take.dst, take.offsets, res, take.weight, ao, ro, {}, inl);
    s.gpuMs = ms(t0);
    s.deviceMs = ctx.lastDeviceTimeNs() / 1e6;
    R.robustFlags.resize(G);
    for (std::size_t g = 0; g < G; ++g) {
        R.poseQ[g] = toQf(res[g].q);
        R.poseT[g] = toVf(res[g].translation);
        R.robustFlags[g] = res[g].flags;
    }
    // The CPU twin in slices, held to the plain fit's bound (and the same flags).
    std::size_t over = 0, flagMismatch = 0;
    double worstCpu = 0;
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
            auto t1 = std::chrono::steady_clock::now();
            cpu::alignGroupsRobust<float>(src, dst, off, ref, w, ao, ro);
            s.cpuMs += ms(t1);
            for (std::size_t i = 0; i < n; ++i) {
                std::size_t g = g0 + i;
                if (ref[i].flags != R.robustFlags[g]) ++flagMismatch;
                if (ref[i].flags) continue;
                // the plain fit's bound: with marker faults scaled by the conditioning of the weighted problem
                double e = qangle(R.poseQ[g], ref[i].q);
                double tol = kAlignRotationTol * (take.faulty(g) ? compare::alignAllowance(ref[i].eigenvalues) : 1.0);
                if (!(e <= s.maxErrVsCpu)) s.maxErrVsCpu = e;
                if (!(e / tol <= worstCpu)) worstCpu = e / tol;
                if (!(e <= tol)) ++over;
            }
        }
    }
    s.tolVsCpu = kAlignRotationTol;
    s.worstCpuRatio = worstCpu;
    s.errUnit = "rad";
    std::string notes;
    auto note = [&](const std::string& t) { notes += (notes.empty() ? "" : "; ") + t; };
    if (over) s.ok = false, note(std::to_string(over) + " item(s) out of tolerance vs the CPU reference");
    if (flagMismatch) s.ok = false, note(std::to_string(flagMismatch) + " flag(s) differ from the CPU reference");

    // Truth: each trusted robust pose within the noise bound of the clean markers it kept.
    R.faultyGroup.assign(G, 0);
    R.unfittable.assign(G, 0);
    R.faultyCount = R.unfittableCount = R.robustFlaggedCount = R.flaggedCount = 0;
    std::vector<double> errAll, errFaultyRobust, errFaultyPlain;
    std::vector<float> w;
    std::size_t truthOver = 0, lost = 0, unflaggedUnfittable = 0, rejected = 0, plainTrusted = 0;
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
        R.unfittable[g] = !plainFlag && bad > 0 && (clean < 3 || clean < 2 * bad);
        R.unfittableCount += R.unfittable[g];
        const bool robustFlag = !plainFlag && (R.robustFlags[g] != 0 || inliers < 3);
        R.robustFlaggedCount += robustFlag;
        plainTrusted += !plainFlag;
        rejected += robustFlag && !R.unfittable[g];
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
    char b[400];
    std::snprintf(b, sizeof b,
                  "threshold %.3g mm (%.0f sigma); faults: %zu label swaps, %zu ghost markers, in %zu groups; %zu "
                  "unfittable (fewer than 3 clean visible markers or not twice as many clean as faulty) flagged, %zu "
                  "of them not by the fit itself; %zu flagged by the fit (< 3 inliers)",
                  R.robustThreshold * 1000, kRobustSigmas, take.swapCount, take.ghostCount, R.faultyCount,
                  R.unfittableCount, unflaggedUnfittable, R.robustFlaggedCount);
    note(b);
    // A fit that rejects fittable groups gives no wrong pose, but one that rejects many is no use (a
    // threshold far below the actual noise rejects nearly every group).
    if (double(rejected) > 0.01 * double(plainTrusted)) {
        s.ok = false;
        note(std::to_string(rejected) + " fittable group(s) flagged by the fit: more than 1% of the " +
             std::to_string(plainTrusted) + " the plain fit trusts");
    }
    if (lost) note(std::to_string(lost) + " fit(s) kept fewer than 3 clean markers");
    if (!errFaultyRobust.empty()) {
        note("on the " + std::to_string(errFaultyRobust.size()) + " fitted faulty groups: " +
             describe("plain", quantiles(errFaultyPlain)) + ", " + describe("robust", quantiles(errFaultyRobust)));
    }
    s.note = notes;
    R.rows.push_back(s);
}

}  // namespace quatvk::demo
