// RANSAC (quatvk/ransac.hpp) parts shared by the GPU path (ops/align_ransac.cpp) and the CPU
// reference (cpu/align_ransac.cpp): option checks, the triad fit of a sample in double, the
// hypothesis comparison, inlier selection and the refinement loop (Horn fits on the inliers by a
// caller-supplied alignGroups). Internal.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "common/checks.hpp"
#include "cpu/detail.hpp"
#include "quatvk/ransac.hpp"

namespace quatvk::solve {

/// Argument and option checks of both paths (InvalidArgument naming the option or argument).
template <class T>
void checkRansac(const char* op, std::span<const Vec3T<T>> src, std::span<const Vec3T<T>> dst,
                 std::span<const std::uint32_t> offsets, std::size_t groups, std::size_t inliers,
                 const RansacOptions& o) {
    detail::checkSize(op, "dst", dst.size(), src.size(), "one per source point");
    if (inliers) detail::checkSize(op, "inliers", inliers, src.size(), "one per point, or none");
    detail::checkOffsets(op, offsets, src.size(), groups);
    if (!(std::isfinite(o.threshold) && o.threshold > 0))
        detail::failArgument(
            op, "RansacOptions::threshold = " + std::to_string(o.threshold) + " must be a finite residual norm > 0");
    if (o.hypotheses < 1 || o.hypotheses > kRansacMaxHypotheses)
        detail::failArgument(op, "RansacOptions::hypotheses = " + std::to_string(o.hypotheses) + " must be 1 .. " +
                                     std::to_string(kRansacMaxHypotheses));
    if (o.refineIterations < 1 || o.refineIterations > 100)
        detail::failArgument(
            op, "RansacOptions::refineIterations = " + std::to_string(o.refineIterations) + " must be 1 .. 100");
}

/// The exact rigid fit of three point pairs (triad): b - cb = R (a - ca). false: degenerate.
struct Triad {
    Mat3d R;
    Vec3d ca, cb;
};

inline bool frameOf(const Vec3d& p0, const Vec3d& p1, const Vec3d& p2, double f[3][3]) {
    const double u[3] = {p1.x - p0.x, p1.y - p0.y, p1.z - p0.z}, v[3] = {p2.x - p0.x, p2.y - p0.y, p2.z - p0.z};
    const double w[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    const double nu = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    const double nv = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    const double nw = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    if (!(nw > kRansacCollinear * nu * nv) || !std::isfinite(nw)) return false;
    for (int k = 0; k < 3; ++k) f[0][k] = u[k] / nu, f[2][k] = w[k] / nw;  // rows: e1, e2, e3
    f[1][0] = f[2][1] * f[0][2] - f[2][2] * f[0][1];
    f[1][1] = f[2][2] * f[0][0] - f[2][0] * f[0][2];
    f[1][2] = f[2][0] * f[0][1] - f[2][1] * f[0][0];
    return true;
}

template <class T> Vec3d toD(const Vec3T<T>& p) { return {double(p.x), double(p.y), double(p.z)}; }

template <class T> bool triadFit(const Vec3T<T>* a, const Vec3T<T>* b, const std::uint32_t idx[3], Triad& t) {
    const Vec3d a0 = toD(a[idx[0]]), a1 = toD(a[idx[1]]), a2 = toD(a[idx[2]]);
    const Vec3d b0 = toD(b[idx[0]]), b1 = toD(b[idx[1]]), b2 = toD(b[idx[2]]);
    double fa[3][3], fb[3][3];
    if (!frameOf(a0, a1, a2, fa) || !frameOf(b0, b1, b2, fb)) return false;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) t.R(i, j) = fb[0][i] * fa[0][j] + fb[1][i] * fa[1][j] + fb[2][i] * fa[2][j];
    t.ca = {(a0.x + a1.x + a2.x) / 3, (a0.y + a1.y + a2.y) / 3, (a0.z + a1.z + a2.z) / 3};
    t.cb = {(b0.x + b1.x + b2.x) / 3, (b0.y + b1.y + b2.y) / 3, (b0.z + b1.z + b2.z) / 3};
    return true;
}

/// |r|^2 of b - cb - R (a - ca).
template <class T> double residual2(const Triad& t, const Vec3T<T>& a, const Vec3T<T>& b) {
    const double d[3] = {double(a.x) - t.ca.x, double(a.y) - t.ca.y, double(a.z) - t.ca.z};
    double s = 0;
    const double e[3] = {double(b.x) - t.cb.x, double(b.y) - t.cb.y, double(b.z) - t.cb.z};
    for (int i = 0; i < 3; ++i) {
        const double r = e[i] - (t.R(i, 0) * d[0] + t.R(i, 1) * d[1] + t.R(i, 2) * d[2]);
        s += r * r;
    }
    return s;
}

/// The best hypothesis so far: more inliers, then a lower MSAC cost; equal: the earlier (lower
/// index) stays.
struct Score {
    std::uint32_t count = 0;
    double cost = std::numeric_limits<double>::infinity();
    std::int64_t index = -1;
    void offer(std::uint32_t c, double m, std::int64_t h) {
        if (c > count || (c == count && m < cost)) count = c, cost = m, index = h;
    }
};

/// A Horn fit as a triad (R, centroids) for the inlier selection.
inline Triad triadOf(const AlignResult& r) {
    Triad t;
    t.R = r.matrix;
    t.ca = {0, 0, 0};
    t.cb = r.translation;
    return t;
}

/// Selects the inliers of problem [b, b + n) under t into sel; returns their count.
template <class T>
std::uint32_t selectInliers(const Vec3T<T>* a, const Vec3T<T>* bp, std::size_t n, const Triad& t, double thr2,
                            std::uint8_t* sel) {
    std::uint32_t c = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const double r2 = residual2(t, a[i], bp[i]);
        sel[i] = r2 <= thr2;  // NaN: never
        c += sel[i];
    }
    return c;
}

