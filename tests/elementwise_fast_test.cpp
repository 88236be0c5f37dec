// The element-wise kernels' two variants (docs/design/elementwise.md): the fast one (ShaderId::convert_<op>,
// texel-buffer loads) and the plain one (convert_<op>_plain, storage buffers only) must
// give the same bytes for every operation, at sizes around the 4-item groups (tails), across chunk
// boundaries (a small binding limit), with broadcast inputs, NaN inputs, staging copies and with
// host import off. The plain variant is forced by clearing Context::Impl::shaderInt64 or
// Context::Impl::scalarBlockLayout (the device capabilities the host checks to pick the fast one).
// Every result is also checked against the CPU reference, and outputs are pre-filled with a
// sentinel so an item the kernels never wrote shows.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "ops/elementwise.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/ops.hpp"
#include "support.hpp"

using namespace quatvk;

namespace {

constexpr std::uint32_t kSentinel = 0x7fbadbadu;  // a NaN pattern no kernel writes

template <class T> std::vector<T> sentinel(std::size_t n) {
    std::vector<T> v(n);
    std::vector<std::uint32_t> w(n * sizeof(T) / 4, kSentinel);
    if (n) std::memcpy(v.data(), w.data(), n * sizeof(T));
    return v;
}
template <class T> std::string bytes(const std::vector<T>& v) {
    return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}
/// Whether any 4-byte word of v still holds the sentinel.
template <class T> bool unwritten(const std::vector<T>& v) {
    std::vector<std::uint32_t> w(v.size() * sizeof(T) / 4);
    if (!w.empty()) std::memcpy(w.data(), v.data(), w.size() * 4);
    for (auto x : w)
        if (x == kSentinel) return true;
    return false;
}

struct Inputs {
    std::vector<Quat> q, q2;
    std::vector<Vec3> p, rv, eu;
    std::vector<Mat3> m;
    std::vector<AxisAngle> aa;
    std::vector<bool> nan;  ///< items with a NaN planted in every input
};

Inputs makeInputs(std::size_t n, bool withNaN, unsigned seed) {
    Inputs in;
    in.q = quatvk_test::randomQuats(n, seed);
    in.q2 = quatvk_test::randomQuats(n, seed + 1);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-3.0f, 3.0f);
    for (std::size_t i = 0; i < n; ++i) {
        in.q[i] = {in.q[i].x * 1.5f, in.q[i].y * 1.5f, in.q[i].z * 1.5f, in.q[i].w * 1.5f};  // not unit
        in.p.push_back({u(rng) * 10, u(rng), u(rng)});
        in.rv.push_back({u(rng), u(rng), u(rng)});
        in.eu.push_back({u(rng), u(rng) * 0.5f, u(rng)});
        in.aa.push_back({u(rng), u(rng), u(rng), u(rng)});
    }
    in.m.resize(n);
    cpu::toMatrix<float>(in.q2, in.m);
    in.nan.assign(n, false);
    if (withNaN)
        for (std::size_t i = 0; i < n; i += 3) {
            in.nan[i] = true;
            const float x = std::numeric_limits<float>::quiet_NaN();
            in.q[i].y = x;
            in.q2[i].w = x;
            in.p[i].z = x;
            in.rv[i].x = x;
            in.eu[i].y = x;
            in.m[i].m[4] = x;
            in.aa[i].angle = x;
        }
    return in;
}

/// One operation run on a context: its result bytes (every output), and a check against the CPU.
struct Op {
    const char* name;
    std::function<std::string(Context&, const Inputs&, bool broadcast)> gpu;
};

double maxDiff(const float* a, const float* b, std::size_t count, std::size_t stride, const std::vector<bool>& skip) {
    double d = 0;
    for (std::size_t i = 0; i < count; ++i) {
        if (skip[i / stride]) continue;
        d = std::max(d, double(std::fabs(a[i] - b[i])));
    }
    return d;
}

template <class T> const float* fl(const std::vector<T>& v) { return reinterpret_cast<const float*>(v.data()); }

