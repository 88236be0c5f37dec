// GPU Horn's absolute orientation (align.hpp): per-point sums on the device
// (shaders/align.comp via ops/reduce.cpp), combined in double and finished on the host; then,
// with AlignOptions::rmsdPass, a second pass that sums the residuals of the fit.
#include <algorithm>
#include <cmath>

#include "common/checks.hpp"
#include "common/parallel.hpp"
#include "cpu/detail.hpp"
#include "ops/reduce.hpp"
#include "quatvk/align.hpp"
#include "solve/covariance.hpp"
#include "solve/finish.hpp"

namespace quatvk::gpu {
namespace {

constexpr std::uint32_t kParamFloats = 12;        // rows of s R with T in the fourth column
constexpr std::size_t kParallelFinishMin = 4096;  // groups: from here the covariances on the host's cores

ops::ReduceKernel alignKernel(bool weighted, bool residual, bool groups = false) {
    ops::ReduceKernel k;
    k.shader = vk::ShaderId::align;
    k.streams = 3;
    k.partialFloats = residual ? solve::kHornResidualFloats
                      : groups ? solve::kHornGroupPartialFloats
                               : solve::kHornPartialFloats;
    k.weighted = weighted;
    k.pass = residual ? 1 : 0;
    k.paramFloats = residual ? kParamFloats : 0;
    k.texelOnly = true;
    // Groups above this size are reduced as single problems (many partials, combined in double):
    // one invocation's float32 running sums were 4e-5 rad off for one group of 1M points. The
    // same for both passes (the residual pass must see the same `big` groups).
    k.maxGroupItems = 4096;
    return k;
}

/// A shift point near the centroid: the mean of up to 64 evenly spaced points, rounded to float
/// (a float, so that the device's subtraction p - shift is exact for nearby points and the host
/// knows the shift exactly).
Vec3 shiftOf(const Vec3* p, std::size_t n) {
    if (n == 0) return {0, 0, 0};
    std::size_t m = std::min<std::size_t>(n, 64);
    double s[3] = {0, 0, 0};
    for (std::size_t k = 0; k < m; ++k) {
        const Vec3& v = p[k * n / m];
        s[0] += v.x, s[1] += v.y, s[2] += v.z;
    }
    return {float(s[0] / double(m)), float(s[1] / double(m)), float(s[2] / double(m))};
}

struct One {
    const Vec3* src;
    const Vec3* dst;
    const float* w;
    std::size_t n;
};

/// The sums of one problem about (sa, sb) (default: shiftOf each).
solve::HornSums sumsOne(Context::Impl& c, ops::ReduceBuffers& ws, const One& p, const Vec3* shiftA = nullptr,
                        const Vec3* shiftB = nullptr) {
    solve::HornSums s;
    if (p.n == 0) return s;
    Vec3 sa = shiftA ? *shiftA : shiftOf(p.src, p.n), sb = shiftB ? *shiftB : shiftOf(p.dst, p.n);
    const float p0[4] = {sa.x, sa.y, sa.z, 0}, p1[4] = {sb.x, sb.y, sb.z, 0};
    const ops::ReduceStream streams[3] = {{p.src, 12}, {p.dst, 12}, {p.w, 4}};
    s.shiftA = {sa.x, sa.y, sa.z};
    s.shiftB = {sb.x, sb.y, sb.z};
    ops::reduceOne(c, ws, alignKernel(p.w != nullptr, false), streams, p.n, p0, p1, {},
                   [&](std::size_t, std::size_t count, const float* part) {
                       for (std::size_t i = 0; i < count; ++i) s.addPartial(part + i * solve::kHornPartialFloats);
                   });
    return s;
}

/// Whether a result gets a residual pass (flagged non-finite or weightless ones keep theirs).
bool wantsResidual(const AlignResult& r) { return !(r.flags & (kAlignNonFinite | kAlignBadWeight)); }

/// The fit in the kernel's frame: d_b - (M d_a + T) = b - (s R a + t), for d = p - shift.
void fitParams(const AlignResult& r, const Vec3d& shiftA, const Vec3d& shiftB, float* out) {
    Vec3d ra = cpu::detail::rotateUnit(r.q, shiftA);
    double T[3] = {r.translation.x + r.scale * ra.x - shiftB.x, r.translation.y + r.scale * ra.y - shiftB.y,
                   r.translation.z + r.scale * ra.z - shiftB.z};
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) out[4 * i + j] = float(r.scale * r.matrix(i, j));
        out[4 * i + 3] = float(T[i]);
    }
}

