// Staging with batches in flight (docs/design/architecture.md, "Data path"): the
// queue-family choice on synthetic family lists, and on lavapipe (forceStaging, small batches so
// that dozens run) the element-wise operations and SLERP/NLERP bit for bit equal to the direct
// path with up to 3 batches in flight, with the staging copies in the compute command buffer and
// split into submits of their own joined by semaphores (Context::Impl::splitTransfers; on lavapipe
// all on the one queue). Validation and synchronization validation fail any test on a message.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "quatvk/errors.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/slerp.hpp"
#include "support.hpp"
#include "vk/fault.hpp"
#include "vk/queues.hpp"
#include "vk/vk.hpp"

using namespace quatvk;

namespace {

VkQueueFamilyProperties family(VkQueueFlags flags, std::uint32_t count, std::uint32_t timestampBits = 64) {
    VkQueueFamilyProperties p{};
    p.queueFlags = flags;
    p.queueCount = count;
    p.timestampValidBits = timestampBits;
    p.minImageTransferGranularity = {1, 1, 1};
    return p;
}

constexpr VkQueueFlags G = VK_QUEUE_GRAPHICS_BIT, C = VK_QUEUE_COMPUTE_BIT, T = VK_QUEUE_TRANSFER_BIT,
                       S = VK_QUEUE_SPARSE_BINDING_BIT;
constexpr VkQueueFlags kVideoDecode = 0x20;  // VK_QUEUE_VIDEO_DECODE_BIT_KHR

template <class T> std::string bytesOf(const std::vector<T>& v) {
    return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

/// A staged Context whose batches hold at most `batchBytes` (many batches for small inputs).
Context stagedContext(std::uint64_t batchBytes, bool split) {
    ContextOptions o;
    o.forceStaging = true;
    o.maxBatchBytes = batchBytes;
    Context ctx = quatvk_test::makeContext(o);
    quatvk::detail::implOf(ctx).tuning.splitTransfers = split;
    return ctx;
}

struct Case {
    const char* name;
    std::function<std::string(Context&, std::size_t)> run;
};

/// Every element-wise operation (one per kind of stream layout) and SLERP/NLERP, on inputs of n
/// items made from a fixed seed, as bytes.
std::vector<Case> cases() {
    auto quats = [](std::size_t n, unsigned seed) { return quatvk_test::randomQuats(n, seed); };
    auto vecs = [](std::size_t n, unsigned seed) {
        std::mt19937 rng(seed);
        std::uniform_real_distribution<float> u(-3, 3);
        std::vector<Vec3> v(n);
        for (auto& x : v) x = {u(rng), u(rng), u(rng)};
        return v;
    };
    auto times = [](std::size_t n, float lo, float hi) {
        std::mt19937 rng(9);
        std::uniform_real_distribution<float> u(lo, hi);
        std::vector<float> t(n);
        for (auto& x : t) x = u(rng);
        return t;
    };
    return {
        {"normalize",
         [=](Context& c, std::size_t n) {
             auto q = quats(n, 1);
             std::vector<Quat> o(n);
             gpu::normalize(c, q, o);
             return bytesOf(o);
         }},
        {"multiply",
         [=](Context& c, std::size_t n) {
             auto a = quats(n, 2), b = quats(n, 3);
             std::vector<Quat> o(n);
             gpu::multiply(c, a, b, o);
             return bytesOf(o);
         }},
        {"multiply by one",
         [=](Context& c, std::size_t n) {
             auto a = quats(n, 2), b = quats(1, 3);
             std::vector<Quat> o(n);
             gpu::multiply(c, a, b, o);
             return bytesOf(o);
         }},
        {"rotate",
         [=](Context& c, std::size_t n) {
             auto q = quats(n, 4);
             auto p = vecs(n, 5);
             std::vector<Vec3> o(n);
             gpu::rotate(c, q, p, o);
             return bytesOf(o);
         }},
        {"toMatrix",
         [=](Context& c, std::size_t n) {
             auto q = quats(n, 6);
             std::vector<Mat3> o(n);
             gpu::toMatrix(c, q, o);
             return bytesOf(o);
         }},
        {"fromMatrix",
         [=](Context& c, std::size_t n) {
             auto q = quats(n, 7);
             std::vector<Mat3> m(n);
             for (std::size_t i = 0; i < n; ++i) {  // a rotation matrix per item (on the host: inputs only)
                 const Quat& x = q[i];
                 m[i] =
                     Mat3{{1 - 2 * (x.y * x.y + x.z * x.z), 2 * (x.x * x.y - x.z * x.w), 2 * (x.x * x.z + x.y * x.w),
                           2 * (x.x * x.y + x.z * x.w), 1 - 2 * (x.x * x.x + x.z * x.z), 2 * (x.y * x.z - x.x * x.w),
                           2 * (x.x * x.z - x.y * x.w), 2 * (x.y * x.z + x.x * x.w), 1 - 2 * (x.x * x.x + x.y * x.y)}};
             }
             std::vector<Quat> o(n);
             gpu::fromMatrix(c, m, o);
             return bytesOf(o);
         }},
        {"toEuler",
         [=](Context& c, std::size_t n) {
             auto q = quats(n, 8);
             std::vector<Vec3> o(n);
             std::vector<std::uint8_t> g(n);
             gpu::toEuler(c, q, EulerSeq::parse("ZYX"), o, g);
             return bytesOf(o) + bytesOf(g);
         }},
        {"fromRotvec",
         [=](Context& c, std::size_t n) {
             auto v = vecs(n, 10);
             std::vector<Quat> o(n);
             gpu::fromRotvec(c, v, o);
             return bytesOf(o);
         }},
        {"slerp",
         [=](Context& c, std::size_t n) {
             auto a = quats(n, 11), b = quats(n, 12);
             auto t = times(n, 0, 1);
             std::vector<Quat> o(n);
             gpu::slerp(c, a, b, t, o);
             return bytesOf(o) + char('0' + int(c.lastInputFlag()));
         }},
        {"slerp extrapolating, q0 broadcast",
         [=](Context& c, std::size_t n) {
             auto a = quats(1, 13), b = quats(n, 14);
             auto t = times(n, -0.5f, 1.5f);
             std::vector<Quat> o(n);
             gpu::slerp(c, a, b, t, o);
             return bytesOf(o) + char('0' + int(c.lastInputFlag()));
         }},
        {"nlerp, t broadcast",
         [=](Context& c, std::size_t n) {
             auto a = quats(n, 15), b = quats(n, 16);
             std::vector<float> t{0.25f};
             std::vector<Quat> o(n);
             gpu::nlerp(c, a, b, t, o);
             return bytesOf(o);
         }},
    };
}

}  // namespace

TEST_CASE("queue families: NVIDIA-like lists use the transfer-only family for staging copies", "[queues]") {
    // 0 graphics+compute+transfer, 1 transfer only, 2 compute+transfer, 3 video decode.
    const std::vector<VkQueueFamilyProperties> f{family(G | C | T | S, 16), family(T | S, 2), family(C | T | S, 8),
                                                 family(kVideoDecode, 1, 0)};
    const vk::QueueFamilies q = vk::chooseQueueFamilies(f);
    CHECK(q.compute == 0);
    CHECK(q.transfer == 1);
}

TEST_CASE("queue families: AMD-like lists find the SDMA family, or none where it is not exposed", "[queues]") {
    // AMDVLK: 0 graphics+compute+transfer, 1 compute+transfer, 2 transfer (SDMA).
    const std::vector<VkQueueFamilyProperties> amdvlk{family(G | C | T | S, 1), family(C | T | S, 4), family(T | S, 2)};
    CHECK(vk::chooseQueueFamilies(amdvlk).compute == 0);
    CHECK(vk::chooseQueueFamilies(amdvlk).transfer == 2);
    // RADV without a transfer queue: 0 graphics+compute+transfer, 1 compute+transfer.
    const std::vector<VkQueueFamilyProperties> radv{family(G | C | T | S, 1), family(C | T | S, 4)};
    CHECK(vk::chooseQueueFamilies(radv).compute == 0);
    CHECK(vk::chooseQueueFamilies(radv).transfer == -1);
}

TEST_CASE("queue families: a single family (lavapipe, Intel) keeps the copies on the compute queue", "[queues]") {
    const std::vector<VkQueueFamilyProperties> one{family(G | C | T | S, 1)};
    CHECK(vk::chooseQueueFamilies(one).compute == 0);
    CHECK(vk::chooseQueueFamilies(one).transfer == -1);
    CHECK(vk::chooseQueueFamilies({}).compute == -1);
    CHECK(vk::chooseQueueFamilies({}).transfer == -1);
}

TEST_CASE("queue families: empty families, graphics-only transfer and timestamps", "[queues]") {
    // A transfer-only family without queues is skipped, graphics+transfer is not a copy engine,
    // the first transfer-only family wins, and a compute family with timestamps beats one without.
    const std::vector<VkQueueFamilyProperties> f{family(C | T, 2, 0), family(T, 0),         family(G | T, 1),
                                                 family(T, 1),        family(C | T, 1, 48), family(T | S, 1)};
    const vk::QueueFamilies q = vk::chooseQueueFamilies(f);
    CHECK(q.compute == 4);
    CHECK(q.transfer == 3);
    // A list with no compute family: the device is unusable, whatever copies it offers.
    const std::vector<VkQueueFamilyProperties> copyOnly{family(G | T, 1), family(T, 1)};
    CHECK(vk::chooseQueueFamilies(copyOnly).compute == -1);
    CHECK(vk::chooseQueueFamilies(copyOnly).transfer == 1);
}

TEST_CASE("staging pipeline: lavapipe has one queue family, staged Contexts keep 3 batches in flight, direct ones 1",
          "[gpu][staging]") {
    Context direct = quatvk_test::makeContext({});
    CHECK(direct.device().transferQueueFamily == -1);
    CHECK(quatvk::detail::implOf(direct).dev.transferQueue == quatvk::detail::implOf(direct).dev.queue);
    CHECK(!quatvk::detail::implOf(direct).tuning.splitTransfers);
    CHECK(quatvk::detail::implOf(direct).tuning.pipelineDepth == 1);
    Context staged = stagedContext(0, false);
    CHECK(!quatvk::detail::implOf(staged).tuning.splitTransfers);
    CHECK(quatvk::detail::implOf(staged).tuning.pipelineDepth == Context::Impl::kStagingPipelineDepth);
    // A direct-mapped device waits for each batch even where a test asks for more (Slots are shared).
    quatvk::detail::implOf(direct).tuning.pipelineDepth = 3;
    quatvk::detail::implOf(direct).tuning.limits.maxBatchBytes = 4096;
    auto q = quatvk_test::randomQuats(5000, 21);
    std::vector<Mat3> o(q.size());
    gpu::toMatrix(direct, q, o);
    CHECK(direct.lastSubmits() > 10);
    CHECK(quatvk::detail::implOf(direct).counters.maxBatchesInFlight == 1);
}

TEST_CASE("staging pipeline: element-wise ops and SLERP with batches in flight equal the direct path bit for bit",
          "[gpu][staging]") {
    Context direct = quatvk_test::makeContext({});
    const bool split = GENERATE(false, true);
    // About 2 KiB per batch: dozens of batches for a few thousand items; tails in most of them.
    Context staged = stagedContext(2048, split);
    Context serial = stagedContext(2048, split);
    quatvk::detail::implOf(serial).tuning.pipelineDepth = 1;  // the batch-by-batch loop of before
    for (const Case& c : cases())
        for (std::size_t n : {std::size_t(0), std::size_t(1), std::size_t(3), std::size_t(4), std::size_t(5),
                              std::size_t(257), std::size_t(4099)}) {
            INFO(c.name << ", n = " << n << (split ? ", split submits" : ""));
            const std::string want = c.run(direct, n);
            const std::string got = c.run(staged, n);
            CHECK(got == want);
            CHECK(c.run(serial, n) == want);
            if (n == 4099) CHECK(staged.lastSubmits() >= 12);
        }
    CHECK(quatvk::detail::implOf(staged).counters.maxBatchesInFlight == Context::Impl::kStagingPipelineDepth);
    CHECK(quatvk::detail::implOf(serial).counters.maxBatchesInFlight == 1);
    // Split submits made (and kept) their transfer command buffers and semaphores; the others none.
    REQUIRE(!quatvk::detail::implOf(staged).pools.freeBatchObjects.empty());
    CHECK((quatvk::detail::implOf(staged).pools.freeBatchObjects.front().transferPool != VK_NULL_HANDLE) == split);
    CHECK((quatvk::detail::implOf(staged).pools.freeBatchObjects.front().semaphores[1] != VK_NULL_HANDLE) == split);
    CHECK(staged.validationErrors() == 0);
    CHECK(staged.validationWarnings() == 0);
}

TEST_CASE("staging pipeline: large calls are cut into pipelineBatchBytes batches, results unchanged",
          "[gpu][staging]") {
    Context direct = quatvk_test::makeContext({});
    Context staged = stagedContext(0, false);
    quatvk::detail::implOf(staged).tuning.pipelineBatchBytes =
        64 << 10;  // 64 KiB: about 40 batches for 50000 toMatrix items
    const std::size_t n = 50001;
    for (const Case& c : cases()) {
        if (std::string(c.name) != "toMatrix" && std::string(c.name) != "slerp") continue;
        INFO(c.name);
        CHECK(c.run(staged, n) == c.run(direct, n));
        CHECK(staged.lastSubmits() >= 20);
    }
    CHECK(quatvk::detail::implOf(staged).counters.maxBatchesInFlight == Context::Impl::kStagingPipelineDepth);
}

TEST_CASE(
    "staging pipeline: a failed submit or wait with batches in flight throws, waits for the rest, and the Context goes "
    "on",
    "[gpu][staging]") {
    // Out of device memory at the 1st, 2nd, 5th or 8th vkQueueSubmit / vkWaitForFences of a
    // call with dozens of batches: earlier batches are in flight (and, with split submits, a
    // batch may have its upload submitted but not its compute). The call throws, the ring
    // waits for what was submitted (validation reports nothing), and the next call is right.
    Context direct = quatvk_test::makeContext({});
    auto q = quatvk_test::randomQuats(4099, 31);
    std::vector<Mat3> want(q.size()), got(q.size());
    gpu::toMatrix(direct, q, want);
    int injected = 0;
    for (bool split : {false, true})
        for (vk::fault::Site site : {vk::fault::Site::submit, vk::fault::Site::wait})
            for (int skip : {0, 1, 4, 7}) {
                INFO((split ? "split" : "one submit") << ", site " << int(site) << ", skip " << skip);
                Context staged = stagedContext(2048, split);
                vk::fault::inject(staged, site, VK_ERROR_OUT_OF_DEVICE_MEMORY, skip);
                CHECK_THROWS_AS(gpu::toMatrix(staged, q, got), OutOfMemoryError);
                injected += vk::fault::injected();
                vk::fault::clear(staged);
                CHECK(staged.usable());
                std::fill(got.begin(), got.end(), Mat3{});
                gpu::toMatrix(staged, q, got);
                CHECK(std::memcmp(got.data(), want.data(), got.size() * sizeof(Mat3)) == 0);
                CHECK(staged.validationErrors() == 0);
            }
    CHECK(injected == 16);
}
