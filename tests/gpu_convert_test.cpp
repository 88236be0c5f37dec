// GPU conversions and algebra: sizes, chunking, staging, broadcasting and closed forms on lavapipe.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <numbers>
#include <thread>
#include <vector>

#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/tolerances.hpp"
#include "quatvk/validate.hpp"
#include "support.hpp"
#include "vk/vk.hpp"

using namespace quatvk;
static Context& G() { return quatvk_test::gpu(); }

namespace {

/// GPU toMatrix and fromMatrix of n random quaternions against the CPU reference.
void checkRoundTrip(Context& ctx, std::size_t n, unsigned seed) {
    auto q = quatvk_test::randomQuats(n, seed);
    std::vector<Mat3> m(n);
    std::vector<Quat> back(n);
    gpu::toMatrix(ctx, q, m);
    gpu::fromMatrix(ctx, m, back);
    std::vector<Quatd> qd(n);
    for (std::size_t i = 0; i < n; ++i) qd[i] = quatvk_test::toD(q[i]);
    std::vector<Mat3d> ref(n);
    cpu::toMatrix<double>(qd, ref);
    double worstM = 0, worstQ = 0;
    for (std::size_t i = 0; i < n; ++i) {
        worstM = std::max(worstM, compare::matrix(m[i], ref[i]));
        worstQ = std::max(worstQ, compare::quat(back[i], cpu::canonical(qd[i]), true));
    }
    INFO("n = " << n);
    CHECK(worstM <= kMatrixTol);
    CHECK(worstQ <= 2 * kQuatTol);  // two float round trips
}

}  // namespace

TEST_CASE("gpu: N = 0, 1, 255, 257 and 100000 elements", "[gpu][convert]") {
    // Growing, then shrinking: recycled buffers (larger than needed, holding old data) must not leak.
    for (std::size_t n : {0, 1, 63, 64, 65, 255, 257, 100000, 300, 2}) checkRoundTrip(G(), n, unsigned(n + 1));
}

TEST_CASE("gpu: more elements than one binding holds are chunked (injected 4 KiB binding limit)",
          "[gpu][convert][chunk]") {
    ContextOptions o;
    o.maxBindingBytes = 4096;  // 113 matrices or 256 quaternions per binding
    Context ctx = quatvk_test::makeContext(o);
    for (std::size_t n : {1, 255, 256, 257, 5000}) checkRoundTrip(ctx, n, unsigned(n));
    // Broadcast inputs stay whole while the per-item streams are chunked.
    std::size_t n = 3001;
    auto b = quatvk_test::randomQuats(n, 5);
    Quat a = quatvk_test::randomQuats(1, 9)[0];
    std::vector<Quat> out(n);
    gpu::multiply(ctx, std::span(&a, 1), b, out);
    std::vector<Quatd> ref(n), bd(n);
    for (std::size_t i = 0; i < n; ++i) bd[i] = quatvk_test::toD(b[i]);
    Quatd ad = quatvk_test::toD(a);
    cpu::multiply<double>(std::span(&ad, 1), bd, ref);
    double worst = 0;
    for (std::size_t i = 0; i < n; ++i) worst = std::max(worst, compare::quat(out[i], ref[i], false));
    CHECK(worst <= kQuatTol);
}

TEST_CASE("gpu: several submits when the data exceeds the per-submit memory budget", "[gpu][convert][chunk]") {
    ContextOptions o;
    o.maxBatchBytes = 64 * 1024;
    o.maxBindingBytes = 16 * 1024;
    Context ctx = quatvk_test::makeContext(o);
    checkRoundTrip(ctx, 20000, 3);
}

TEST_CASE("gpu: staging copies (as on a discrete GPU) give the same results", "[gpu][convert][staging]") {
    ContextOptions o;
    o.forceStaging = true;
    Context ctx = quatvk_test::makeContext(o);
    REQUIRE_FALSE(ctx.directMapping());
    checkRoundTrip(ctx, 1000, 11);
    auto rows = validate(ctx, {300, 3});
    for (const auto& r : rows) {
        INFO(r.op << " " << r.maxError << " at " << r.worst);
        CHECK(r.pass);
    }
}

