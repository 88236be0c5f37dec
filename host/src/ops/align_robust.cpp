// GPU robust alignment (quatvk/align_robust.hpp): the plain grouped fit, then IRLS iterations of
// one dispatch each over all problems (shaders/align_irls.comp: residuals, new weights and the
// weighted sums in one read), each group's 4x4 finished on the host in double; the per-point
// outputs and the problems the float32 sums cannot hold from the double reference on the host.
#include <algorithm>
#include <cmath>
#include <vector>

#include "common/checks.hpp"
#include "common/impl_access.hpp"
#include "common/parallel.hpp"
#include "cpu/align_robust.hpp"
#include "cpu/detail.hpp"
#include "ops/reduce.hpp"
#include "solve/finish.hpp"
#include "solve/robust.hpp"

namespace quatvk::gpu {
namespace {

constexpr std::uint32_t kFitFloats = 12;            // rows of s R with T in the fourth column
constexpr std::uint32_t kIrlsParamFloats = 28;      // current fit, previous fit, (c, has previous, 0, 0)
constexpr std::uint32_t kIrlsMaxGroupItems = 4096;  // as the plain grouped path
constexpr std::size_t kDeltaSlot = 11;              // the partial's vec4 2 .w: the largest weight change

ops::ReduceKernel irlsKernel(bool weighted, RobustLoss loss) {
    ops::ReduceKernel k;
    k.shader = vk::ShaderId::align_irls;
    k.streams = 3;
    k.partialFloats = solve::kHornGroupPartialFloats;
    k.weighted = weighted;
    k.pass = std::uint32_t(loss);
    k.paramFloats = kIrlsParamFloats;
    k.texelOnly = true;
    k.maxGroupItems = kIrlsMaxGroupItems;
    return k;
}

/// The pose of a fit, all an iteration reads of it (an AlignResult is large: copying whole ones
/// per group and iteration cost more than the device's work).
struct Pose {
    Quatd q;
    Mat3d matrix;
    Vec3d translation;
    double scale;
    static Pose of(const AlignResult& r) { return {r.q, r.matrix, r.translation, r.scale}; }
};

/// The fit in the kernel's frame: d_b - (M d_a + T) = b - (s R a + t), d = p - (the group's first point).
void fitParams(const Pose& r, const Vec3& a0, const Vec3& b0, float* out) {
    const Vec3d ra = cpu::detail::rotateUnit(r.q, {a0.x, a0.y, a0.z});
    const double T[3] = {r.translation.x + r.scale * ra.x - b0.x, r.translation.y + r.scale * ra.y - b0.y,
                         r.translation.z + r.scale * ra.z - b0.z};
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) out[4 * i + j] = float(r.scale * r.matrix(i, j));
        out[4 * i + 3] = float(T[i]);
    }
}

enum class Mode : std::uint8_t { fail, host, device, done };

}  // namespace