/// Runs f(ctx, out) with out pre-filled with the sentinel, checks that every item was written
/// and that the result is within tol of the CPU's (NaN items: non-finite).
template <class Out, class Gpu, class Cpu>
std::string check(Context& ctx, std::size_t n, const std::vector<bool>& nan, Gpu gpu, Cpu cpuRef, double tol) {
    std::vector<Out> out = sentinel<Out>(n), ref(n);
    gpu(ctx, out);
    cpuRef(ref);
    CHECK_FALSE(unwritten(out));
    constexpr std::size_t k = sizeof(Out) / 4;
    CHECK(maxDiff(fl(out), fl(ref), n * k, k, nan) <= tol);
    for (std::size_t i = 0; i < n; ++i)
        if (nan[i]) {
            bool finite = true;
            for (std::size_t e = 0; e < k; ++e) finite = finite && std::isfinite(fl(out)[i * k + e]);
            CHECK_FALSE(finite);
        }
    return bytes(out);
}

std::vector<Op> allOps() {
    const EulerSeq seq = EulerSeq::parse("ZXY");
    std::vector<Op> ops;
    auto quatUnary = [&ops](const char* name, auto g, auto c) {
        ops.push_back({name, [g, c](Context& ctx, const Inputs& in, bool) {
                           return check<Quat>(
                               ctx, in.q.size(), in.nan, [&](Context& x, std::vector<Quat>& o) { g(x, in.q, o); },
                               [&](std::vector<Quat>& o) { c(in.q, o); }, 2e-6);
                       }});
    };
    quatUnary(
        "normalize", [](Context& x, auto& q, auto& o) { gpu::normalize(x, q, o); },
        [](auto& q, auto& o) { cpu::normalize<float>(q, o); });
    quatUnary(
        "conjugate", [](Context& x, auto& q, auto& o) { gpu::conjugate(x, q, o); },
        [](auto& q, auto& o) { cpu::conjugate<float>(q, o); });
    quatUnary(
        "inverse", [](Context& x, auto& q, auto& o) { gpu::inverse(x, q, o); },
        [](auto& q, auto& o) { cpu::inverse<float>(q, o); });
    ops.push_back(
        {"multiply", [](Context& ctx, const Inputs& in, bool bc) {
             const std::size_t n = in.q.size();
             std::string r;
             // both per item; with broadcast: a broadcast, then b broadcast
             std::span<const Quat> a = in.q, b = in.q2;
             r += check<Quat>(
                 ctx, n, in.nan, [&](Context& x, std::vector<Quat>& o) { gpu::multiply(x, a, b, o); },
                 [&](std::vector<Quat>& o) { cpu::multiply<float>(a, b, o); }, 1e-5);
             if (bc && n > 0) {
                 std::vector<bool> nb = in.nan;
                 for (std::size_t i = 0; i < n; ++i) nb[i] = in.nan[i] || in.nan[0];
                 r += check<Quat>(
                     ctx, n, nb, [&](Context& x, std::vector<Quat>& o) { gpu::multiply(x, a.first(1), b, o); },
                     [&](std::vector<Quat>& o) {
                         std::vector<Quat> aa(n, a[0]);
                         cpu::multiply<float>(aa, b, o);
                     },
                     1e-5);
                 r += check<Quat>(
                     ctx, n, nb, [&](Context& x, std::vector<Quat>& o) { gpu::multiply(x, a, b.first(1), o); },
                     [&](std::vector<Quat>& o) {
                         std::vector<Quat> bb(n, b[0]);
                         cpu::multiply<float>(a, bb, o);
                     },
                     1e-5);
             }
             return r;
         }});
    ops.push_back({"rotate", [](Context& ctx, const Inputs& in, bool bc) {
                       const std::size_t n = in.q.size();
                       std::string r = check<Vec3>(
                           ctx, n, in.nan, [&](Context& x, std::vector<Vec3>& o) { gpu::rotate(x, in.q, in.p, o); },
                           [&](std::vector<Vec3>& o) { cpu::rotate<float>(in.q, in.p, o); }, 5e-5);
                       if (bc && n > 0) {
                           std::vector<bool> nb = in.nan;
                           for (std::size_t i = 0; i < n; ++i) nb[i] = in.nan[i] || in.nan[0];
                           r += check<Vec3>(
                               ctx, n, nb,
                               [&](Context& x, std::vector<Vec3>& o) {
                                   gpu::rotate(x, std::span<const Quat>(in.q).first(1), in.p, o);
                               },
                               [&](std::vector<Vec3>& o) {
                                   std::vector<Quat> qq(n, in.q[0]);
                                   cpu::rotate<float>(qq, in.p, o);
                               },
                               5e-5);
                       }
                       return r;
                   }});
    ops.push_back({"toMatrix", [](Context& ctx, const Inputs& in, bool) {
                       return check<Mat3>(
                           ctx, in.q.size(), in.nan,
                           [&](Context& x, std::vector<Mat3>& o) { gpu::toMatrix(x, in.q, o); },
                           [&](std::vector<Mat3>& o) { cpu::toMatrix<float>(in.q, o); }, 2e-6);
                   }});
    ops.push_back({"fromMatrix", [](Context& ctx, const Inputs& in, bool) {
                       // sign-canonical on both sides (w >= 0)
                       return check<Quat>(
                           ctx, in.q.size(), in.nan,
                           [&](Context& x, std::vector<Quat>& o) { gpu::fromMatrix(x, in.m, o); },
                           [&](std::vector<Quat>& o) { cpu::fromMatrix<float>(in.m, o); }, 2e-6);
                   }});
    ops.push_back({"toRotvec", [](Context& ctx, const Inputs& in, bool) {
                       return check<Vec3>(
                           ctx, in.q.size(), in.nan,
                           [&](Context& x, std::vector<Vec3>& o) { gpu::toRotvec(x, in.q, o); },
                           [&](std::vector<Vec3>& o) { cpu::toRotvec<float>(in.q, o); }, 1e-5);
                   }});
    ops.push_back({"fromRotvec", [](Context& ctx, const Inputs& in, bool) {
                       return check<Quat>(
                           ctx, in.q.size(), in.nan,
                           [&](Context& x, std::vector<Quat>& o) { gpu::fromRotvec(x, in.rv, o); },
                           [&](std::vector<Quat>& o) { cpu::fromRotvec<float>(in.rv, o); }, 2e-6);
                   }});
    ops.push_back({"toAxisAngle", [](Context& ctx, const Inputs& in, bool) {
                       return check<AxisAngle>(
                           ctx, in.q.size(), in.nan,
                           [&](Context& x, std::vector<AxisAngle>& o) { gpu::toAxisAngle(x, in.q, o); },
                           [&](std::vector<AxisAngle>& o) { cpu::toAxisAngle<float>(in.q, o); }, 1e-5);
                   }});
    ops.push_back({"fromAxisAngle", [](Context& ctx, const Inputs& in, bool) {
                       return check<Quat>(
                           ctx, in.q.size(), in.nan,
                           [&](Context& x, std::vector<Quat>& o) { gpu::fromAxisAngle(x, in.aa, o); },
                           [&](std::vector<Quat>& o) { cpu::fromAxisAngle<float>(in.aa, o); }, 2e-6);
                   }});
    ops.push_back({"toEuler", [seq](Context& ctx, const Inputs& in, bool) {
                       const std::size_t n = in.q.size();
                       std::vector<std::uint8_t> g(n, 0xee), gc(n);
                       std::string r = check<Vec3>(
                           ctx, n, in.nan, [&](Context& x, std::vector<Vec3>& o) { gpu::toEuler(x, in.q, seq, o, g); },
                           [&](std::vector<Vec3>& o) { cpu::toEuler<float>(in.q, seq, o, gc); }, 2e-5);
                       for (std::size_t i = 0; i < n; ++i) CHECK(int(g[i]) == (in.nan[i] ? 0 : int(gc[i])));
                       // without gimbal flags: the same angles
                       std::vector<Vec3> a2(n);
                       gpu::toEuler(ctx, in.q, seq, a2, {});
                       CHECK(bytes(a2) == r);
                       return r + bytes(g);
                   }});
    ops.push_back({"fromEuler", [seq](Context& ctx, const Inputs& in, bool) {
                       return check<Quat>(
                           ctx, in.q.size(), in.nan,
                           [&](Context& x, std::vector<Quat>& o) { gpu::fromEuler(x, in.eu, seq, o); },
                           [&](std::vector<Quat>& o) { cpu::fromEuler<float>(in.eu, seq, o); }, 2e-6);
                   }});
    return ops;
}

}  // namespace

