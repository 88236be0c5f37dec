// Zero-copy inputs (VK_EXT_external_memory_host): on direct-mapped devices the reductions of
// align/alignGroups/mean/meanGroups, SLERP/NLERP pairs and the element-wise operations read the
// caller's own pages instead of a copy. Results with the
// import on and off must be bitwise equal; misaligned spans fall back to the copy silently; tiny
// inputs inside one page, inputs across many pages and many batches; and the import must actually
// happen on lavapipe (counted on Context::Impl), so that this file fails if it silently never does.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <random>
#include <span>
#include <vector>

#include "ops/slerp_internal.hpp"
#include "quatvk/align.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/slerp.hpp"
#include "support.hpp"
#include "vk/vk.hpp"

using namespace quatvk;

namespace {

using quatvk_test::sameBits;

struct Points {
    std::vector<Vec3> a, b;
    std::vector<float> w;
};

/// n source points and their images under one rotation plus a translation and some noise.
Points makePoints(std::size_t n, unsigned seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0, 1);
    std::uniform_real_distribution<double> u(0.2, 2.0);
    Quatd q = quatvk_test::randomQuatsd(1, seed + 1)[0];
    Points p;
    for (std::size_t i = 0; i < n; ++i) {
        Vec3d a{3 + g(rng), -1 + 0.7 * g(rng), 2 + 0.4 * g(rng)};
        Quatd qq[1] = {q};
        Vec3d pp[1] = {a}, r[1];
        cpu::rotate<double>(qq, pp, r);
        p.a.push_back({float(a.x), float(a.y), float(a.z)});
        p.b.push_back({float(r[0].x + 0.5 + 0.01 * g(rng)), float(r[0].y - 2 + 0.01 * g(rng)),
                       float(r[0].z + 1 + 0.01 * g(rng))});
        p.w.push_back(float(u(rng)));
    }
    return p;
}

std::vector<Quat> makeQuats(std::size_t n, unsigned seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0, 0.3);
    Quatd c = quatvk_test::randomQuatsd(1, seed)[0];
    std::vector<Quat> q(n);
    for (auto& e : q) {
        double s = (rng() & 1) ? -1 : 1;
        e = {float(s * (c.x + g(rng))), float(s * (c.y + g(rng))), float(s * (c.z + g(rng))),
             float(s * (c.w + g(rng)))};
    }
    return q;
}

std::vector<std::uint32_t> raggedOffsets(std::size_t groups, std::uint32_t maxSize, unsigned seed) {
    std::mt19937 rng(seed);
    std::vector<std::uint32_t> off{0};
    for (std::size_t g = 0; g < groups; ++g) off.push_back(off.back() + std::uint32_t(rng() % (maxSize + 1)));
    return off;
}

/// Counts the imports and fallbacks of a context around a piece of work.
struct Counter {
    Context::Impl& impl;
    std::uint64_t imports0, fallbacks0;
    explicit Counter(Context& c)
        : impl(quatvk::detail::implOf(c)),
          imports0(impl.counters.hostImports),
          fallbacks0(impl.counters.hostImportFallbacks) {}
    std::uint64_t imports() const { return impl.counters.hostImports - imports0; }
    std::uint64_t fallbacks() const { return impl.counters.hostImportFallbacks - fallbacks0; }
};

bool isLavapipe(Context& c) { return c.device().type == "cpu"; }

ContextOptions noImport() {
    ContextOptions o;
    o.noHostImport = true;
    return o;
}

bool aligned(const void* p, std::uint64_t a) { return reinterpret_cast<std::uintptr_t>(p) % a == 0; }

}  // namespace

