// GPU reduction of rotations by symmetry (quatvk/symmetry.hpp; shaders/reduce_rotations.comp: one
// invocation per rotation p, looping over every pair of left x right). left and right are
// normalised here in double and rounded to float32 once per call; every chunk's dispatch reads
// them whole (one binding each), p in chunks, results read back into the caller's arrays.
#include <algorithm>
#include <cstdint>
#include <vector>

#include "common/impl_access.hpp"
#include "common/symmetry_checks.hpp"
#include "cpu/detail.hpp"
#include "quatvk/symmetry.hpp"
#include "vk/vk.hpp"

namespace quatvk::gpu {
namespace {

constexpr std::uint32_t kWorkgroup = 64;

struct ReducePush {
    std::uint32_t n, nl, nr;
    float tol;
};
static_assert(sizeof(ReducePush) == 16);

std::vector<Quat> unitCopy(std::span<const Quat> q) {
    std::vector<Quat> u(q.size());
    for (std::size_t i = 0; i < q.size(); ++i)
        u[i] = cpu::detail::store<float>(cpu::detail::normalized(cpu::detail::load(q[i])));
    return u;
}

}  // namespace

void reduceRotations(Context& ctx, std::span<const Quat> p, std::span<const Quat> left, std::span<const Quat> right,
                     std::span<Quat> out, std::span<std::uint32_t> leftIndex, std::span<std::uint32_t> rightIndex) {
    const char* op = "reduceRotations";
    detail::checkReduce<float>(op, p, left, right, out.size(), leftIndex.size(), rightIndex.size());
    Context::Impl& m = detail::implOf(ctx);
    m.beginCall();
    const std::size_t n = p.size();
    if (n == 0) return;
    vk::PlanLimits L = vk::limits(m, vk::Binding::storage);
    L.offsetAlignment = std::max<std::uint64_t>(L.offsetAlignment, 16);
    for (const auto& [arg, size] : {std::pair{"left", left.size()}, std::pair{"right", right.size()}})
        if (size * 16 > L.maxBindingBytes)
            detail::failArgument(op, std::string("`") + arg + "` has " + std::to_string(size) +
                                         " quaternions, more than one storage binding of this device holds (" +
                                         std::to_string(L.maxBindingBytes / 16) + ")");
    const std::vector<Quat> lu = unitCopy(left), ru = unitCopy(right);
    const std::uint64_t fixed = (lu.size() + ru.size()) * 16 + 2 * L.offsetAlignment;
    L.maxBatchBytes = L.maxBatchBytes > 2 * fixed ? L.maxBatchBytes - fixed : L.maxBatchBytes / 2;

    vk::Kernel& k = m.kernel(vk::ShaderId::reduce_rotations, kWorkgroup);
    const std::uint32_t perItem[4] = {16, 16, 4, 4};  // p, out, left index, right index
    vk::Slots slots(m);
    slots.beginCall();
    vk::BatchRing ring(m);
    L = ring.plan(L);
    for (const vk::BatchPlan& bp : vk::planChunks(n, perItem, kWorkgroup, L)) {
        vk::Batch& batch = ring.next(&slots);
        vk::Io& io = batch.io();
        const vk::Buffer& bl = io.in(lu.data(), lu.size() * 16, false, true);
        const vk::Buffer& br = io.in(ru.data(), ru.size() * 16, false, true);
        const vk::Io::Input bpq = io.caller(p.data() + bp.first, bp.count * 16, false, L.offsetAlignment);
        const vk::Buffer& bo = io.out(bp.count * 16, out.data() + bp.first);
        const vk::Buffer& bli =
            leftIndex.empty() ? io.scratch(bp.count * 4) : io.out(bp.count * 4, leftIndex.data() + bp.first);
        const vk::Buffer& bri =
            rightIndex.empty() ? io.scratch(bp.count * 4) : io.out(bp.count * 4, rightIndex.data() + bp.first);
        for (const vk::Chunk& c : bp.chunks) {
            const std::size_t local = c.first - bp.first;
            const vk::Range r[6] = {{bpq.buffer, bpq.offset + local * 16, c.count * 16},
                                    {&bl, 0, lu.size() * 16},
                                    {&br, 0, ru.size() * 16},
                                    {&bo, local * 16, c.count * 16},
                                    {&bli, local * 4, c.count * 4},
                                    {&bri, local * 4, c.count * 4}};
            const ReducePush pc{std::uint32_t(c.count), std::uint32_t(lu.size()), std::uint32_t(ru.size()),
                                float(kReduceTieTol)};
            batch.dispatch(k, r, &pc, sizeof pc, std::uint32_t((c.count + kWorkgroup - 1) / kWorkgroup));
        }
        ring.submit();
    }
    ring.drain();
}

}  // namespace quatvk::gpu