TEST_CASE("gpu: lavapipe maps device memory directly", "[gpu]") {
    if (G().device().type != "cpu") SUCCEED("not lavapipe");
    else CHECK(G().directMapping());
}

TEST_CASE("gpu: 10 million quaternions, more than one 128 MiB binding", "[gpu][convert][large]") {
    const std::size_t n = 10'000'000;
    // Rotations about z by angle i * step: closed form, no CPU reference pass needed.
    std::vector<Quat> q(n);
    const double step = 1e-6;
    for (std::size_t i = 0; i < n; ++i) {
        double h = 0.5 * step * double(i);
        q[i] = {0, 0, float(std::sin(h)), float(std::cos(h))};
    }
    std::vector<Quat> out(n);
    gpu::normalize(G(), q, out);  // 160 MB in, 160 MB out: more than maxStorageBufferRange
    std::vector<Vec3> rv(n);
    gpu::toRotvec(G(), out, rv);
    double worst = 0;
    for (std::size_t i = 0; i < n; i += 997) {
        double h = 0.5 * step * double(i);
        Quatd ref{0, 0, std::sin(h), std::cos(h)};
        worst = std::max(worst, compare::quat(out[i], ref, false));
    }
    CHECK(worst <= kQuatTol);
    // Angle 10 rad about z is the rotation by 10 - 4 pi: the rotation vector has |v| <= pi.
    double wrapped = std::remainder(step * double(n - 1), 2 * std::numbers::pi);
    CHECK(std::fabs(rv[n - 1].z - wrapped) <= kAngleTol);
    CHECK(rv[n - 1].x == 0.0f);
}

TEST_CASE("gpu: closed forms", "[gpu][convert]") {
    const float h = float(std::numbers::pi / 4);
    Quat rz90{0, 0, std::sin(h), std::cos(h)};
    Vec3 p{1, 0, 0}, out;
    gpu::rotate(G(), std::span(&rz90, 1), std::span(&p, 1), std::span(&out, 1));
    CHECK(out.x == Approx(0).margin(1e-6));
    CHECK(out.y == Approx(1).margin(1e-6));
    CHECK(out.z == Approx(0).margin(1e-6));

    // a*b applies b first: Rz(90) * Rx(90) maps y -> z (Rx) -> z (Rz leaves z).
    Quat rx90{std::sin(h), 0, 0, std::cos(h)}, ab;
    gpu::multiply(G(), std::span(&rz90, 1), std::span(&rx90, 1), std::span(&ab, 1));
    Vec3 y{0, 1, 0}, r;
    gpu::rotate(G(), std::span(&ab, 1), std::span(&y, 1), std::span(&r, 1));
    CHECK(r.z == Approx(1).margin(1e-6));

    // q and -q give the same matrix.
    Quat q{0.1f, -0.7f, 0.3f, 0.6f}, nq{-0.1f, 0.7f, -0.3f, -0.6f};
    Mat3 m1, m2;
    gpu::toMatrix(G(), std::span(&q, 1), std::span(&m1, 1));
    gpu::toMatrix(G(), std::span(&nq, 1), std::span(&m2, 1));
    for (int k = 0; k < 9; ++k) CHECK(m1.m[k] == Approx(m2.m[k]).margin(1e-7));

    // 180 degrees about a diagonal axis: the trace-only formula fails here.
    const float s = float(1 / std::sqrt(2.0));
    Mat3 flip{{0, 1, 0, 1, 0, 0, 0, 0, -1}};  // 180 deg about (1,1,0)/sqrt2
    Quat fq;
    gpu::fromMatrix(G(), std::span(&flip, 1), std::span(&fq, 1));
    CHECK(std::fabs(std::fabs(fq.x) - s) <= 1e-6);
    CHECK(std::fabs(std::fabs(fq.y) - s) <= 1e-6);
    CHECK(fq.x * fq.y > 0);
    CHECK(std::fabs(fq.w) <= 1e-6);

    // Euler: gimbal lock in xyz (middle angle 90 deg) sets the third angle to 0 and the flag.
    Vec3 ang{0.3f, float(std::numbers::pi / 2), 0.2f};
    Quat gq;
    EulerSeq seq = EulerSeq::parse("xyz");
    gpu::fromEuler(G(), std::span(&ang, 1), seq, std::span(&gq, 1));
    Vec3 back;
    std::uint8_t lock = 0;
    gpu::toEuler(G(), std::span(&gq, 1), seq, std::span(&back, 1), std::span(&lock, 1));
    CHECK(lock == 1);
    CHECK(back.z == 0.0f);
    CHECK(back.y == Approx(std::numbers::pi / 2).margin(1e-6));
}

