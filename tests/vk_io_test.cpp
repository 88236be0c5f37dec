// The data path of the Vulkan layer (vk::Io, vk::Slots) and the workspaces built on it: a
// workspace holds the Context::Impl, so moving its Context keeps it working; a slot that holds
// the caller's bytes from earlier in the same call is reused with no copy, and a new call copies.
#include <catch2/catch.hpp>

#include <cstring>
#include <utility>
#include <vector>

#include "ops/slerp_internal.hpp"
#include "quatvk/align.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/slerp.hpp"
#include "support.hpp"
#include "vk/vk.hpp"

using namespace quatvk;

namespace {

bool sameBits(std::span<const Quat> a, std::span<const Quat> b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size_bytes()) == 0;
}

}  // namespace

TEST_CASE("vk io: workspaces keep working after their Context is moved (constructed and assigned)", "[gpu][io]") {
    const std::size_t n = 3000;
    auto a = quatvk_test::randomQuats(n, 41), b = quatvk_test::randomQuats(n, 42);
    std::vector<float> t(n);
    for (std::size_t i = 0; i < n; ++i) t[i] = float(i % 97) / 96.0f;
    std::vector<Vec3> src(n), dst(n);
    for (std::size_t i = 0; i < n; ++i) {
        src[i] = {float(i % 13), float(i % 7) - 3.0f, float(i % 5)};
        dst[i] = {src[i].y + 1.0f, -src[i].x, src[i].z + 2.0f};  // a rotation about z plus a shift
    }

    Context assigned =
        quatvk_test::makeContext({});  // declared first: it ends up holding the workspaces' Impl and outlives them
    Context first = quatvk_test::makeContext({});
    gpu::SlerpWorkspace sws(first);
    gpu::AlignWorkspace aws(first);
    std::vector<Quat> before(n), after(n), ref(n);
    sws.slerp(a, b, t, before);
    const AlignResult alignBefore = aws.align(src, dst);
    const MeanResult meanBefore = aws.mean(a);
    REQUIRE(sws.bytes() > 0);

    Context moved(std::move(first));  // first is empty now; the workspaces' Context::Impl lives on in `moved`
    sws.slerp(a, b, t, after);
    CHECK(sameBits(after, before));
    gpu::slerp(moved, a, b, t, ref);
    CHECK(sameBits(after, ref));
    CHECK(quatvk_test::sameBits(aws.align(src, dst), alignBefore));
    CHECK(quatvk_test::sameBits(aws.mean(a), meanBefore));
    // The moved-to Context is the workspace's Context (not "another Context").
    CHECK_NOTHROW(ops::slerpPairs(moved, ops::SlerpPath::automatic, false, a, b, t, after, &sws));
    CHECK(sameBits(after, before));

    assigned = std::move(moved);  // the old Impl of `assigned` is destroyed, the workspaces' one moves in
    std::fill(after.begin(), after.end(), Quat{0, 0, 0, 0});
    sws.nlerp(a, b, t, after);
    gpu::nlerp(assigned, a, b, t, ref);
    CHECK(sameBits(after, ref));
    CHECK(quatvk_test::sameBits(aws.align(src, dst), alignBefore));
    Context other = quatvk_test::makeContext({});
    CHECK_THROWS_AS(ops::slerpPairs(other, ops::SlerpPath::automatic, false, a, b, t, after, &sws), InvalidArgument);
}