TEST_CASE("host import: on for direct devices that offer it, off by option and with staging", "[gpu][import]") {
    auto& ctx = quatvk_test::gpu();
    auto& m = quatvk::detail::implOf(ctx);
    if (isLavapipe(ctx)) {
        // lavapipe offers VK_EXT_external_memory_host: the zero-copy path must be live there.
        REQUIRE(m.dev.direct);
        REQUIRE(m.dev.hostImport);
    }
    if (m.dev.hostImport) {
        CHECK(m.dev.direct);
        CHECK(m.dev.importAlignment > 0);
        CHECK((m.dev.importAlignment & (m.dev.importAlignment - 1)) == 0);
    }
    Context off = quatvk_test::makeContext(noImport());
    CHECK_FALSE(quatvk::detail::implOf(off).dev.hostImport);
    ContextOptions so;
    so.forceStaging = true;
    Context staged = quatvk_test::makeContext(so);
    CHECK_FALSE(quatvk::detail::implOf(staged).dev.hostImport);
    // Nothing to import: the counters stay put and nothing fails.
    Points p = makePoints(70000, 3);
    Counter co(off), cs(staged);
    CHECK(sameBits(gpu::align(off, p.a, p.b, p.w), gpu::align(staged, p.a, p.b, p.w)));
    CHECK(co.imports() + co.fallbacks() + cs.imports() + cs.fallbacks() == 0);
}

TEST_CASE("host import: align, alignGroups, mean, meanGroups bitwise equal with the import on and off",
          "[gpu][import]") {
    auto& on = quatvk_test::gpu();
    Context off = quatvk_test::makeContext(noImport());
    const bool expectImport = quatvk::detail::implOf(on).dev.hostImport;
    if (isLavapipe(on)) REQUIRE(expectImport);
    Counter con(on), coff(off);

    Points p = makePoints(200003, 11);  // 2.4 MB per coordinate stream: hundreds of pages
    for (int variant = 0; variant < 4; ++variant) {
        INFO("variant " << variant);
        std::span<const float> w = variant & 1 ? std::span<const float>(p.w) : std::span<const float>();
        AlignOptions o{(variant & 2) != 0, true};
        Counter c(on);
        AlignResult x = gpu::align(on, p.a, p.b, w, o), y = gpu::align(off, p.a, p.b, w, o);
        CHECK(sameBits(x, y));
        CHECK(x.flags == 0);
        CHECK(quatvk_test::rotationDistance(x.q, cpu::align<float>(p.a, p.b, w, o).q) < 2e-6);
        // Both passes (sums, residuals) read every stream in place.
        if (expectImport) CHECK(c.imports() >= (w.empty() ? 4u : 6u));
        CHECK(c.fallbacks() == 0);
    }

    std::vector<std::uint32_t> off1 = raggedOffsets(20000, 20, 5);  // ~200k points in ragged groups
    const std::size_t P = off1.back();
    const std::size_t G = off1.size() - 1;
    Points pg = makePoints(P, 12);
    for (int weighted = 0; weighted < 2; ++weighted) {
        INFO("groups, weighted " << weighted);
        std::span<const float> w = weighted ? std::span<const float>(pg.w) : std::span<const float>();
        std::vector<AlignResult> x(G), y(G);
        Counter c(on);
        gpu::alignGroups(on, pg.a, pg.b, off1, x, w);
        gpu::alignGroups(off, pg.a, pg.b, off1, y, w);
        std::size_t differ = 0;
        for (std::size_t g = 0; g < G; ++g) differ += !sameBits(x[g], y[g]);
        CHECK(differ == 0);
        if (expectImport) CHECK(c.imports() >= 4u);
        CHECK(c.fallbacks() == 0);
    }

    std::vector<Quat> q = makeQuats(150001, 13);
    for (int weighted = 0; weighted < 2; ++weighted) {
        INFO("mean, weighted " << weighted);
        std::span<const float> w = weighted ? std::span<const float>(p.w).first(q.size()) : std::span<const float>();
        Counter c(on);
        MeanResult x = gpu::mean(on, q, w), y = gpu::mean(off, q, w);
        CHECK(sameBits(x, y));
        CHECK(quatvk_test::rotationDistance(x.q, cpu::mean<float>(q, w).q) < 2e-6);
        std::vector<std::uint32_t> offq = raggedOffsets(15000, 19, 7);
        offq.back() = std::uint32_t(q.size());  // the last group takes the rest
        std::vector<MeanResult> gx(offq.size() - 1), gy(offq.size() - 1);
        gpu::meanGroups(on, q, offq, gx, w);
        gpu::meanGroups(off, q, offq, gy, w);
        std::size_t differ = 0;
        for (std::size_t g = 0; g < gx.size(); ++g) differ += !sameBits(gx[g], gy[g]);
        CHECK(differ == 0);
        if (expectImport) CHECK(c.imports() >= (weighted ? 4u : 2u));
        CHECK(c.fallbacks() == 0);
    }
    CHECK(coff.imports() + coff.fallbacks() == 0);
    if (expectImport) CHECK(con.imports() > 0);
}