TEST_CASE("gpu: toEuler gives q and -q the same angles bit for bit, w = 0 included, in all 24 sequences",
          "[gpu][convert]") {
    // Half-turns (w = +0 and -0), quarter-turn gimbal cases and random quaternions.
    std::vector<Quat> q = {{1, 0, 0, 0},
                           {-1, 0, 0, 0},
                           {0, 1, 0, 0},
                           {0, -1, 0, 0},
                           {0, 0, 1, 0},
                           {0, 0, -1, 0},
                           {0.6f, 0.8f, 0, 0},
                           {-0.6f, -0.8f, 0, 0},
                           {0, 0.6f, -0.8f, 0},
                           {0, -0.6f, 0.8f, 0},
                           {0.6f, 0, -0.8f, 0},
                           {-0.6f, 0, 0.8f, 0},
                           {0.5f, -0.5f, 0.5f, 0},
                           {1, 0, 0, -0.0f},
                           {0, 0, -1, -0.0f},
                           {0.7071068f, 0, 0, 0.7071068f},
                           {0, 0.7071068f, 0, -0.7071068f},
                           {0.5f, 0.5f, 0.5f, -0.5f}};
    const std::size_t nSpecial = q.size();
    for (const Quat& r : quatvk_test::randomQuats(1000, 41)) q.push_back(r);
    std::vector<Quat> neg(q.size());
    for (std::size_t i = 0; i < q.size(); ++i) neg[i] = Quat{-q[i].x, -q[i].y, -q[i].z, -q[i].w};
    std::size_t ns = 0;
    const EulerSeq* seqs = EulerSeq::all(&ns);
    for (std::size_t s = 0; s < ns; ++s) {
        const EulerSeq& seq = seqs[s];
        INFO("sequence " << seq.name());
        std::vector<Vec3> a(q.size()), b(q.size());
        std::vector<std::uint8_t> ga(q.size()), gb(q.size());
        gpu::toEuler(G(), q, seq, a, ga);
        gpu::toEuler(G(), neg, seq, b, gb);
        std::size_t same = 0;
        for (std::size_t i = 0; i < q.size(); ++i)
            same += std::memcmp(&a[i], &b[i], sizeof(Vec3)) == 0 && ga[i] == gb[i];
        CHECK(same == q.size());
        // The half-turns and quarter-turns give the CPU reference's angles themselves, not only
        // the same angles modulo 2 pi: where an outer angle is +-pi, both pick the same sign.
        std::vector<Quatd> qd(nSpecial);
        for (std::size_t i = 0; i < nSpecial; ++i) qd[i] = quatvk_test::toD(q[i]);
        std::vector<Vec3d> ref(nSpecial);
        cpu::toEuler<double>(qd, seq, ref);
        double worst = 0;
        for (std::size_t i = 0; i < nSpecial; ++i)
            worst = std::max(
                {worst, std::fabs(a[i].x - ref[i].x), std::fabs(a[i].y - ref[i].y), std::fabs(a[i].z - ref[i].z)});
        CHECK(worst <= kAngleTol);
    }
}