/// The best hypothesis of every problem (-1: none with 3 or more inliers), options checked by the
/// caller: the CPU reference's scores in double (cpu/align_ransac.cpp), the device's in float32
/// (ops/align_ransac.cpp). Both draw the same samples and break ties alike.
template <class T>
std::vector<std::int64_t> ransacBestCpu(std::span<const Vec3T<T>> src, std::span<const Vec3T<T>> dst,
                                        std::span<const std::uint32_t> offsets, const RansacOptions& o);
std::vector<std::int64_t> ransacBestGpu(Context& ctx, std::span<const Vec3> src, std::span<const Vec3> dst,
                                        std::span<const std::uint32_t> offsets, const RansacOptions& o);

/// The result of a problem without consensus.
inline AlignResult noConsensus() {
    AlignResult r;
    r.flags = kAlignNoConsensus;
    for (double& c : r.covariance) c = std::numeric_limits<double>::quiet_NaN();
    return r;
}

/// From the best hypothesis of each problem (-1: none) to the results: inliers of the hypothesis,
/// then Horn fits of the inliers (fit = an alignGroups over compacted points, all problems still
/// refining in one call) and re-selection until the sets stop changing.
template <class T, class Fit>
void ransacRefine(std::span<const Vec3T<T>> src, std::span<const Vec3T<T>> dst, std::span<const std::uint32_t> offsets,
                  const std::vector<std::int64_t>& best, const RansacOptions& o, std::span<AlignResult> out,
                  std::span<std::uint8_t> inliersOut, const Fit& fit) {
    const std::size_t G = out.size(), N = src.size();
    const double thr2 = o.threshold * o.threshold;
    std::vector<std::uint8_t> sel(N, 0), next(N, 0);
    std::vector<std::size_t> active;
    for (std::size_t g = 0; g < G; ++g) {
        out[g] = noConsensus();
        const std::uint32_t b = offsets[g], n = offsets[g + 1] - b;
        if (best[g] < 0) continue;
        std::uint32_t idx[3];
        ransacSample(o.seed, std::uint32_t(g), std::uint32_t(best[g]), n, idx);
        Triad t;
        if (!triadFit(src.data() + b, dst.data() + b, idx, t)) continue;
        if (selectInliers(src.data() + b, dst.data() + b, n, t, thr2, sel.data() + b) >= 3) active.push_back(g);
        else std::fill(sel.begin() + b, sel.begin() + b + n, 0);
    }
    std::vector<Vec3T<T>> ca, cb;
    std::vector<std::uint32_t> coff;
    std::vector<AlignResult> res;
    for (std::uint32_t it = 0; it < o.refineIterations && !active.empty(); ++it) {
        ca.clear(), cb.clear(), coff.assign(1, 0);
        for (std::size_t g : active) {
            for (std::uint32_t i = offsets[g]; i < offsets[g + 1]; ++i)
                if (sel[i]) ca.push_back(src[i]), cb.push_back(dst[i]);
            coff.push_back(std::uint32_t(ca.size()));
        }
        res.assign(active.size(), AlignResult{});
        fit(std::span<const Vec3T<T>>(ca), std::span<const Vec3T<T>>(cb), std::span<const std::uint32_t>(coff),
            std::span<AlignResult>(res));
        std::vector<std::size_t> still;
        for (std::size_t k = 0; k < active.size(); ++k) {
            const std::size_t g = active[k];
            const std::uint32_t b = offsets[g], n = offsets[g + 1] - b;
            out[g] = res[k];
            if (res[k].flags & (kAlignNonFinite | kAlignBadWeight)) continue;  // keep the set fitted
            const std::uint32_t c =
                selectInliers(src.data() + b, dst.data() + b, n, triadOf(res[k]), thr2, next.data() + b);
            if (c < 3 || std::equal(next.begin() + b, next.begin() + b + n, sel.begin() + b)) continue;
            if (it + 1 == o.refineIterations) continue;  // the last fit: its set is the one reported
            std::copy(next.begin() + b, next.begin() + b + n, sel.begin() + b);
            still.push_back(g);
        }
        active.swap(still);
    }
    if (!inliersOut.empty()) std::copy(sel.begin(), sel.end(), inliersOut.begin());
}

}  // namespace quatvk::solve