TEST_CASE("host import: spans at odd elements (misaligned pointers) fall back or import, same results",
          "[gpu][import]") {
    auto& on = quatvk_test::gpu();
    Context off = quatvk_test::makeContext(noImport());
    const bool expectImport = quatvk::detail::implOf(on).dev.hostImport;
    const std::uint64_t align = quatvk::detail::implOf(on).tuning.limits.offsetAlignment;
    const std::size_t n = 60001;
    Points p = makePoints(n + 8, 21);
    std::vector<Vec3> bShifted{{0, 0, 0}};  // b[i + 1] = p.b[i]: b's spans start one element later
    bShifted.insert(bShifted.end(), p.b.begin(), p.b.end());
    std::size_t importedCalls = 0, fallbackCalls = 0;
    for (std::size_t k : {0u, 1u, 2u, 3u, 4u, 5u}) {
        for (int weighted = 0; weighted < 2; ++weighted) {
            INFO("first element " << k << " weighted " << weighted);
            std::span<const Vec3> a = std::span<const Vec3>(p.a).subspan(k, n),
                                  b = std::span<const Vec3>(bShifted).subspan(k + 1, n);
            std::span<const float> w = weighted ? std::span<const float>(p.w).subspan(k, n) : std::span<const float>();
            // The same values in fresh, aligned vectors: where the data lie must not matter.
            std::vector<Vec3> ac(a.begin(), a.end()), bc(b.begin(), b.end());
            std::vector<float> wc(w.begin(), w.end());
            Counter c(on);
            AlignResult x = gpu::align(on, a, b, w);
            const std::uint64_t imp = c.imports(), fb = c.fallbacks();
            AlignResult y = gpu::align(off, a, b, w), z = gpu::align(off, ac, bc, wc);
            CHECK(sameBits(x, y));
            CHECK(sameBits(x, z));
            CHECK(quatvk_test::rotationDistance(x.q, cpu::align<float>(a, b, w).q) < 2e-6);
            bool allAligned =
                aligned(a.data(), align) && aligned(b.data(), align) && (w.empty() || aligned(w.data(), align));
            if (expectImport) {
                if (allAligned) CHECK(fb == 0);
                else CHECK(fb > 0);                        // at least one stream copied
                CHECK(imp + fb >= (w.empty() ? 4u : 6u));  // every stream of both passes tried
                importedCalls += imp > 0;
                fallbackCalls += fb > 0;
            }
        }
    }
    // Quaternions are 16 bytes: q.data() + 1 stays aligned (imported at a non-zero offset in its
    // page); weights at an odd element are 4 bytes off and are copied.
    std::vector<Quat> q = makeQuats(n + 4, 22);
    for (std::size_t k : {0u, 1u, 3u}) {
        INFO("mean, first element " << k);
        std::span<const Quat> qs = std::span<const Quat>(q).subspan(k, n);
        std::span<const float> w = std::span<const float>(p.w).subspan(k, n);
        Counter c(on);
        MeanResult x = gpu::mean(on, qs, w);
        const std::uint64_t imp = c.imports(), fb = c.fallbacks();
        CHECK(sameBits(x, gpu::mean(off, qs, w)));
        std::vector<Quat> qc(qs.begin(), qs.end());
        std::vector<float> wc(w.begin(), w.end());
        CHECK(sameBits(x, gpu::mean(off, qc, wc)));
        if (expectImport) {
            CHECK(imp == std::uint64_t(aligned(qs.data(), align)) + std::uint64_t(aligned(w.data(), align)));
            CHECK(imp + fb == 2u);
        }
    }
    if (expectImport) {
        CHECK(importedCalls > 0);
        CHECK(fallbackCalls > 0);
    }
}