TEST_CASE("gpu: span size mismatches throw InvalidArgument", "[gpu][convert]") {
    std::vector<Quat> q(3), out(2);
    CHECK_THROWS_AS(gpu::normalize(G(), q, out), InvalidArgument);
    std::vector<Quat> a(2), b(3), o3(3);
    CHECK_THROWS_AS(gpu::multiply(G(), a, b, o3), InvalidArgument);
    std::vector<Vec3> p(4), po(4);
    CHECK_THROWS_WITH(gpu::rotate(G(), q, p, po), Catch::Contains("`q` has 3 elements"));
}

TEST_CASE("gpu: the validation layer reports misuse (the tests would see it)", "[gpu][validation]") {
    // A context of its own, so the expected message does not fail the run.
    std::vector<std::string> seen;
    ContextOptions o;
    o.validation = true;
    o.onMessage = [&](const char* severity, const char* message) {
        seen.push_back(std::string(severity) + ": " + message);
    };
    Context ctx(o);
    auto before = ctx.validationErrors();
    // A buffer of size 0 is invalid usage (VUID-VkBufferCreateInfo-size-00912).
    auto& impl = quatvk::detail::implOf(ctx);
    VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    bi.size = 0;
    bi.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
    VkBuffer buf = VK_NULL_HANDLE;
    VkResult r = impl.dev.vkd.vkCreateBuffer(impl.dev.device, &bi, nullptr, &buf);
    if (r == VK_SUCCESS && buf) impl.dev.vkd.vkDestroyBuffer(impl.dev.device, buf, nullptr);
    CHECK(ctx.validationErrors() > before);
    REQUIRE_FALSE(seen.empty());
    CHECK_THAT(seen.front(), Catch::Contains("VkBufferCreateInfo") && Catch::Contains("size"));
}

TEST_CASE("gpu: synchronization validation is on in the syncval run and reports a missing barrier",
          "[gpu][validation]") {
    if (!std::getenv("QUATVK_SYNC_VALIDATION")) {
        SUCCEED("synchronization validation is checked in the syncval: run");
        return;
    }
    std::vector<std::string> seen;
    ContextOptions o;
    o.validation = true;
    o.onMessage = [&](const char* severity, const char* message) {
        seen.push_back(std::string(severity) + ": " + message);
    };
    Context ctx(o);
    auto& impl = quatvk::detail::implOf(ctx);
    {
        vk::Batch batch(impl);
        vk::Buffer& b = batch.scratch(256);
        // Two writes of the same range with no barrier between them: a write-after-write hazard.
        VkCommandBuffer c = batch.commandBuffer();
        impl.dev.vkd.vkCmdFillBuffer(c, b.buffer, 0, 256, 1);
        impl.dev.vkd.vkCmdFillBuffer(c, b.buffer, 0, 256, 2);
        batch.finish();
    }
    bool hazard = false;
    for (auto& m : seen) hazard = hazard || m.find("SYNC-HAZARD-WRITE-AFTER-WRITE") != std::string::npos;
    INFO("messages: " << seen.size() << (seen.empty() ? std::string() : ", first: " + seen.front()));
    CHECK(hazard);
}

TEST_CASE("gpu: one Context used from several threads at once", "[gpu][convert][threads]") {
    const std::size_t n = 20000;
    auto q = quatvk_test::randomQuats(n, 21);
    std::vector<Mat3> expect(n);
    gpu::toMatrix(G(), q, expect);
    std::vector<std::vector<Mat3>> got(4, std::vector<Mat3>(n));
    std::vector<std::thread> threads;
    for (int t = 0; t < 4; ++t)
        threads.emplace_back([&, t] {
            for (int r = 0; r < 3; ++r) gpu::toMatrix(G(), q, got[std::size_t(t)]);
        });
    for (auto& th : threads) th.join();
    for (const auto& g : got) CHECK(std::memcmp(g.data(), expect.data(), n * sizeof(Mat3)) == 0);
}
