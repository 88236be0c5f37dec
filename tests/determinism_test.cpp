// Determinism: every operation family gives bitwise identical output for identical
// input across runs (the same Context twice, a second Context) and across the ways a call is cut
// and fed: a 4 KiB binding limit (many dispatches), a 64 KiB submit budget (many batches), host
// import off (copies), staging copies. Thread counts: tests/concurrency_test.cpp. The one
// exception (one-problem reductions under bindings or batches of fewer than 1024 items, a test
// knob only) is explained below and in docs/design/reliability.md.
#include <catch2/catch.hpp>

#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "quatvk/align.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/slerp.hpp"
#include "support.hpp"

using namespace quatvk;

namespace {

template <class T> std::string bytes(const std::vector<T>& v) {
    return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}
std::string bytes(const AlignResult& r) {
    std::string s;
    auto add = [&s](const void* p, std::size_t n) { s.append(static_cast<const char*>(p), n); };
    add(&r.q, sizeof r.q);
    add(&r.matrix, sizeof r.matrix);
    add(&r.translation, sizeof r.translation);
    add(&r.scale, sizeof r.scale);
    add(&r.rmsd, sizeof r.rmsd);
    add(r.eigenvalues, sizeof r.eigenvalues);
    add(&r.weight, sizeof r.weight);
    add(&r.flags, sizeof r.flags);
    return s;
}
std::string bytes(const MeanResult& r) {
    std::string s;
    auto add = [&s](const void* p, std::size_t n) { s.append(static_cast<const char*>(p), n); };
    add(&r.q, sizeof r.q);
    add(r.eigenvalues, sizeof r.eigenvalues);
    add(&r.weight, sizeof r.weight);
    add(&r.flags, sizeof r.flags);
    return s;
}
std::string bytes(const std::vector<AlignResult>& v) {
    std::string s;
    for (auto& r : v) s += bytes(r);
    return s;
}
std::string bytes(const std::vector<MeanResult>& v) {
    std::string s;
    for (auto& r : v) s += bytes(r);
    return s;
}

struct Data {
    std::vector<Quat> q, q1, qc;  // qc: a noisy cluster (a well-conditioned mean)
    std::vector<Vec3> v, a, b;
    std::vector<Mat3> m;
    std::vector<AxisAngle> aa;
    std::vector<float> t, w;
    std::vector<double> keyTimes, queryTimes;
    std::vector<Quat> keys;
    std::vector<std::uint32_t> keyOff{0}, queryOff{0}, groups{0}, meanGroups{0};
};

Data make() {
    Data d;
    const std::size_t n = 100003;  // not a multiple of anything
    d.q = quatvk_test::randomQuats(n, 31);
    d.q1 = quatvk_test::randomQuats(n, 32);
    std::mt19937 rng(33);
    std::uniform_real_distribution<float> u(-1, 1), u01(0, 1);
    for (std::size_t i = 0; i < n; ++i) {
        d.v.push_back({u(rng) * 3, u(rng) * 3, u(rng) * 3});
        d.t.push_back(i % 10 == 0 ? 1.5f * u(rng) : u01(rng));  // some extrapolation
        d.w.push_back(0.1f + u01(rng));
        d.aa.push_back({u(rng), u(rng), u(rng), 4 * u(rng)});
        d.a.push_back({u(rng) * 10 + 3, u(rng) * 5, u(rng) * 2 - 7});
        const Vec3& p = d.a.back();
        d.b.push_back({-p.y + 0.01f * u(rng), p.x + 1, p.z + 0.01f * u(rng)});
    }
    {
        std::normal_distribution<double> g(0, 0.4);
        Quatd c = quatvk_test::axisAngle(1, -2, 0.5, 1.1);
        for (std::size_t i = 0; i < n; ++i) {
            double s = (rng() & 1) ? -1 : 1;
            Quatd e{c.x + 0.3 * g(rng), c.y + 0.3 * g(rng), c.z + 0.3 * g(rng), c.w + 0.3 * g(rng)};
            d.qc.push_back({float(s * e.x), float(s * e.y), float(s * e.z), float(s * e.w)});
        }
    }
    d.m.resize(n);
    cpu::toMatrix<float>(d.q, d.m);
    auto kq = quatvk_test::randomQuats(300 * 12, 34);
    for (std::size_t j = 0; j < 300; ++j) {
        for (int k = 0; k < 12; ++k) {
            d.keyTimes.push_back(double(k) + 0.25 * double(j % 4));
            d.keys.push_back(kq[j * 12 + std::size_t(k)]);
        }
        d.keyOff.push_back(std::uint32_t(d.keys.size()));
        for (int k = 0; k < 50; ++k) d.queryTimes.push_back(0.25 * double(j % 4) + 11 * double(u01(rng)));
        d.queryOff.push_back(std::uint32_t(d.queryTimes.size()));
    }
    while (d.groups.back() < n)
        d.groups.push_back(std::min<std::uint32_t>(std::uint32_t(n), d.groups.back() + rng() % 300));
    d.groups.back() = std::uint32_t(n);
    while (d.meanGroups.back() < n)
        d.meanGroups.push_back(std::min<std::uint32_t>(std::uint32_t(n), d.meanGroups.back() + rng() % 6000));
    return d;
}

/// Every operation's output bytes, by family.
std::vector<std::pair<std::string, std::string>> runAll(Context& c, const Data& d) {
    const std::size_t n = d.q.size();
    std::vector<std::pair<std::string, std::string>> out;
    {
        std::vector<Quat> o(n), o2(n), o3(n), o4(n), o5(n), o6(n), o7(n);
        std::vector<Mat3> m(n);
        std::vector<Vec3> r(n), e(n), p(n);
        std::vector<AxisAngle> aa(n);
        std::vector<std::uint8_t> g(n);
        gpu::normalize(c, d.q, o);
        gpu::inverse(c, d.q, o2);
        gpu::multiply(c, d.q, d.q1, o3);
        gpu::rotate(c, d.q, d.v, p);
        gpu::toMatrix(c, d.q, m);
        gpu::fromMatrix(c, d.m, o4);
        gpu::toRotvec(c, d.q, r);
        gpu::fromRotvec(c, d.v, o5);
        gpu::toAxisAngle(c, d.q, aa);
        gpu::fromAxisAngle(c, d.aa, o6);
        gpu::toEuler(c, d.q, EulerSeq::parse("XYZ"), e, g);
        gpu::fromEuler(c, d.v, EulerSeq::parse("zxz"), o7);
        out.push_back({"conversions and algebra", bytes(o) + bytes(o2) + bytes(o3) + bytes(p) + bytes(m) + bytes(o4) +
                                                      bytes(r) + bytes(o5) + bytes(aa) + bytes(o6) + bytes(e) +
                                                      bytes(g) + bytes(o7)});
    }
    {
        std::vector<Quat> s(n), l(n), one(n);
        gpu::slerp(c, d.q, d.q1, d.t, s);
        gpu::nlerp(c, d.q, d.q1, d.t, l);
        gpu::slerp(c, std::span(d.q).first(1), std::span(d.q1).first(1), d.t, one);
        out.push_back({"slerp/nlerp", bytes(s) + bytes(l) + bytes(one)});
    }
    {
        std::vector<Quat> o(d.queryTimes.size());
        gpu::sampleTracks(c, KeyframeTracks{d.keyOff, d.keyTimes, d.keys}, d.queryOff, d.queryTimes, o);
        out.push_back({"sampleTracks", bytes(o)});
    }
    out.push_back(
        {"align (one problem)", bytes(gpu::align(c, d.a, d.b)) + bytes(gpu::align(c, d.a, d.b, d.w, {true, true}))});
    {
        std::vector<AlignResult> g(d.groups.size() - 1);
        gpu::alignGroups(c, d.a, d.b, d.groups, g, d.w);
        out.push_back({"alignGroups", bytes(g)});
    }
    out.push_back({"mean (one problem)", bytes(gpu::mean(c, d.qc)) + bytes(gpu::mean(c, d.qc, d.w))});
    {
        std::vector<MeanResult> g(d.meanGroups.size() - 1);
        gpu::meanGroups(c, d.qc, d.meanGroups, g, d.w);
        out.push_back({"meanGroups (groups of up to 6000: those above 4096 reduced as one problem)", bytes(g)});
    }
    return out;
}

}  // namespace