TEST_CASE("host import: tiny inputs inside one page, page-aligned ends, many pages in many batches", "[gpu][import]") {
    Context on = quatvk_test::makeContext({});
    Context off = quatvk_test::makeContext(noImport());
    quatvk::detail::implOf(on).tuning.importMinBytes = 0;  // import even a few bytes
    const bool expectImport = quatvk::detail::implOf(on).dev.hostImport;
    if (isLavapipe(on)) REQUIRE(expectImport);
    const std::uint64_t page = expectImport ? quatvk::detail::implOf(on).dev.importAlignment : 4096;
    const std::uint64_t align = quatvk::detail::implOf(on).tuning.limits.offsetAlignment;

    Points p = makePoints(3 * 4096, 31);
    auto addr = [](const void* x) { return reinterpret_cast<std::uintptr_t>(x); };
    // Start indices into p.a / p.b: (1) 5 points well inside one page, not at its start; (2) a
    // span starting exactly at a page; (3) a span ending exactly at a page end.
    auto findStart = [&](const std::vector<Vec3>& v, std::size_t count, int kind) {
        for (std::size_t i = 0; i + count <= v.size(); ++i) {
            std::uintptr_t s = addr(v.data() + i), e = s + count * sizeof(Vec3);
            if (s % align) continue;
            if (kind == 0 && s % page != 0 && s / page == (e - 1) / page && e % page != 0) return i;
            if (kind == 1 && s % page == 0) return i;
            if (kind == 2 && e % page == 0) return i;
        }
        FAIL("no suitable start found");
        return std::size_t(0);
    };
    for (int kind = 0; kind < 3; ++kind) {
        const std::size_t count = kind == 0 ? 5 : 1000;
        // b's span must lie on the same kind of page boundary: the images of a's points are copied
        // to a suitable place of a second array.
        std::vector<Vec3> bStore(p.b.size());
        std::size_t ia = findStart(p.a, count, kind), ib = findStart(bStore, count, kind);
        std::copy(p.b.begin() + std::ptrdiff_t(ia), p.b.begin() + std::ptrdiff_t(ia + count),
                  bStore.begin() + std::ptrdiff_t(ib));
        INFO("kind " << kind << " a[" << ia << "] b[" << ib << "]");
        std::span<const Vec3> a = std::span<const Vec3>(p.a).subspan(ia, count),
                              b = std::span<const Vec3>(bStore).subspan(ib, count);
        Counter c(on);
        AlignResult x = gpu::align(on, a, b);
        CHECK(sameBits(x, gpu::align(off, a, b)));
        CHECK(quatvk_test::rotationDistance(x.q, cpu::align<float>(a, b).q) < 2e-6);
        if (expectImport) {
            CHECK(c.imports() == 4u);  // two streams, two passes
            CHECK(c.fallbacks() == 0);
        }
    }
    {
        std::vector<Quat> q = makeQuats(3, 32);  // 48 bytes
        Counter c(on);
        MeanResult x = gpu::mean(on, q);
        CHECK(sameBits(x, gpu::mean(off, q)));
        CHECK(quatvk_test::rotationDistance(x.q, cpu::mean<float>(q).q) < 2e-6);
        if (expectImport) CHECK(c.imports() == (aligned(q.data(), align) ? 1u : 0u));
    }

    // Small bindings and batches: each of the many submits imports its own, unaligned slice of
    // the caller's pages (rounded out to whole pages, overlapping its neighbours').
    ContextOptions so;
    so.maxBindingBytes = 4096;
    so.maxBatchBytes = 65536;
    Context small = quatvk_test::makeContext(so);
    quatvk::detail::implOf(small).tuning.importMinBytes = 0;
    so.noHostImport = true;
    Context smallOff = quatvk_test::makeContext(so);
    Points big = makePoints(100000, 33);  // 1.2 MB per stream, 293 pages
    {
        Counter c(small);
        AlignResult x = gpu::align(small, big.a, big.b, big.w), y = gpu::align(smallOff, big.a, big.b, big.w);
        CHECK(sameBits(x, y));
        CHECK(quatvk_test::rotationDistance(x.q, cpu::align<float>(big.a, big.b, big.w).q) < 2e-6);
        if (expectImport) {
            CHECK(c.imports() >= 3u * 2u * 20u);  // three streams, two passes, dozens of batches
            CHECK(c.fallbacks() == 0);
        }
    }
    {
        std::vector<std::uint32_t> offs = raggedOffsets(9000, 21, 34);  // ~94,500 points, no group beyond a chunk
        const std::size_t np = offs.back();
        std::span<const Vec3> a = std::span<const Vec3>(big.a).first(np), b = std::span<const Vec3>(big.b).first(np);
        std::span<const float> w = std::span<const float>(big.w).first(np);
        std::vector<AlignResult> x(offs.size() - 1), y(offs.size() - 1);
        Counter c(small);
        gpu::alignGroups(small, a, b, offs, x, w);
        const std::uint64_t submitsOn = small.lastSubmits();
        gpu::alignGroups(smallOff, a, b, offs, y, w);
        const std::uint64_t submitsOff = smallOff.lastSubmits();
        // A group's sums do not depend on how the groups were cut into chunks and batches.
        std::size_t differ = 0;
        for (std::size_t g = 0; g < x.size(); ++g) differ += !sameBits(x[g], y[g]);
        CHECK(differ == 0);
        if (expectImport) {
            // Inputs read in place take none of the 64 KiB batch budget: far fewer batches, each
            // importing its three streams (two passes).
            INFO("submits with import " << submitsOn << ", without " << submitsOff);
            CHECK(submitsOn * 4 < submitsOff);
            CHECK(c.imports() >= 3u * 2u);
        }
        CHECK(c.fallbacks() == 0);
    }
    {
        std::vector<Quat> q = makeQuats(100000, 35);
        Counter c(small);
        MeanResult x = gpu::mean(small, q, big.w), y = gpu::mean(smallOff, q, big.w);
        CHECK(sameBits(x, y));
        if (expectImport) CHECK(c.imports() >= 2u * 20u);
    }
    CHECK(quatvk::detail::implOf(off).counters.hostImports == 0);
    CHECK(quatvk::detail::implOf(smallOff).counters.hostImports == 0);
}