TEST_CASE("vk io: a slot holding the caller's bytes from earlier in the call is reused with no copy, a new call copies",
          "[gpu][io]") {
    ContextOptions o;
    o.noHostImport = true;  // copies only (an import would bind the caller's memory itself)
    Context ctx = quatvk_test::makeContext(o);
    auto& m = quatvk::detail::implOf(ctx);
    if (!m.dev.direct) {
        SUCCEED("staging device: slots are not used");
        return;
    }
    std::vector<float> host(1000);
    for (std::size_t i = 0; i < host.size(); ++i) host[i] = float(i);
    vk::Slots slots(m);
    slots.beginCall();
    const vk::Buffer* first = nullptr;
    {
        vk::Batch batch(m, &slots);
        first = &batch.io().in(host.data(), host.size() * 4, true, true);
        CHECK(first->view != VK_NULL_HANDLE);  // texel data: a whole-buffer view
        CHECK(first->size >= host.size() * 4);
        // The same source twice in one batch: two slots (a slot serves one use per batch).
        const vk::Buffer& second = batch.io().in(host.data(), host.size() * 4, true, true);
        CHECK(&second != first);
        batch.finish();
    }
    host[0] = -1.0f;  // the contract says unchanged during the call: a changed value shows whether a copy was made
    {
        vk::Batch batch(m, &slots);
        const vk::Buffer& again = batch.io().in(host.data(), host.size() * 4, true, true);
        CHECK(&again == first);
        CHECK(static_cast<const float*>(again.mapped)[0] == 0.0f);  // no copy: the old bytes
        // Host scratch (stable = false) is always copied.
        const vk::Buffer& scratch = batch.io().in(host.data(), host.size() * 4, false, false);
        CHECK(static_cast<const float*>(scratch.mapped)[0] == -1.0f);
        batch.finish();
    }
    slots.beginCall();
    {
        vk::Batch batch(m, &slots);
        const vk::Buffer& fresh = batch.io().in(host.data(), host.size() * 4, true, true);
        CHECK(static_cast<const float*>(fresh.mapped)[0] == -1.0f);  // a new call: copied
        batch.finish();
    }
    const std::size_t held = slots.bytes();
    CHECK(held >= 2 * host.size() * 4);
    {
        // Outputs kept for result(): readable after the batch finished.
        vk::Batch batch(m, &slots);
        const vk::Buffer& out = batch.io().out(64);
        std::memset(out.mapped, 0x3f, 64);
        batch.finish();
        CHECK(static_cast<const unsigned char*>(batch.io().result(out))[63] == 0x3f);
    }
    CHECK(slots.bytes() == held);  // reused, not grown
}

TEST_CASE("vk batch: a finished batch's command pool, fence and descriptor pools serve the next batch", "[gpu][io]") {
    Context ctx = quatvk_test::makeContext({});
    auto& m = quatvk::detail::implOf(ctx);
    auto q = quatvk_test::randomQuats(1000, 43);
    std::vector<Mat3> first(q.size()), again(q.size());
    gpu::toMatrix(ctx, q, first);
    REQUIRE(m.pools.freeBatchObjects.size() == 1);  // kept, reset
    const VkCommandPool pool = m.pools.freeBatchObjects[0].pool;
    const VkFence fence = m.pools.freeBatchObjects[0].fence;
    for (int i = 0; i < 3; ++i) {
        gpu::toMatrix(ctx, q, again);
        CHECK(std::memcmp(first.data(), again.data(), first.size() * sizeof(Mat3)) == 0);
    }
    REQUIRE(m.pools.freeBatchObjects.size() == 1);  // one batch at a time: one set, reused
    CHECK(m.pools.freeBatchObjects[0].pool == pool);
    CHECK(m.pools.freeBatchObjects[0].fence == fence);
    {
        // Two batches at once take two sets; both come back.
        vk::Batch a(m), b(m);
        CHECK(m.pools.freeBatchObjects.empty());
        a.finish();
        b.finish();
    }
    CHECK(m.pools.freeBatchObjects.size() == 2);
    // More than 64 dispatches in one batch take a second descriptor pool (64 sets each); the next
    // batch gets both back, reset, and needs no third.
    vk::Kernel& k = m.kernel(vk::ShaderId::slerp_plain, 64, {0, 0});
    const std::uint32_t push[8] = {};
    for (int round = 0; round < 2; ++round) {
        vk::Batch batch(m);
        vk::Buffer& scratch = batch.io().scratch(80);
        const vk::Range r[5] = {
            {&scratch, 0, 16}, {&scratch, 16, 16}, {&scratch, 32, 16}, {&scratch, 48, 16}, {&scratch, 64, 16}};
        for (int i = 0; i < 70; ++i) batch.dispatch(k, r, push, sizeof push, 0);
        batch.finish();
    }
    CHECK(m.pools.freeBatchObjects.size() == 2);
    CHECK(m.pools.freeBatchObjects.back().descriptorPools.size() == 2);
    // A batch destroyed unfinished (an exception in flight) destroys its objects instead.
    { vk::Batch dropped(m); }
    CHECK(m.pools.freeBatchObjects.size() == 1);
}