/// The second pass for one problem (shift as in its sums).
void residualOne(Context::Impl& c, ops::ReduceBuffers& ws, const One& p, const solve::HornSums& s, AlignResult& r) {
    if (p.n == 0 || !wantsResidual(r)) return;
    float prm[kParamFloats];
    fitParams(r, s.shiftA, s.shiftB, prm);
    const float p0[4] = {float(s.shiftA.x), float(s.shiftA.y), float(s.shiftA.z), 0};
    const float p1[4] = {float(s.shiftB.x), float(s.shiftB.y), float(s.shiftB.z), 0};
    const ops::ReduceStream streams[3] = {{p.src, 12}, {p.dst, 12}, {p.w, 4}};
    double ss = 0;
    ops::reduceOne(c, ws, alignKernel(p.w != nullptr, true), streams, p.n, p0, p1, prm,
                   [&](std::size_t, std::size_t count, const float* part) {
                       for (std::size_t i = 0; i < count; ++i) ss += part[solve::kHornResidualFloats * i + 1];
                   });
    r.rmsd = std::sqrt(std::max(ss, 0.0) / r.weight);
}

/// Whether every point and weight of a problem is finite.
bool finiteInputs(const One& p) {
    for (std::size_t i = 0; i < p.n; ++i) {
        if (!std::isfinite(p.src[i].x) || !std::isfinite(p.src[i].y) || !std::isfinite(p.src[i].z) ||
            !std::isfinite(p.dst[i].x) || !std::isfinite(p.dst[i].y) || !std::isfinite(p.dst[i].z))
            return false;
        if (p.w && !std::isfinite(p.w[i])) return false;
    }
    return true;
}

/// The largest |coordinate| of a problem's points.
float maxCoordinate(const One& p) {
    float mx = 0;
    for (std::size_t i = 0; i < p.n; ++i)
        mx = std::max({mx, std::fabs(p.src[i].x), std::fabs(p.src[i].y), std::fabs(p.src[i].z), std::fabs(p.dst[i].x),
                       std::fabs(p.dst[i].y), std::fabs(p.dst[i].z)});
    return mx;
}

/// A problem flagged kAlignNonFinite although all its inputs are finite: the points are so large
/// (up to FLT_MAX) that the device's float32 sums overflowed; or so small that they underflowed
/// (needsRescale). Solved again from copies of the points scaled by 2^-e (exact; the largest
/// coordinate in [0.5, 1)), then translation and rmsd
/// scaled back by 2^e and the eigenvalues by 2^2e (rotation and scale do not change), so the GPU
/// gives the answer the double CPU reference gives. ws.beginCall() first: the copies are new
/// host memory whose address may repeat.
AlignResult alignScaled(Context::Impl& c, ops::ReduceBuffers& ws, const One& p, const AlignOptions& options) {
    const float mx = maxCoordinate(p);
    const int e = mx > 0 ? std::ilogb(mx) + 1 : 0;
    std::vector<Vec3> a(p.n), b(p.n);
    for (std::size_t i = 0; i < p.n; ++i) {
        a[i] = {std::ldexp(p.src[i].x, -e), std::ldexp(p.src[i].y, -e), std::ldexp(p.src[i].z, -e)};
        b[i] = {std::ldexp(p.dst[i].x, -e), std::ldexp(p.dst[i].y, -e), std::ldexp(p.dst[i].z, -e)};
    }
    ws.beginCall();
    const One q{a.data(), b.data(), p.w, p.n};
    solve::HornSums s = sumsOne(c, ws, q);
    AlignResult r = solve::finishAlign(s, options.scale, !solve::threeDistinct(q.src, q.w, q.n), true);
    r.flags |= solve::kAlignCovariancePending;
    if (options.rmsdPass) residualOne(c, ws, q, s, r);
    const double k = std::ldexp(1.0, e);
    solve::finishCovariance(r, q.n);
    solve::scaleCovariance(r, k);
    r.translation = {r.translation.x * k, r.translation.y * k, r.translation.z * k};
    r.rmsd *= k;
    for (double& v : r.eigenvalues) v *= k * k;
    return r;
}

/// Whether a problem is solved again by alignScaled: float32 sums that overflowed (finite points
/// up to FLT_MAX), or products of coordinates so small (points below ~1e-12) that the sums lose
/// digits to float32's underflow: Horn's eigenvalues (sums of products of centred coordinates) of
/// at most 2^-80 per unit weight from points no larger than 2^-40. At 1e-21 the rotation was
/// 2.5e-5 rad off with no flag, from 1e-23 on the identity flagged degenerate.
bool needsRescale(const AlignResult& r, const One& p) {
    if (!p.n) return false;
    if (r.flags & kAlignNonFinite) return finiteInputs(p);
    if ((r.flags & (kAlignFewPoints | kAlignBadWeight)) || !(r.weight > 0)) return false;
    const double tiny = 0x1p-80 * r.weight;
    for (double e : r.eigenvalues)
        if (!(std::fabs(e) <= tiny)) return false;
    const float mx = maxCoordinate(p);
    return mx > 0 && mx < 0x1p-40f;
}