template <class T> bool sameBytes(const std::vector<T>& x, const std::vector<T>& y) {
    return x.size() == y.size() && std::memcmp(x.data(), y.data(), x.size() * sizeof(T)) == 0;
}

TEST_CASE("host import: SLERP pairs and element-wise operations read the caller's arrays, same bits", "[gpu][import]") {
    auto& on = quatvk_test::gpu();
    Context off = quatvk_test::makeContext(noImport());
    ContextOptions so;
    so.maxBindingBytes = 4096;  // many dispatches and submits, each importing its own slice
    so.maxBatchBytes = 65536;
    Context small = quatvk_test::makeContext(so);
    quatvk::detail::implOf(small).tuning.importMinBytes = 0;  // its slices are below the default threshold
    const bool expectImport = quatvk::detail::implOf(on).dev.hostImport;
    if (isLavapipe(on)) REQUIRE(expectImport);
    const std::uint64_t align = quatvk::detail::implOf(on).tuning.limits.offsetAlignment;
    const std::size_t n = 50003;
    // Room for spans starting at element 0, 1 or 4.
    std::vector<Quat> q0 = quatvk_test::randomQuats(n + 4, 41), q1 = quatvk_test::randomQuats(n + 4, 42);
    std::vector<float> t(n + 4);
    std::mt19937 rng(43);
    for (auto& e : t) e = float(rng() % 1001) / 1000.0f;

    using quatvk::ops::SlerpPath;
    std::vector<SlerpPath> paths{SlerpPath::plain};
    if (quatvk::detail::implOf(on).dev.shaderInt64) paths.push_back(SlerpPath::fast);
    for (SlerpPath path : paths)
        for (int nl = 0; nl < 2; ++nl)
            for (std::size_t k : {0u, 1u}) {
                // k = 1: the quaternions stay 16-byte aligned (imported), t is 4 bytes off (copied).
                INFO("path " << int(path) << " nlerp " << nl << " first element " << k);
                std::span<const Quat> a = std::span<const Quat>(q0).subspan(k, n),
                                      b = std::span<const Quat>(q1).subspan(k, n);
                std::span<const float> tt = std::span<const float>(t).subspan(k, n);
                std::vector<Quat> x(n), y(n), z(n), xb(n), yb(n);
                Counter c(on), cs(small);
                gpu::SlerpWorkspace ws(on);
                quatvk::ops::slerpPairs(on, path, nl != 0, a, b, tt, x, &ws);
                const std::uint64_t imp = c.imports(), fb = c.fallbacks();
                quatvk::ops::slerpPairs(off, path, nl != 0, a, b, tt, y);
                quatvk::ops::slerpPairs(small, path, nl != 0, a, b, tt, z);
                CHECK(sameBytes(x, y));
                CHECK(sameBytes(x, z));
                // Broadcast q1 and t: copied (one element), q0 read in place.
                quatvk::ops::slerpPairs(on, path, nl != 0, a, b.first(1), tt.first(1), xb);
                quatvk::ops::slerpPairs(off, path, nl != 0, a, b.first(1), tt.first(1), yb);
                CHECK(sameBytes(xb, yb));
                double worst = 0;
                for (std::size_t i = 0; i < n; i += 7) {
                    Quatd r = nl ? cpu::nlerpOne(quatvk_test::toD(a[i]), quatvk_test::toD(b[i]), tt[i])
                                 : cpu::slerpOne(quatvk_test::toD(a[i]), quatvk_test::toD(b[i]), tt[i]);
                    worst = std::max({worst, std::abs(x[i].x - r.x), std::abs(x[i].y - r.y), std::abs(x[i].z - r.z),
                                      std::abs(x[i].w - r.w)});
                }
                CHECK(worst < 1e-6);
                if (expectImport) {
                    CHECK(imp == 2u + (aligned(tt.data(), align) ? 1u : 0u));
                    CHECK(fb == (aligned(tt.data(), align) ? 0u : 1u));
                    CHECK(cs.imports() >= 3u * 20u);  // small: each of the many submits imports q0, q1, t
                }
            }

    // Element-wise operations (runElementwise): quaternions and 12-byte points; points at an odd
    // element are 12 bytes off (copied), at a multiple of 4 elements aligned (imported).
    std::vector<Vec3> pts(n + 4);
    for (std::size_t i = 0; i < pts.size(); ++i) pts[i] = {float(i % 17) - 8, float(i % 5) * 0.5f, 1.0f + float(i % 3)};
    for (std::size_t k : {0u, 1u, 4u}) {
        INFO("element-wise, first element " << k);
        std::span<const Quat> a = std::span<const Quat>(q0).subspan(k, n);
        std::span<const Vec3> pp = std::span<const Vec3>(pts).subspan(k, n);
        std::vector<Mat3> mx(n), my(n), mz(n);
        std::vector<Vec3> rx(n), ry(n), rz(n);
        std::vector<Quat> fx(n), fy(n);
        Counter c(on), cs(small);
        gpu::toMatrix(on, a, mx);
        gpu::rotate(on, a, pp, rx);
        gpu::fromRotvec(on, pp, fx);
        const std::uint64_t imp = c.imports(), fb = c.fallbacks();
        gpu::toMatrix(off, a, my);
        gpu::rotate(off, a, pp, ry);
        gpu::fromRotvec(off, pp, fy);
        gpu::toMatrix(small, a, mz);
        gpu::rotate(small, a, pp, rz);
        CHECK(sameBytes(mx, my));
        CHECK(sameBytes(mx, mz));
        CHECK(sameBytes(rx, ry));
        CHECK(sameBytes(rx, rz));
        CHECK(sameBytes(fx, fy));
        std::vector<Mat3> mc(n);
        cpu::toMatrix<float>(a, mc);
        double worst = 0;
        for (std::size_t i = 0; i < n; ++i)
            for (int e = 0; e < 9; ++e) worst = std::max(worst, double(std::abs(mx[i].m[e] - mc[i].m[e])));
        CHECK(worst < 2e-6);
        if (expectImport) {
            const std::uint64_t pAligned = aligned(pp.data(), align) ? 1u : 0u;
            CHECK(imp == 2u + 2u * pAligned);  // q twice; the points twice where aligned
            CHECK(fb == 2u * (1u - pAligned));
            CHECK(cs.imports() >= 2u * 20u);
        }
    }
}