TEST_CASE(
    "element-wise: fast and plain kernels bitwise equal, every op, tails, chunks, broadcast, NaN, staging, no import",
    "[gpu][convert][fastpath]") {
    ContextOptions o;
    Context direct = quatvk_test::makeContext(o);
    quatvk::detail::implOf(direct).tuning.importMinBytes = 0;  // import (inputs and outputs) even a few bytes
    ContextOptions so;
    so.maxBindingBytes = 2048;  // chunk boundaries at a few dozen items (Mat3: 48 per chunk)
    so.maxBatchBytes = 16384;   // and several batches
    Context small = quatvk_test::makeContext(so);
    quatvk::detail::implOf(small).tuning.importMinBytes = 0;
    ContextOptions st;
    st.forceStaging = true;
    Context staged = quatvk_test::makeContext(st);
    ContextOptions ni;
    ni.noHostImport = true;
    Context noImport = quatvk_test::makeContext(ni);
    struct Ctx {
        const char* name;
        Context* ctx;
    };
    const Ctx contexts[] = {
        {"direct", &direct}, {"small chunks", &small}, {"staging", &staged}, {"no import", &noImport}};
    const bool haveFast = ops::elementwiseFast(quatvk::detail::implOf(direct));
    const bool haveInt64 = quatvk::detail::implOf(direct).dev.shaderInt64,
               haveScalar = quatvk::detail::implOf(direct).dev.scalarBlockLayout;
    if (direct.device().type == "cpu") REQUIRE(haveFast);  // lavapipe: both variants are tested
    if (!haveFast) WARN("device without shaderInt64 or scalar block layout: only the plain variant runs here");

    const std::uint64_t outImports0 = quatvk::detail::implOf(direct).counters.outputImports;
    const auto ops = allOps();
    for (std::size_t n : {0u, 1u, 3u, 4u, 5u, 63u, 257u, 1001u})
        for (bool withNaN : {false, true}) {
            const Inputs in = makeInputs(n, withNaN, unsigned(n) * 7 + 1);
            for (const Op& op : ops) {
                std::string reference;
                for (const Ctx& c : contexts)
                    // plain 0: fast; 1: plain (no shaderInt64); 2: plain (shaderInt64 without scalar block layout)
                    for (int plain = 0; plain < (haveFast ? 3 : 1); ++plain) {
                        INFO(op.name << " n " << n << (withNaN ? " with NaN" : "") << ", " << c.name << ", "
                                     << (plain || !haveFast ? "plain" : "fast")
                                     << (plain == 2 ? " (no scalar layout)" : ""));
                        quatvk::detail::implOf(*c.ctx).dev.shaderInt64 = haveFast && plain != 1;
                        quatvk::detail::implOf(*c.ctx).dev.scalarBlockLayout = haveFast && plain != 2;
                        REQUIRE(ops::elementwiseFast(quatvk::detail::implOf(*c.ctx)) == (haveFast && !plain));
                        const std::string r = op.gpu(*c.ctx, in, true);
                        quatvk::detail::implOf(*c.ctx).dev.shaderInt64 = haveInt64;
                        quatvk::detail::implOf(*c.ctx).dev.scalarBlockLayout = haveScalar;
                        if (reference.empty()) reference = r;
                        CHECK((r == reference));
                    }
            }
        }
    // Results went straight into the callers' arrays where the device imports host memory.
    if (quatvk::detail::implOf(direct).dev.hostImport)
        CHECK(quatvk::detail::implOf(direct).counters.outputImports > outImports0);
    CHECK(quatvk::detail::implOf(noImport).counters.outputImports == 0u);
    CHECK(quatvk::detail::implOf(staged).counters.outputImports == 0u);
}

TEST_CASE("element-wise: in-place output into the caller's array, and aliasing input and output",
          "[gpu][convert][fastpath]") {
    Context& ctx = quatvk_test::gpu();
    const std::size_t n = 100003;  // above the import threshold; a tail of 3
    std::vector<Quat> q = quatvk_test::randomQuats(n, 5), ref(n);
    for (auto& e : q) e = {e.x * 2, e.y * 2, e.z * 2, e.w * 2};
    cpu::normalize<float>(q, ref);
    std::vector<Quat> out = sentinel<Quat>(n), alias = q;
    const std::uint64_t imports0 = quatvk::detail::implOf(ctx).counters.outputImports;
    gpu::normalize(ctx, q, out);
    CHECK_FALSE(unwritten(out));
    if (quatvk::detail::implOf(ctx).dev.hostImport)
        CHECK(quatvk::detail::implOf(ctx).counters.outputImports == imports0 + 1);
    gpu::normalize(ctx, alias, alias);  // the same array as input and output
    CHECK(bytes(alias) == bytes(out));
    CHECK(maxDiff(fl(out), fl(ref), 4 * n, 4, std::vector<bool>(n, false)) <= 2e-6);
}
