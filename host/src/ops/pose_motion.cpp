// GPU screw motion and rigid mean (quatvk/pose_motion.hpp). poseSclerp / posePow: shaders/pose_sclerp.comp
// (ShaderId pose_sclerp) through ops::runElementwise (storage buffers, one item per invocation,
// broadcast inputs as one element); items with |t| > kSclerpDeviceMaxT in double on the host. The
// rigid mean: the rotation by gpu::mean / meanGroups (the device's reduction), the translation on
// the host in double (cpu/pose_mean.hpp).
#include <cmath>
#include <cstdint>
#include <vector>

#include "common/checks.hpp"
#include "common/impl_access.hpp"
#include "cpu/pose_mean.hpp"
#include "ops/elementwise.hpp"
#include "quatvk/pose_motion.hpp"
#include "vk/vk.hpp"

namespace quatvk::gpu {

namespace {

void sclerpRun(Context& ctx, const char* op, std::span<const Pose> a, std::span<const Pose> b, std::span<const float> t,
               std::span<Pose> out) {
    const std::size_t n = out.size();
    detail::checkBroadcast(op, "a", a.size(), n, "size of out");
    detail::checkBroadcast(op, "b", b.size(), n, "size of out");
    detail::checkBroadcast(op, "t", t.size(), n, "size of out");
    detail::checkSlerpTimes<float>(op, t);
    if (n == 0) {
        detail::implOf(ctx).beginCall();
        return;
    }
    auto far = [](float x) { return std::fabs(double(x)) > kSclerpDeviceMaxT; };
    if (t.size() == 1 && far(t[0])) {  // every item on the host
        detail::implOf(ctx).beginCall();
        return cpu::poseSclerp<float>(a, b, t, out);
    }
    // The items of large |t| in double, computed before the kernel runs (out may alias a or b).
    std::vector<std::size_t> hostItems;
    std::vector<Pose> hostResults;
    if (t.size() == n)
        for (std::size_t i = 0; i < n; ++i)
            if (far(t[i])) {
                hostItems.push_back(i);
                Pose r;
                cpu::poseSclerp<float>(a.size() == 1 ? a : a.subspan(i, 1), b.size() == 1 ? b : b.subspan(i, 1),
                                       t.subspan(i, 1), std::span(&r, 1));
                hostResults.push_back(r);
            }
    ops::ElementwiseCall call{vk::ShaderId::pose_sclerp, {}, {}, n, {}};
    call.streams = {{a.data(), nullptr, a.size(), sizeof(Pose)},
                    {b.data(), nullptr, b.size(), sizeof(Pose)},
                    {t.data(), nullptr, t.size(), sizeof(float)},
                    {nullptr, out.data(), n, sizeof(Pose)}};
    ops::runElementwise(detail::implOf(ctx), call);
    for (std::size_t k = 0; k < hostItems.size(); ++k) out[hostItems[k]] = hostResults[k];
}

std::vector<Quat> quats(std::span<const Pose> p) {
    std::vector<Quat> q(p.size());
    for (std::size_t i = 0; i < p.size(); ++i) q[i] = p[i].q;
    return q;
}

}  // namespace

void poseSclerp(Context& ctx, std::span<const Pose> a, std::span<const Pose> b, std::span<const float> t,
                std::span<Pose> out) {
    sclerpRun(ctx, "poseSclerp", a, b, t, out);
}

void posePow(Context& ctx, std::span<const Pose> pose, std::span<const float> t, std::span<Pose> out) {
    const Pose id = Pose::identity();
    detail::checkBroadcast("posePow", "pose", pose.size(), out.size(), "size of out");
    sclerpRun(ctx, "posePow", std::span(&id, 1), pose, t, out);
}

PoseMeanResult poseMean(Context& ctx, std::span<const Pose> pose, std::span<const float> weights) {
    if (!weights.empty())
        detail::checkSize("poseMean", "weights", weights.size(), pose.size(), "one per pose, or none");
    const std::vector<Quat> q = quats(pose);
    const MeanResult m = mean(ctx, q, weights);
    return cpu::detail::finishPoseMean<float>(m, pose.data(), weights.empty() ? nullptr : weights.data(), pose.size());
}

void poseMeanGroups(Context& ctx, std::span<const Pose> pose, std::span<const std::uint32_t> offsets,
                    std::span<PoseMeanResult> out, std::span<const float> weights) {
    const char* op = "poseMeanGroups";
    if (!weights.empty()) detail::checkSize(op, "weights", weights.size(), pose.size(), "one per pose, or none");
    detail::checkOffsets(op, offsets, pose.size(), out.size());
    const std::vector<Quat> q = quats(pose);
    std::vector<MeanResult> m(out.size());
    meanGroups(ctx, q, offsets, m, weights);
    for (std::size_t g = 0; g < out.size(); ++g) {
        const std::size_t b = offsets[g];
        out[g] = cpu::detail::finishPoseMean<float>(m[g], pose.data() + b,
                                                    weights.empty() ? nullptr : weights.data() + b, offsets[g + 1] - b);
    }
}

}  // namespace quatvk::gpu