/// The double CPU reference for one problem (the weights as the device saw them).
AlignResult alignDouble(const One& p, const AlignOptions& options) {
    const std::span<const float> w = p.w ? std::span<const float>(p.w, p.n) : std::span<const float>{};
    return cpu::align<float>({p.src, p.n}, {p.dst, p.n}, w, options);
}

/// One problem: the sums about a shift near the centroid; where they cancelled more than
/// kMaxCancellation allows (a dominant weight far from the unweighted points' middle, or a shift
/// far from the weighted centroid), once more about the weighted centroid (rounded to float), and
/// where that is not enough either, in double on the host. The rmsd pass, overflow rescaling as
/// before.
AlignResult solveOne(Context::Impl& c, ops::ReduceBuffers& ws, const One& p, const AlignOptions& options) {
    solve::HornSums s = sumsOne(c, ws, p);
    if (std::isfinite(s.w) && s.w > 0 && solve::cancellation(s) > solve::kMaxCancellation) {
        const double W = s.w;
        const Vec3 ca{float(s.shiftA.x + s.sa[0] / W), float(s.shiftA.y + s.sa[1] / W),
                      float(s.shiftA.z + s.sa[2] / W)};
        const Vec3 cb{float(s.shiftB.x + s.sb[0] / W), float(s.shiftB.y + s.sb[1] / W),
                      float(s.shiftB.z + s.sb[2] / W)};
        if (std::isfinite(ca.x + ca.y + ca.z + cb.x + cb.y + cb.z)) s = sumsOne(c, ws, p, &ca, &cb);
        if (solve::cancellation(s) > solve::kMaxCancellation && finiteInputs(p)) return alignDouble(p, options);
    }
    AlignResult r = solve::finishAlign(s, options.scale, !solve::threeDistinct(p.src, p.w, p.n), true);
    r.flags |= solve::kAlignCovariancePending;
    if (options.rmsdPass) residualOne(c, ws, p, s, r);
    if (needsRescale(r, p)) r = alignScaled(c, ws, p, options);
    return r;
}

}  // namespace

AlignResult AlignWorkspace::align(std::span<const Vec3> src, std::span<const Vec3> dst, std::span<const float> weights,
                                  AlignOptions options) {
    detail::checkSize("align", "dst", dst.size(), src.size());
    if (!weights.empty()) detail::checkSize("align", "weights", weights.size(), src.size());
    auto& c = impl_->ctx();
    auto& ws = impl_->buffers;
    ws.beginCall();
    c.beginCall();
    const ops::WeightScale wsc = ops::scaleWeights(weights.empty() ? nullptr : weights.data(), src.size());
    One p{src.data(), dst.data(), wsc.data, src.size()};
    AlignResult r = solveOne(c, ws, p, options);
    ops::unscale(r, wsc.factor(0));
    solve::finishCovariance(r, p.n);
    return r;
}

