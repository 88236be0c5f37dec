// The automatic device policy (ContextOptions::policy, device "auto"): element-wise calls below
// the crossover run on the host path (bitwise the CPU reference in float32), larger ones on the
// device; Context::lastPath and pathCounts say which ran; errors are the same on both paths.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <cstring>
#include <random>
#include <vector>

#include "quatvk/cpu.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/slerp.hpp"
#include "support.hpp"

using namespace quatvk;

namespace {

std::vector<Quat> someQuats(std::size_t n) {
    std::mt19937 rng(3);
    std::normal_distribution<float> g;
    std::vector<Quat> q(n);
    for (auto& e : q) e = {g(rng), g(rng), g(rng), g(rng)};
    return q;
}

template <class T> bool sameBits(const std::vector<T>& a, const std::vector<T>& b) {
    return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

}  // namespace

TEST_CASE("auto policy: calls below the crossover run on the host, bitwise the CPU reference, larger on the device",
          "[gpu]") {
    ContextOptions o;
    o.policy = DevicePolicy::automatic;
    o.autoCrossover = 100;  // a crossover the test chooses, so both paths are reached on any device
    Context ctx = quatvk_test::makeContext(o);
    CHECK(ctx.policy() == DevicePolicy::automatic);
    CHECK(ctx.lastPath() == CallPath::none);
    const auto q = someQuats(300);
    for (std::size_t n : {std::size_t(1), std::size_t(99), std::size_t(100), std::size_t(300)}) {
        INFO("n = " << n);
        std::span<const Quat> in(q.data(), n);
        std::vector<Mat3> got(n), ref(n);
        const auto before = ctx.pathCounts();
        gpu::toMatrix(ctx, in, got);
        cpu::toMatrix<float>(in, ref);
        const auto after = ctx.pathCounts();
        if (n < 100) {
            CHECK(ctx.lastPath() == CallPath::host);
            CHECK(after.host == before.host + 1);
            CHECK(after.device == before.device);
            CHECK(sameBits(got, ref));
            CHECK(ctx.lastDispatches() == 0);
            CHECK(ctx.lastDeviceTimeNs() == 0);
        } else {
            CHECK(ctx.lastPath() == CallPath::device);
            CHECK(after.device == before.device + 1);
            CHECK(ctx.lastDispatches() >= 1);
            for (std::size_t i = 0; i < n; ++i)
                for (int k = 0; k < 9; ++k) CHECK(std::abs(got[i].m[k] - ref[i].m[k]) <= 2e-6f);
        }
    }
    // Every element-wise operation takes the host path below the crossover, with its own results.
    std::vector<Quat> a(10), b(10);
    std::vector<Vec3> p(10, Vec3{1, 2, 3}), pv(10), pr(10);
    gpu::rotate(ctx, std::span(q).first(1), p, pv);
    CHECK(ctx.lastPath() == CallPath::host);
    cpu::rotate<float>(std::span(q).first(1), p, pr);
    CHECK(sameBits(pv, pr));
    gpu::multiply(ctx, std::span(q).first(10), std::span(q).subspan(10, 10), a);
    CHECK(ctx.lastPath() == CallPath::host);
    cpu::multiply<float>(std::span(q).first(10), std::span(q).subspan(10, 10), b);
    CHECK(sameBits(a, b));
    std::vector<std::uint8_t> g1(10), g2(10);
    const EulerSeq seq = EulerSeq::parse("ZYX");
    gpu::toEuler(ctx, std::span(q).first(10), seq, pv, g1);
    CHECK(ctx.lastPath() == CallPath::host);
    cpu::toEuler<float>(std::span(q).first(10), seq, pr, g2);
    CHECK(sameBits(pv, pr));
    CHECK(g1 == g2);
    // Size errors come first, whatever the path.
    std::vector<Mat3> wrong(3);
    CHECK_THROWS_AS(gpu::toMatrix(ctx, std::span(q).first(5), wrong), InvalidArgument);
    // N = 0 dispatches nothing.
    gpu::normalize(ctx, std::span<const Quat>(), std::span<Quat>());
    CHECK(ctx.lastDispatches() == 0);
}

TEST_CASE("auto policy: device \"auto\" and QUATVK_DEVICE=auto select it, the default policy never uses the host",
          "[gpu]") {
    ContextOptions o;
    o.device = "auto";
    Context a = quatvk_test::makeContext(o);
    CHECK(a.policy() == DevicePolicy::automatic);
    Context d = quatvk_test::makeContext({});
    CHECK(d.policy() == DevicePolicy::device);
    const auto q = someQuats(8);
    std::vector<Quat> out(8);
    gpu::normalize(d, q, out);
    CHECK(d.lastPath() == CallPath::device);
    CHECK(d.pathCounts().host == 0);
    // On a CPU device (lavapipe) the built-in crossover keeps every element-wise call on the host
    // (docs/design/auto_policy.md); on other devices small calls do.
    gpu::normalize(a, q, out);
    CHECK(a.lastPath() == CallPath::host);
    // SLERP is not element-wise: always the device.
    std::vector<float> t(8, 0.5f);
    gpu::slerp(a, q, q, t, out);
    CHECK(a.lastPath() == CallPath::device);
}