TEST_CASE("alignGroups: ragged groups read in place go in one batch and one dispatch", "[gpu][align]") {
    // 2000 groups of 3 to 1000 points (~1M points, 25 MB of input) under a 1 MiB batch budget: read
    // in place, the inputs take none of it (the partials and offsets do), so one submit and one
    // dispatch; copied, they need dozens. The bench runs the full 10^5 groups (5e7 points).
    ContextOptions o;
    o.maxBatchBytes = 1 << 20;
    Context on = quatvk_test::makeContext(o);
    o.noHostImport = true;
    Context off = quatvk_test::makeContext(o);
    std::mt19937 rng(3);
    std::vector<std::uint32_t> offs{0};
    for (int g = 0; g < 2000; ++g) offs.push_back(offs.back() + 3 + std::uint32_t(rng() % 998));
    Points p = makePoints(offs.back(), 35);
    std::vector<AlignResult> x(offs.size() - 1), y(offs.size() - 1);
    gpu::alignGroups(on, p.a, p.b, offs, x, p.w, {false, false});
    const std::uint64_t submitsOn = on.lastSubmits(), dispatchesOn = on.lastDispatches();
    gpu::alignGroups(off, p.a, p.b, offs, y, p.w, {false, false});
    INFO("with import: " << submitsOn << " submits, " << dispatchesOn << " dispatches; without: " << off.lastSubmits()
                         << ", " << off.lastDispatches());
    if (quatvk::detail::implOf(on).dev.hostImport) {
        CHECK(submitsOn == 1);
        CHECK(dispatchesOn == 1);
    }
    CHECK(off.lastSubmits() > 10);
    std::size_t differ = 0;
    for (std::size_t g = 0; g < x.size(); ++g) differ += !sameBits(x[g], y[g]);
    CHECK(differ == 0);
    // The rmsd pass: one more dispatch over the same batch plan.
    gpu::alignGroups(on, p.a, p.b, offs, x, p.w);
    if (quatvk::detail::implOf(on).dev.hostImport) CHECK(on.lastDispatches() == 2);
}