void AlignWorkspace::alignGroups(std::span<const Vec3> src, std::span<const Vec3> dst,
                                 std::span<const std::uint32_t> offsets, std::span<AlignResult> out,
                                 std::span<const float> weights, AlignOptions options) {
    detail::checkSize("alignGroups", "dst", dst.size(), src.size());
    if (!weights.empty()) detail::checkSize("alignGroups", "weights", weights.size(), src.size());
    detail::checkOffsets("quatvk::alignGroups", offsets, src.size(), out.size());
    auto& c = impl_->ctx();
    auto& ws = impl_->buffers;
    ws.beginCall();
    c.beginCall();
    const std::size_t G = out.size();
    const ops::WeightScale wsc = ops::scaleWeights(weights.empty() ? nullptr : weights.data(), offsets);
    const float* w = wsc.data;
    auto oneOf = [&](std::size_t g) {
        std::size_t b = offsets[g];
        return One{src.data() + b, dst.data() + b, w ? w + b : nullptr, offsets[g + 1] - b};
    };
    const ops::ReduceStream streams[3] = {{src.data(), 12}, {dst.data(), 12}, {w, 4}};
    auto& fit = ws.fit;  // the fits in the kernel's frame, for the residual pass
    if (options.rmsdPass) fit.resize(G * kParamFloats);
    // Pass 1: the sums of every group; each chunk finished on the host as soon as it is back.
    // Groups whose float32 sums cancelled too much (kAlignImprecise: a dominant weight far from
    // the running means) are solved in double on the host instead, rmsd included.
    std::vector<std::size_t> big;
    std::vector<char> exact(G, 0), again(G, 0);  // again: solved again by alignScaled
    ops::reduceGroups(c, ws, alignKernel(w != nullptr, false, true), streams, offsets, big, {},
                      [&](std::size_t first, std::size_t count, const float* part) {
                          detail::parallelFor(count, 4096, [&](std::size_t i0, std::size_t i1) {
                              // Four groups at a time in vector lanes (distinct points counted on the device),
                              // each group's means relative to its first points.
                              const solve::GroupOrigins origins{src.data(), dst.data(), offsets.data() + first + i0};
                              solve::finishAlignGroups(part + i0 * solve::kHornGroupPartialFloats, i1 - i0,
                                                       options.scale, out.data() + first + i0, -1, &origins);
                              for (std::size_t i = i0; i < i1; ++i) {
                                  const std::size_t g = first + i;
                                  if (!(out[g].flags & solve::kAlignImprecise)) {
                                      out[g].flags |= solve::kAlignCovariancePending;
                                      continue;
                                  }
                                  out[g] = alignDouble(oneOf(g), options);
                                  exact[g] = 1;
                              }
                              if (!options.rmsdPass) {
                                  // Without a residual pass the results are final here: the
                                  // covariances now, while the results are in cache (they do not
                                  // depend on the weights' scale); rescaled problems after the pass.
                                  for (std::size_t i = i0; i < i1; ++i) {
                                      const std::size_t g = first + i;
                                      if (!exact[g] && needsRescale(out[g], oneOf(g))) again[g] = 1;
                                      else solve::finishCovariance(out[g], offsets[g + 1] - offsets[g]);
                                  }
                                  return;
                              }
                              for (std::size_t i = i0; i < i1; ++i) {
                                  const std::size_t g = first + i;
                                  One p = oneOf(g);
                                  float* f = &fit[g * kParamFloats];
                                  if (p.n && wantsResidual(out[g]) && !exact[g]) {
                                      // The residual pass shifts by the group's first point.
                                      fitParams(out[g], {p.src[0].x, p.src[0].y, p.src[0].z},
                                                {p.dst[0].x, p.dst[0].y, p.dst[0].z}, f);
                                  } else {
                                      std::fill(f, f + kParamFloats, 0.0f);
                                  }
                              }
                          });
                      });
    // Groups too large for one chunk: reduced as single problems (their own shift and chunks, the
    // residual pass included; the grouped residual pass leaves them alone).
    for (std::size_t g : big) {
        out[g] = solveOne(c, ws, oneOf(g), options);
        exact[g] = 1;
        if (options.rmsdPass) std::fill(&fit[g * kParamFloats], &fit[g * kParamFloats] + kParamFloats, 0.0f);
    }
    auto unscaleAll = [&] {
        for (std::size_t g = 0; g < G; ++g)
            if (!exact[g] && needsRescale(out[g], oneOf(g))) out[g] = alignScaled(c, ws, oneOf(g), options);
        if (!wsc.exp.empty())
            for (std::size_t g = 0; g < G; ++g) ops::unscale(out[g], wsc.factor(g));
        detail::parallelFor(G, kParallelFinishMin, [&](std::size_t b, std::size_t e) {
            for (std::size_t g = b; g < e; ++g) solve::finishCovariance(out[g], offsets[g + 1] - offsets[g]);
        });
    };
    if (!options.rmsdPass) {  // the covariances are done, but for the big groups and those solved again
        for (std::size_t g : big) solve::finishCovariance(out[g], offsets[g + 1] - offsets[g]);
        for (std::size_t g = 0; g < G; ++g)
            if (again[g]) out[g] = alignScaled(c, ws, oneOf(g), options);
        if (!wsc.exp.empty())
            for (std::size_t g = 0; g < G; ++g) ops::unscale(out[g], wsc.factor(g));
        return;
    }
    // Pass 2: the residuals of every fit.
    std::vector<std::size_t> big2;  // the same groups as `big`
    ops::reduceGroups(c, ws, alignKernel(w != nullptr, true), streams, offsets, big2, fit,
                      [&](std::size_t first, std::size_t count, const float* part) {
                          for (std::size_t i = 0; i < count; ++i) {
                              const std::size_t g = first + i;
                              if (offsets[g + 1] > offsets[g] && wantsResidual(out[g]) && !exact[g])
                                  out[g].rmsd = std::sqrt(
                                      std::max(double(part[solve::kHornResidualFloats * i + 1]), 0.0) / out[g].weight);
                          }
                      });
    unscaleAll();
}

AlignResult align(Context& ctx, std::span<const Vec3> src, std::span<const Vec3> dst, std::span<const float> weights,
                  AlignOptions options) {
    AlignWorkspace ws(ctx);
    return ws.align(src, dst, weights, options);
}

void alignGroups(Context& ctx, std::span<const Vec3> src, std::span<const Vec3> dst,
                 std::span<const std::uint32_t> offsets, std::span<AlignResult> out, std::span<const float> weights,
                 AlignOptions options) {
    AlignWorkspace ws(ctx);
    ws.alignGroups(src, dst, offsets, out, weights, options);
}

}  // namespace quatvk::gpu