TEST_CASE("determinism: every operation bitwise identical across runs, chunk sizes, batches, import and staging",
          "[gpu][determinism]") {
    const Data d = make();
    auto& ctx = quatvk_test::gpu();
    const auto ref = runAll(ctx, d);
    struct Variant {
        const char* name;
        ContextOptions options;
    };
    std::vector<Variant> variants;
    variants.push_back({"second Context", {}});
    {
        ContextOptions o;
        o.maxBindingBytes = 4096;
        variants.push_back({"4 KiB bindings", o});
    }
    {
        ContextOptions o;
        o.maxBatchBytes = 64 << 10;
        variants.push_back({"64 KiB batches", o});
    }
    {
        ContextOptions o;  // many chunks and batches, each a multiple of 1024 items
        o.maxBindingBytes = 1 << 20;
        o.maxBatchBytes = 4 << 20;
        variants.push_back({"1 MiB bindings, 4 MiB batches", o});
    }
    {
        ContextOptions o;
        o.noHostImport = true;
        variants.push_back({"no host import", o});
    }
    {
        ContextOptions o;
        o.forceStaging = true;
        variants.push_back({"staging", o});
    }
    const auto again = runAll(ctx, d);
    for (std::size_t f = 0; f < ref.size(); ++f) {
        INFO(ref[f].first << ": same Context, second run");
        CHECK(again[f].second == ref[f].second);
    }
    for (auto& v : variants) {
        Context c = quatvk_test::makeContext(v.options);
        const auto got = runAll(c, d);
        for (std::size_t f = 0; f < ref.size(); ++f) {
            INFO(ref[f].first << ": " << v.name);
            // The one exception: one-problem reductions (and groups reduced as one) sum 1024 items
            // per float32 partial from each chunk's start. Chunks are cut in units of 65,536 items
            // unless a binding or a batch holds fewer, which only these two test knobs do here
            // (4 KiB = 341 points, 64 KiB = ~2,300): the partials then differ in rounding (checked
            // within tolerance below, and bitwise with 1 MiB / 4 MiB limits above).
            const bool tiny = v.options.maxBindingBytes == 4096 || v.options.maxBatchBytes == (64 << 10);
            const bool oneProblem = ref[f].first.rfind("align (one", 0) == 0 || ref[f].first.rfind("mean", 0) == 0;
            if (tiny && oneProblem) continue;
            CHECK(got[f].second == ref[f].second);
        }
        if (v.options.maxBindingBytes == 4096 || v.options.maxBatchBytes == (64 << 10)) {
            INFO(v.name << ": one-problem reductions within tolerance");
            AlignResult x = gpu::align(ctx, d.a, d.b), y = gpu::align(c, d.a, d.b);
            CHECK(x.flags == y.flags);
            CHECK(quatvk_test::rotationDistance(x.q, y.q) <= 1e-6);
            MeanResult mx = gpu::mean(ctx, d.qc, d.w), my = gpu::mean(c, d.qc, d.w);
            CHECK(mx.flags == my.flags);
            CHECK(quatvk_test::rotationDistance(mx.q, my.q) <= 1e-6);
            std::vector<MeanResult> gx(d.meanGroups.size() - 1), gy(gx.size());
            gpu::meanGroups(ctx, d.qc, d.meanGroups, gx, d.w);
            gpu::meanGroups(c, d.qc, d.meanGroups, gy, d.w);
            for (std::size_t g = 0; g < gx.size(); ++g) CHECK(quatvk_test::rotationDistance(gx[g].q, gy[g].q) <= 1e-6);
        }
    }
}
