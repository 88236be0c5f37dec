// The host path of the `auto` policy (host/src/hostpath): bitwise the CPU reference in float32,
// whatever the thread count and the slice boundaries, broadcast inputs included.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "hostpath/hostpath.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/errors.hpp"

using namespace quatvk;

namespace {

template <class T> bool sameBits(const std::vector<T>& a, const std::vector<T>& b) {
    return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

std::vector<Quat> quats(std::size_t n, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<float> g;
    std::vector<Quat> q(n);
    for (auto& e : q) e = {g(rng), g(rng), g(rng), g(rng)};
    if (n > 3) q[n / 2] = {std::numeric_limits<float>::quiet_NaN(), 0, 0, 1};
    if (n > 5) q[n - 2] = {0, 0, 0, 0};
    return q;
}

}  // namespace

TEST_CASE("hostpath: every element-wise operation is bitwise the CPU reference across thread slices") {
    const std::size_t k = hostpath::kParallelFrom;
    for (std::size_t n : {std::size_t(0), std::size_t(1), std::size_t(5), k - 1, k, 3 * k + 7}) {
        INFO("n = " << n);
        const auto q = quats(n, 1), q2 = quats(n, 2);
        std::vector<Quat> a(n), b(n);
        hostpath::normalize(q, a), cpu::normalize<float>(q, b);
        CHECK(sameBits(a, b));
        hostpath::conjugate(q, a), cpu::conjugate<float>(q, b);
        CHECK(sameBits(a, b));
        hostpath::inverse(q, a), cpu::inverse<float>(q, b);
        CHECK(sameBits(a, b));
        hostpath::multiply(q, q2, a), cpu::multiply<float>(q, q2, b);
        CHECK(sameBits(a, b));
        if (n) {
            hostpath::multiply(std::span(q).first(1), q2, a), cpu::multiply<float>(std::span(q).first(1), q2, b);
            CHECK(sameBits(a, b));
            hostpath::multiply(q, std::span(q2).last(1), a), cpu::multiply<float>(q, std::span(q2).last(1), b);
            CHECK(sameBits(a, b));
        }
        std::vector<Vec3> p(n), pa(n), pb(n);
        for (std::size_t i = 0; i < n; ++i) p[i] = {float(i) * 0.5f, -1.0f, 2.0f};
        hostpath::rotate(q, p, pa), cpu::rotate<float>(q, p, pb);
        CHECK(sameBits(pa, pb));
        if (n) {
            hostpath::rotate(std::span(q).first(1), p, pa), cpu::rotate<float>(std::span(q).first(1), p, pb);
            CHECK(sameBits(pa, pb));
        }
        std::vector<Mat3> ma(n), mb(n);
        hostpath::toMatrix(q, ma), cpu::toMatrix<float>(q, mb);
        CHECK(sameBits(ma, mb));
        hostpath::fromMatrix(ma, a), cpu::fromMatrix<float>(ma, b);
        CHECK(sameBits(a, b));
        hostpath::toRotvec(q, pa), cpu::toRotvec<float>(q, pb);
        CHECK(sameBits(pa, pb));
        hostpath::fromRotvec(pa, a), cpu::fromRotvec<float>(pa, b);
        CHECK(sameBits(a, b));
        std::vector<AxisAngle> xa(n), xb(n);
        hostpath::toAxisAngle(q, xa), cpu::toAxisAngle<float>(q, xb);
        CHECK(sameBits(xa, xb));
        hostpath::fromAxisAngle(xa, a), cpu::fromAxisAngle<float>(xa, b);
        CHECK(sameBits(a, b));
        for (const char* s : {"xyz", "ZXZ"}) {
            const EulerSeq seq = EulerSeq::parse(s);
            std::vector<std::uint8_t> ga(n), gb(n);
            hostpath::toEuler(q, seq, pa, ga), cpu::toEuler<float>(q, seq, pb, gb);
            CHECK(sameBits(pa, pb));
            CHECK(ga == gb);
            hostpath::toEuler(q, seq, pa, {});
            CHECK(sameBits(pa, pb));
            hostpath::fromEuler(pa, seq, a), cpu::fromEuler<float>(pa, seq, b);
            CHECK(sameBits(a, b));
        }
    }
}

TEST_CASE("hostpath: size errors are the CPU reference's") {
    std::vector<Quat> q(hostpath::kParallelFrom + 1, Quat{0, 0, 0, 1}), out(q.size() - 1);
    std::vector<Mat3> m(3);
    CHECK_THROWS_AS(hostpath::normalize(q, out), InvalidArgument);
    CHECK_THROWS_AS(hostpath::toMatrix(q, m), InvalidArgument);
    std::vector<Quat> two(2);
    CHECK_THROWS_AS(hostpath::multiply(two, q, out), InvalidArgument);
}