void alignGroupsRobust(Context& ctx, std::span<const Vec3> src, std::span<const Vec3> dst,
                       std::span<const std::uint32_t> offsets, std::span<AlignResult> out,
                       std::span<const float> weights, AlignOptions options, RobustOptions robust,
                       std::span<double> weightsOut, std::span<std::uint8_t> inliersOut) {
    const char* op = "alignGroupsRobust";
    solve::checkRobust(op, robust, out.size());
    if (!weightsOut.empty()) detail::checkSize(op, "weightsOut", weightsOut.size(), src.size());
    if (!inliersOut.empty()) detail::checkSize(op, "inliersOut", inliersOut.size(), src.size());
    AlignWorkspace ws(ctx);
    ws.alignGroups(src, dst, offsets, out, weights, options);  // the plain fits (checks the input)
    const std::size_t G = out.size();
    const float* w = weights.empty() ? nullptr : weights.data();
    double* wo = weightsOut.empty() ? nullptr : weightsOut.data();
    std::uint8_t* io = inliersOut.empty() ? nullptr : inliersOut.data();
    if (robust.loss == RobustLoss::none) {
        for (std::size_t i = 0; i < src.size(); ++i) {
            if (wo) wo[i] = w ? double(w[i]) : 1.0;
            if (io) io[i] = 1;
        }
        return;
    }
    const std::vector<AlignResult> plain(out.begin(), out.end());
    // Which problems go where: too few points or a failed plain fit fail; what the float32 sums
    // cannot hold as the plain path does goes to the double reference on the host.
    const ops::WeightScale wsc = ops::scaleWeights(w, offsets);
    std::vector<Mode> mode(G, Mode::device);
    std::vector<double> thr(G, 0.0), scratch;
    for (std::size_t g = 0; g < G; ++g) {
        const std::size_t b = offsets[g], n = offsets[g + 1] - b;
        if (n < 3 || (plain[g].flags & (kAlignNonFinite | kAlignBadWeight))) {
            mode[g] = Mode::fail;
            continue;
        }
        float mx = 0;
        for (std::size_t i = b; i < b + n; ++i)
            mx = std::max({mx, std::fabs(src[i].x), std::fabs(src[i].y), std::fabs(src[i].z), std::fabs(dst[i].x),
                           std::fabs(dst[i].y), std::fabs(dst[i].z)});
        const bool scaled = !wsc.exp.empty() && wsc.exp[g] != 0;
        if (n > kIrlsMaxGroupItems || scaled || !(mx < 0x1p40f) || mx < 0x1p-40f) {
            mode[g] = Mode::host;
            continue;
        }
        thr[g] = solve::robustThreshold(robust, solve::robustStart(robust, g, plain[g]), src.data() + b, dst.data() + b,
                                        n, scratch);
    }
    // IRLS on the device: fit[g] the current pose, prm the kernel's parameters; a group's last
    // refit of a phase goes to out[g] whole.
    std::vector<Pose> fit(G);
    for (std::size_t g = 0; g < G; ++g) fit[g] = Pose::of(solve::robustStart(robust, g, plain[g]));
    std::vector<float> prm(G * kIrlsParamFloats, 0.0f);
    auto& wi = detail::implOf(ws);
    auto& c = wi.ctx();
    const ops::ReduceStream streams[3] = {{src.data(), 12}, {dst.data(), 12}, {w, 4}};
    // The groups read by an iteration once some have converged: their points gathered in order.
    struct ReadSet {
        std::vector<std::size_t> ids;  ///< the groups, ascending (empty: all groups, the caller's arrays)
        std::vector<Vec3> a, b;
        std::vector<float> w, prm;
        std::vector<std::uint32_t> off;
    };
    std::vector<AlignResult> scratchNext;  // one chunk's refits (reused: AlignResult is large)
    auto phase = [&](RobustLoss loss) {
        std::vector<char> active(G, 0), havePrev(G, 0);
        ReadSet set;
        auto gatherSet = [&](const std::vector<char>& act, std::size_t count) {
            set.ids.clear(), set.a.clear(), set.b.clear(), set.w.clear(), set.off.assign(1, 0);
            set.ids.reserve(count);
            for (std::size_t g = 0; g < G; ++g) {
                if (!act[g]) continue;
                const std::size_t b = offsets[g], e = offsets[g + 1];
                set.ids.push_back(g);
                set.a.insert(set.a.end(), src.begin() + b, src.begin() + e);
                set.b.insert(set.b.end(), dst.begin() + b, dst.begin() + e);
                if (w) set.w.insert(set.w.end(), w + b, w + e);
                set.off.push_back(std::uint32_t(set.a.size()));
            }
            set.prm.assign(set.ids.size() * kIrlsParamFloats, 0.0f);
        };

        std::size_t left = 0;
        for (std::size_t g = 0; g < G; ++g) {
            const std::size_t b = offsets[g];
            float* p = &prm[g * kIrlsParamFloats];
            std::fill(p, p + kIrlsParamFloats, 0.0f);
            if (mode[g] != Mode::device) continue;
            active[g] = 1, ++left;
            fitParams(fit[g], src[b], dst[b], p);
            p[24] = float(thr[g]);
        }
        for (int it = 0; it < robust.maxIterations && left; ++it) {
            if (!robust.threshold) {  // the threshold re-estimated from the current fit's residuals
                detail::parallelFor(G, 256, [&](std::size_t g0, std::size_t g1) {
                    std::vector<double> sc;
                    for (std::size_t g = g0; g < g1; ++g) {
                        if (!active[g]) continue;
                        const std::size_t b = offsets[g];
                        thr[g] = solve::robustThreshold(robust, fit[g], src.data() + b, dst.data() + b,
                                                        offsets[g + 1] - b, sc);
                        prm[g * kIrlsParamFloats + 24] = float(thr[g]);
                    }
                });
            }
            // Converged groups are not read again: once a quarter of the groups read last time
            // have converged, the active ones are gathered into arrays of their own (the set read).
            if (left * 4 <= (set.ids.empty() ? G : set.ids.size()) * 3) gatherSet(active, left);
            const bool gathered = !set.ids.empty();
            if (gathered)
                for (std::size_t k = 0; k < set.ids.size(); ++k)
                    std::copy_n(&prm[set.ids[k] * kIrlsParamFloats], kIrlsParamFloats, &set.prm[k * kIrlsParamFloats]);
            const ops::ReduceStream setStreams[3] = {
                {set.a.data(), 12}, {set.b.data(), 12}, {w ? set.w.data() : nullptr, 4}};
            std::vector<std::size_t> big;
            ops::reduceGroups(c, wi.buffers, irlsKernel(w != nullptr, loss),
                              std::span<const ops::ReduceStream>(gathered ? setStreams : streams, 3),
                              gathered ? std::span<const std::uint32_t>(set.off) : offsets, big,
                              gathered ? std::span<const float>(set.prm) : std::span<const float>(prm),
                              [&](std::size_t first, std::size_t count, const float* part) {
                                  const solve::GroupOrigins origins =
                                      gathered ? solve::GroupOrigins{set.a.data(), set.b.data(), set.off.data() + first}
                                               : solve::GroupOrigins{src.data(), dst.data(), offsets.data() + first};
                                  if (scratchNext.size() < count) scratchNext.resize(count);
                                  // The 4x4 finish on the host's cores (each group on its own: the same bits).
                                  detail::parallelFor(count, 4096, [&](std::size_t i0, std::size_t i1) {
                                      const solve::GroupOrigins o{origins.a, origins.b, origins.offsets + i0};
                                      solve::finishAlignGroups(part + i0 * solve::kHornGroupPartialFloats, i1 - i0,
                                                               options.scale, scratchNext.data() + i0, -1, &o);
                                  });
                                  for (std::size_t i = 0; i < count; ++i) {
                                      const std::size_t g = gathered ? set.ids[first + i] : first + i;
                                      if (!active[g]) continue;
                                      AlignResult& r = scratchNext[i];
                                      if (r.flags & solve::kAlignImprecise) {
                                          mode[g] = Mode::host, active[g] = 0, --left;
                                          continue;
                                      }
                                      if (r.flags & (kAlignBadWeight | kAlignNonFinite)) {  // every point rejected
                                          mode[g] = Mode::fail, active[g] = 0, --left;
                                          continue;
                                      }
                                      r.flags |= solve::kAlignCovariancePending;
                                      const double delta = part[i * solve::kHornGroupPartialFloats + kDeltaSlot];
                                      const double angle = solve::quatAngle(r.q, fit[g].q);
                                      const bool conv = havePrev[g] && delta <= solve::kRobustWeightTolGpu &&
                                                        angle <= solve::kRobustRotationTolGpu;
                                      float* p = &prm[g * kIrlsParamFloats];
                                      std::copy(p, p + kFitFloats, p + kFitFloats);  // the previous fit
                                      fit[g] = Pose::of(r);
                                      if (conv || it + 1 == robust.maxIterations) out[g] = r;  // the phase's last refit
                                      const std::size_t b = offsets[g];
                                      fitParams(fit[g], src[b], dst[b], p);
                                      p[25] = 1.0f;
                                      havePrev[g] = 1;
                                      if (conv) active[g] = 0, --left;
                                  }
                              });
            // `big` stays empty: groups above kIrlsMaxGroupItems went to the host.
            for (std::size_t g = 0; g < G; ++g)
                if (!active[g]) std::fill(&prm[g * kIrlsParamFloats], &prm[g * kIrlsParamFloats] + 24, 0.0f);
        }
    };
    if (robust.loss == RobustLoss::tls && robust.start.empty()) phase(RobustLoss::huber);
    phase(robust.loss);
    // The outputs, on the host's cores.
    detail::parallelFor(G, 256, [&](std::size_t g0, std::size_t g1) {
        for (std::size_t g = g0; g < g1; ++g) {
            const std::size_t b = offsets[g], n = offsets[g + 1] - b;
            const Vec3* a = src.data() + b;
            const Vec3* d = dst.data() + b;
            const float* w0 = w ? w + b : nullptr;
            double* wog = wo ? wo + b : nullptr;
            std::uint8_t* iog = io ? io + b : nullptr;
            if (mode[g] == Mode::host) {
                cpu::detail::robustRange<float>(a, d, w0, n, options, robust, plain[g],
                                                solve::robustStart(robust, g, plain[g]), robust.start.empty(), out[g],
                                                wog, iog);
                continue;
            }
            if (mode[g] == Mode::device && !robust.threshold) {
                std::vector<double> sc;
                thr[g] = solve::robustThreshold(robust, fit[g], a, d, n, sc);
            }
            if (mode[g] == Mode::fail || !solve::robustFinish(out[g], a, d, w0, n, robust.loss, thr[g], wog, iog))
                solve::robustFail(out[g], plain[g], wog, iog, n);
        }
    });
}

