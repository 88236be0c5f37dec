// GPU RANSAC alignment (quatvk/ransac.hpp): every hypothesis of every problem scored by
// shaders/align_ransac.comp (a workgroup per problem and up to 256 hypotheses keeps its best),
// all in one dispatch where the device's limits allow (else chunks cut between problems); a
// problem's blocks merged on the host (more inliers, then a lower MSAC cost, then the lower
// index), then the shared refinement (solve/ransac.hpp) with gpu::alignGroups, all problems in
// each fit.
#include <algorithm>
#include <cstring>
#include <vector>

#include "common/impl_access.hpp"
#include "quatvk/ransac.hpp"
#include "solve/ransac.hpp"
#include "vk/vk.hpp"

namespace quatvk {
namespace {

constexpr std::uint32_t kWorkgroup = 32;        // shaders/align_ransac.comp's WG
constexpr std::uint32_t kMaxPerInvocation = 8;  // its KMAX

struct RansacPush {
    std::uint32_t points, H, seedLo, seedHi;
    float thr2, collinear;
    std::uint32_t blocks, pad;
};
static_assert(sizeof(RansacPush) == 32);

/// The problems with at least 3 points, as the shader reads them.
struct Problem {
    std::uint32_t first, n, index, pad;
};

}  // namespace

std::vector<std::int64_t> solve::ransacBestGpu(Context& ctx, std::span<const Vec3> src, std::span<const Vec3> dst,
                                               std::span<const std::uint32_t> offsets, const RansacOptions& options) {
    const char* op = "alignRansac";
    Context::Impl& m = detail::implOf(ctx);
    m.beginCall();
    const std::size_t G = offsets.size() - 1;
    const std::uint32_t H = options.hypotheses;
    // K hypotheses per invocation (8 from 256 hypotheses on, fewer below), B workgroups per problem.
    const std::uint32_t K = std::min(kMaxPerInvocation, (H + kWorkgroup - 1) / kWorkgroup);
    const std::uint32_t B = (H + kWorkgroup * K - 1) / (kWorkgroup * K);
    const vk::PlanLimits L = vk::limits(m, vk::Binding::texelOnly);
    const std::uint64_t align = std::max<std::uint64_t>(1, L.offsetAlignment);
    std::vector<Problem> todo;
    for (std::size_t g = 0; g < G; ++g) {
        const std::uint32_t n = offsets[g + 1] - offsets[g];
        if (n < 3) continue;
        if (std::uint64_t(n) * 12 + 16 > L.maxBindingBytes)
            detail::failArgument(op, "group " + std::to_string(g) + " has " + std::to_string(n) +
                                         " points, more than one texel binding of this device holds (" +
                                         std::to_string((L.maxBindingBytes - 16) / 12) + ")");
        todo.push_back({offsets[g], n, std::uint32_t(g), 0});
    }
    std::vector<std::int64_t> best(G, -1);
    const float thr2 = float(options.threshold * options.threshold);
    vk::Kernel& k = m.kernel(vk::ShaderId::align_ransac, kWorkgroup, {std::int32_t(K)});
    vk::Slots slots(m);
    slots.beginCall();
    for (std::size_t p0 = 0; p0 < todo.size();) {
        // As many problems as one view of points, one batch and one dispatch hold.
        std::size_t p1 = p0;
        std::uint64_t points = 0;
        while (p1 < todo.size()) {
            const std::uint64_t pts = std::uint64_t(todo[p1].first) + todo[p1].n - todo[p0].first;
            const std::uint64_t np = p1 - p0 + 1;
            const std::uint64_t bytes = 24 * pts + 32 + 16 * np + 16 * np * B + 4 * align;
            if (p1 > p0 && (pts * 12 + 16 > L.maxBindingBytes || np * B > L.maxGroupsX ||
                            16 * np * B > L.maxBindingBytes || bytes > L.maxBatchBytes))
                break;
            points = pts;
            ++p1;
        }
        const std::size_t np = p1 - p0;
        const std::uint32_t base = todo[p0].first;
        std::vector<Problem> chunk(todo.begin() + std::ptrdiff_t(p0), todo.begin() + std::ptrdiff_t(p1));
        for (Problem& p : chunk) p.first -= base;
        vk::Batch batch(m, &slots);
        vk::Io& io = batch.io();
        const std::uint64_t viewBytes = (points * 12 + 15) / 16 * 16;
        const vk::Io::Input is = io.caller(src.data() + base, points * 12, true, align);
        const vk::Io::Input id = io.caller(dst.data() + base, points * 12, true, align);
        const VkBufferView views[2] = {batch.texelView(*is.buffer, is.offset, viewBytes),
                                       batch.texelView(*id.buffer, id.offset, viewBytes)};
        const vk::Buffer& bp = io.in(chunk.data(), np * sizeof(Problem), false);
        const vk::Buffer& bo = io.out(np * B * 16);
        const vk::Range r[2] = {{&bp, 0, np * sizeof(Problem)}, {&bo, 0, np * B * 16}};
        const RansacPush pc{std::uint32_t(points),
                            H,
                            std::uint32_t(options.seed),
                            std::uint32_t(options.seed >> 32),
                            thr2,
                            float(kRansacCollinear),
                            B,
                            0};
        batch.dispatch(k, r, &pc, sizeof pc, std::uint32_t(np * B), views);
        batch.finish();
        const std::uint32_t* picks = static_cast<const std::uint32_t*>(io.result(bo));
        for (std::size_t i = 0; i < np; ++i) {
            solve::Score s;  // the blocks in order: each holds the best of its (ascending) hypotheses
            for (std::uint32_t j = 0; j < B; ++j) {
                const std::uint32_t* sc = &picks[4 * (i * B + j)];
                float cost;
                std::memcpy(&cost, &sc[1], 4);
                if (sc[2] != 0xffffffffu) s.offer(sc[0], double(cost), sc[2]);
            }
            if (s.count >= 3) best[chunk[i].index] = s.index;
        }
        p0 = p1;
    }
    return best;
}

namespace gpu {

void alignRansac(Context& ctx, std::span<const Vec3> src, std::span<const Vec3> dst,
                 std::span<const std::uint32_t> offsets, std::span<AlignResult> out, std::span<std::uint8_t> inliers,
                 const RansacOptions& options) {
    solve::checkRansac<float>("alignRansac", src, dst, offsets, out.size(), inliers.size(), options);
    const std::vector<std::int64_t> best = solve::ransacBestGpu(ctx, src, dst, offsets, options);
    solve::ransacRefine<float>(src, dst, offsets, best, options, out, inliers,
                               [&](std::span<const Vec3> a, std::span<const Vec3> d, std::span<const std::uint32_t> off,
                                   std::span<AlignResult> res) { gpu::alignGroups(ctx, a, d, off, res); });
}

}  // namespace gpu

}  // namespace quatvk