AlignResult alignRobust(Context& ctx, std::span<const Vec3> src, std::span<const Vec3> dst,
                        std::span<const float> weights, AlignOptions options, RobustOptions robust,
                        std::span<double> weightsOut, std::span<std::uint8_t> inliersOut) {
    detail::checkSize("alignRobust", "dst", dst.size(), src.size());
    const std::uint32_t offsets[2] = {0, std::uint32_t(src.size())};
    AlignResult r;
    if (robust.loss == RobustLoss::none) {
        solve::checkRobust("alignRobust", robust, 1);
        if (!weightsOut.empty()) detail::checkSize("alignRobust", "weightsOut", weightsOut.size(), src.size());
        if (!inliersOut.empty()) detail::checkSize("alignRobust", "inliersOut", inliersOut.size(), src.size());
        r = align(ctx, src, dst, weights, options);  // the plain one-problem call, bit for bit
        for (std::size_t i = 0; i < src.size(); ++i) {
            if (!weightsOut.empty()) weightsOut[i] = weights.empty() ? 1.0 : double(weights[i]);
            if (!inliersOut.empty()) inliersOut[i] = 1;
        }
        return r;
    }
    alignGroupsRobust(ctx, src, dst, offsets, {&r, 1}, weights, options, robust, weightsOut, inliersOut);
    return r;
}

}  // namespace quatvk::gpu
