// Finite float32 input of any size gives the rotation of that input on the GPU:
// quaternion components from 1e-30 to FLT_MAX (scaled before squaring), rotation-vector / Euler /
// axis-angle angles up to 1e10 rad and beyond (reduced on the host in double above 16 rad),
// axis-angle axes of length 1e-30 .. 3e38, points up to 1e38; every GPU result against the double
// CPU reference with the usual tolerances. Also the non-finite policy of the element-wise
// operations: a NaN or infinite input element gives a non-finite output element on both paths.
// The measured worst errors are printed (docs/design/reliability.md quotes them).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "quatvk/align.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/slerp.hpp"
#include "quatvk/tolerances.hpp"
#include "support.hpp"

using namespace quatvk;
using quatvk_test::toD;

namespace {

std::vector<Quatd> toDs(const std::vector<Quat>& q) {
    std::vector<Quatd> d;
    for (auto& x : q) d.push_back(toD(x));
    return d;
}
std::vector<Vec3d> toDs(const std::vector<Vec3>& v) {
    std::vector<Vec3d> d;
    for (auto& x : v) d.push_back({x.x, x.y, x.z});
    return d;
}

/// Unit quaternions scaled so that their largest component is `big`.
std::vector<Quat> scaledQuats(std::size_t n, double big, unsigned seed) {
    auto u = quatvk_test::randomQuatsd(n, seed);
    std::vector<Quat> q;
    for (auto& x : u) {
        double m = std::max({std::fabs(x.x), std::fabs(x.y), std::fabs(x.z), std::fabs(x.w)});
        double s = big / m;
        q.push_back({float(x.x * s), float(x.y * s), float(x.z * s), float(x.w * s)});
    }
    return q;
}

bool anyNonFinite(std::initializer_list<float> v) {
    for (float x : v)
        if (!std::isfinite(x)) return true;
    return false;
}

const double kBigs[] = {1e-30, 1e-19, 1.0, 2e19, 1e30, 1e37, 3e38};

}  // namespace

TEST_CASE("numeric range: quaternions with components from 1e-30 to 3e38 give the rotation of the input",
          "[gpu][numeric]") {
    auto& ctx = quatvk_test::gpu();
    const std::size_t n = 300;
    const EulerSeq seq = EulerSeq::parse("ZYX");
    std::vector<Vec3> pts(n);
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(-10, 10);
    for (auto& p : pts) p = {u(rng), u(rng), u(rng)};
    double worst[8] = {};
    for (double big : kBigs) {
        INFO("largest component " << big);
        auto q = scaledQuats(n, big, 11);
        auto q1 = scaledQuats(n, big, 12);
        auto qd = toDs(q), q1d = toDs(q1);
        std::vector<Quat> gn(n), gs(n), gl(n);
        std::vector<Mat3> gm(n);
        std::vector<Vec3> gr(n), ge(n), gp(n);
        std::vector<AxisAngle> ga(n);
        std::vector<std::uint8_t> lock(n);
        gpu::normalize(ctx, q, gn);
        gpu::toMatrix(ctx, q, gm);
        gpu::toRotvec(ctx, q, gr);
        gpu::toAxisAngle(ctx, q, ga);
        gpu::toEuler(ctx, q, seq, ge, lock);
        gpu::rotate(ctx, q, pts, gp);
        std::vector<float> t(n);
        for (std::size_t i = 0; i < n; ++i) t[i] = float(i) / float(n - 1) * 1.4f - 0.2f;  // extrapolation too
        gpu::slerp(ctx, q, q1, t, gs);
        gpu::nlerp(ctx, q, q1, t, gl);
        std::vector<Quatd> cn(n);
        std::vector<Mat3d> cm(n);
        std::vector<Vec3d> cr(n), ce(n), cp(n);
        std::vector<AxisAngled> ca(n);
        std::vector<std::uint8_t> clock(n);
        cpu::normalize<double>(qd, cn);
        cpu::toMatrix<double>(qd, cm);
        cpu::toRotvec<double>(qd, cr);
        cpu::toAxisAngle<double>(qd, ca);
        cpu::toEuler<double>(qd, seq, ce, clock);
        auto ptsd = toDs(pts);
        cpu::rotate<double>(cn, ptsd, cp);
        for (std::size_t i = 0; i < n; ++i) {
            INFO("row " << i);
            double e[8] = {compare::quat(gn[i], cn[i], false),
                           compare::matrix(gm[i], cm[i]),
                           compare::rotvec(gr[i], cr[i]),
                           compare::axisAngle(ga[i], ca[i]),
                           compare::euler(ge[i], lock[i], ce[i], clock[i], seq),
                           compare::point(gp[i], cp[i]),
                           compare::slerp(gs[i], qd[i], q1d[i], t[i]) /
                               std::max({1.0, std::fabs(double(t[i])), std::fabs(1.0 - t[i])}),
                           compare::nlerp(gl[i], qd[i], q1d[i], t[i])};
            const double tol[8] = {kQuatTol,  kMatrixTol,   kAngleTol, kAngleTol,
                                   kAngleTol, kPointRelTol, kSlerpTol, kSlerpTol};
            for (int k = 0; k < 8; ++k) {
                INFO("measure " << k);
                CHECK(e[k] <= tol[k]);
                worst[k] = std::max(worst[k], e[k]);
            }
        }
        // inverse: conj(q) / |q|^2, representable for these scales
        if (big >= 1e-30 && big <= 1e30) {
            std::vector<Quat> gi(n);
            std::vector<Quatd> ci(n);
            gpu::inverse(ctx, q, gi);
            cpu::inverse<double>(qd, ci);
            for (std::size_t i = 0; i < n; ++i) {
                double m = 1.0 / big;
                CHECK(compare::quat({float(gi[i].x / m), float(gi[i].y / m), float(gi[i].z / m), float(gi[i].w / m)},
                                    {ci[i].x / m, ci[i].y / m, ci[i].z / m, ci[i].w / m}, false) <= 4 * kQuatTol);
            }
        }
        // mean of a scaled cluster
        MeanResult gmn = gpu::mean(ctx, q), cmn = cpu::mean<double>(std::span<const Quatd>(qd));
        CHECK(quatvk_test::rotationDistance(gmn.q, cmn.q) <= kAlignRotationTol);
        CHECK(gmn.flags == cmn.flags);
    }
    std::printf(
        "numeric range, quaternions 1e-30..3e38, worst GPU-vs-CPU: normalize %.2g, toMatrix %.2g, toRotvec %.2g, "
        "toAxisAngle %.2g, toEuler %.2g, rotate %.2g (rel), slerp %.2g, nlerp %.2g\n",
        worst[0], worst[1], worst[2], worst[3], worst[4], worst[5], worst[6], worst[7]);
}

TEST_CASE("numeric range: points up to 1e38 rotate without overflow inside the kernel", "[gpu][numeric]") {
    auto& ctx = quatvk_test::gpu();
    auto q = quatvk_test::randomQuats(200, 3);
    std::vector<Vec3> p(200);
    std::mt19937 rng(9);
    std::uniform_real_distribution<float> u(-1, 1);
    for (auto& x : p) x = {u(rng) * 1e38f, u(rng) * 1e38f, u(rng) * 1e38f};
    std::vector<Vec3> g(200);
    std::vector<Vec3d> c(200);
    gpu::rotate(ctx, q, p, g);
    auto qd = toDs(q);
    auto pd = toDs(p);
    cpu::rotate<double>(qd, pd, c);
    for (std::size_t i = 0; i < p.size(); ++i) {
        INFO("row " << i);
        CHECK(compare::point(g[i], c[i]) <= kPointRelTol);
    }
}

TEST_CASE("numeric range: angles up to 1e10 rad and beyond, axes of length 1e-30 .. 3e38", "[gpu][numeric]") {
    auto& ctx = quatvk_test::gpu();
    const double mags[] = {3.0, 17.0, 1e3, 1e5, 3e5, 1e7, 1e9, 1e10, 1e20, 3e38};
    std::mt19937_64 rng(21);
    std::normal_distribution<double> g(0, 1);
    std::uniform_real_distribution<double> uf(0.5, 1.0);
    const EulerSeq seqs[] = {EulerSeq::parse("xyz"), EulerSeq::parse("ZXZ")};
    for (double mag : mags) {
        const std::size_t n = 256;
        std::vector<Vec3> v(n), eul(n);
        std::vector<AxisAngle> aa(n);
        for (std::size_t i = 0; i < n; ++i) {
            double x = g(rng), y = g(rng), z = g(rng), r = std::sqrt(x * x + y * y + z * z), m = mag * uf(rng);
            v[i] = {float(x / r * m), float(y / r * m), float(z / r * m)};
            aa[i] = {float(x), float(y), float(z), float((i % 2 ? -1 : 1) * m)};
            eul[i] = {float(m * (g(rng) > 0 ? 1 : -1)), float(mag * uf(rng)), float(-mag * uf(rng))};
        }
        std::vector<Quat> gv(n), ga(n), ge(n);
        gpu::fromRotvec(ctx, v, gv);
        gpu::fromAxisAngle(ctx, aa, ga);
        auto vd = toDs(v);
        std::vector<AxisAngled> aad;
        for (auto& a : aa) aad.push_back({a.x, a.y, a.z, a.angle});
        std::vector<Quatd> cv(n), ca(n), ce(n);
        cpu::fromRotvec<double>(vd, cv);
        cpu::fromAxisAngle<double>(aad, ca);
        double wv = 0, wa = 0, we = 0;
        for (std::size_t i = 0; i < n; ++i) {
            INFO("magnitude " << mag << " row " << i);
            wv = std::max(wv, compare::quat(gv[i], cv[i], true));
            wa = std::max(wa, compare::quat(ga[i], ca[i], true));
            CHECK(compare::quat(gv[i], cv[i], true) <= kQuatTol);
            CHECK(compare::quat(ga[i], ca[i], true) <= kQuatTol);
        }
        for (const EulerSeq& seq : seqs) {
            gpu::fromEuler(ctx, eul, seq, ge);
            auto ed = toDs(eul);
            cpu::fromEuler<double>(ed, seq, ce);
            for (std::size_t i = 0; i < n; ++i) {
                INFO("magnitude " << mag << " euler row " << i);
                we = std::max(we, compare::quat(ge[i], ce[i], true));
                CHECK(compare::quat(ge[i], ce[i], true) <= kQuatTol);
            }
        }
        std::printf(
            "numeric range, angles ~%.0e rad: worst GPU-vs-CPU quaternion component fromRotvec %.2g, "
            "fromAxisAngle %.2g, fromEuler %.2g\n",
            mag, wv, wa, we);
    }
    // Axis lengths of axis-angle pairs: the axis is scaled before its length is taken.
    for (double len : {1e-30, 1e-20, 1e20, 3e38}) {
        INFO("axis length " << len);
        std::vector<AxisAngle> aa;
        for (int i = 0; i < 64; ++i) {
            double x = g(rng), y = g(rng), z = g(rng), r = std::sqrt(x * x + y * y + z * z);
            aa.push_back({float(x / r * len), float(y / r * len), float(z / r * len), float(0.1 * i - 3)});
        }
        std::vector<Quat> got(aa.size());
        gpu::fromAxisAngle(ctx, aa, got);
        std::vector<AxisAngled> aad;
        for (auto& a : aa) aad.push_back({a.x, a.y, a.z, a.angle});
        std::vector<Quatd> ref(aa.size());
        cpu::fromAxisAngle<double>(aad, ref);
        for (std::size_t i = 0; i < aa.size(); ++i) CHECK(compare::quat(got[i], ref[i], true) <= kQuatTol);
    }
}

TEST_CASE("numeric range: a NaN or infinity in an element-wise input gives a non-finite output element, GPU and CPU",
          "[gpu][numeric]") {
    auto& ctx = quatvk_test::gpu();
    const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
    const EulerSeq seq = EulerSeq::parse("xyz");
    for (float bad : {nan, inf, -inf}) {
        for (int k = 0; k < 4; ++k) {
            INFO("bad " << bad << " at component " << k);
            std::vector<Quat> q{{0.1f, 0.2f, 0.3f, 0.9f}, {0.1f, 0.2f, 0.3f, 0.9f}};
            (&q[1].x)[k] = bad;
            std::vector<Quat> gn(2), cn(2), gi(2), ci(2), gf(2), cf(2), gm2(2), cm2(2);
            std::vector<Mat3> gm(2), cm(2);
            std::vector<Vec3> gr(2), cr(2), ge(2), ce(2), gp(2), cp(2);
            std::vector<AxisAngle> ga(2), ca(2);
            std::vector<Vec3> pts{{1, 2, 3}, {1, 2, 3}};
            gpu::normalize(ctx, q, gn);
            cpu::normalize<float>(q, cn);
            gpu::inverse(ctx, q, gi);
            cpu::inverse<float>(q, ci);
            gpu::toMatrix(ctx, q, gm);
            cpu::toMatrix<float>(q, cm);
            gpu::toRotvec(ctx, q, gr);
            cpu::toRotvec<float>(q, cr);
            gpu::toAxisAngle(ctx, q, ga);
            cpu::toAxisAngle<float>(q, ca);
            gpu::toEuler(ctx, q, seq, ge);
            cpu::toEuler<float>(q, seq, ce);
            gpu::rotate(ctx, q, pts, gp);
            cpu::rotate<float>(q, pts, cp);
            gpu::multiply(ctx, q, q, gm2);
            cpu::multiply<float>(q, q, cm2);
            auto nf4 = [&](const Quat& x) { return anyNonFinite({x.x, x.y, x.z, x.w}); };
            auto nf3 = [&](const Vec3& x) { return anyNonFinite({x.x, x.y, x.z}); };
            auto nfm = [&](const Mat3& m) {
                for (float x : m.m)
                    if (!std::isfinite(x)) return true;
                return false;
            };
            auto nfa = [&](const AxisAngle& a) { return anyNonFinite({a.x, a.y, a.z, a.angle}); };
            CHECK(!nf4(gn[0]));
            CHECK(nf4(gn[1]));
            CHECK(nf4(cn[1]));
            CHECK(nf4(gi[1]));
            CHECK(nf4(ci[1]));
            CHECK(nfm(gm[1]));
            CHECK(nfm(cm[1]));
            CHECK(nf3(gr[1]));
            CHECK(nf3(cr[1]));
            CHECK(nfa(ga[1]));
            CHECK(nfa(ca[1]));
            CHECK(nf3(ge[1]));
            CHECK(nf3(ce[1]));
            CHECK(nf3(gp[1]));
            CHECK(nf3(cp[1]));
            CHECK(nf4(gm2[1]));
            CHECK(nf4(cm2[1]));
            if (k < 3) {  // vectors: rotation vectors, Euler angles, axis-angle axis, points
                std::vector<Vec3> v{{0.1f, 0.2f, 0.3f}, {0.1f, 0.2f, 0.3f}};
                (&v[1].x)[k] = bad;
                std::vector<AxisAngle> a{{1, 0, 0, 0.5f}, {1, 0, 0, 0.5f}};
                (&a[1].x)[k] = bad;
                std::vector<AxisAngle> aw{{1, 0, 0, 0.5f}, {1, 0, 0, bad}};
                gpu::fromRotvec(ctx, v, gf);
                cpu::fromRotvec<float>(v, cf);
                CHECK(nf4(gf[1]));
                CHECK(nf4(cf[1]));
                gpu::fromEuler(ctx, v, seq, gf);
                cpu::fromEuler<float>(v, seq, cf);
                CHECK(nf4(gf[1]));
                CHECK(nf4(cf[1]));
                gpu::fromAxisAngle(ctx, a, gf);
                cpu::fromAxisAngle<float>(a, cf);
                CHECK(nf4(gf[1]));
                CHECK(nf4(cf[1]));
                gpu::fromAxisAngle(ctx, aw, gf);
                cpu::fromAxisAngle<float>(aw, cf);
                CHECK(nf4(gf[1]));
                CHECK(nf4(cf[1]));
                std::vector<Quat> one{{0, 0, 0, 1}};
                gpu::rotate(ctx, one, v, gp);
                cpu::rotate<float>(one, v, cp);
                CHECK(nf3(gp[1]));
                CHECK(nf3(cp[1]));
            }
        }
        for (int k = 0; k < 9; ++k) {
            INFO("bad " << bad << " at matrix entry " << k);
            std::vector<Mat3> m{{{1, 0, 0, 0, 1, 0, 0, 0, 1}}, {{1, 0, 0, 0, 1, 0, 0, 0, 1}}};
            m[1].m[k] = bad;
            std::vector<Quat> g(2), c(2);
            gpu::fromMatrix(ctx, m, g);
            cpu::fromMatrix<float>(m, c);
            CHECK(!anyNonFinite({g[0].x, g[0].y, g[0].z, g[0].w}));
            CHECK(anyNonFinite({g[1].x, g[1].y, g[1].z, g[1].w}));
            CHECK(anyNonFinite({c[1].x, c[1].y, c[1].z, c[1].w}));
        }
    }
}

TEST_CASE("numeric range: one large angle anywhere in a call is reduced on the host, the others are not",
          "[gpu][numeric]") {
    // The kernel marks the items the host must reduce (fromRotvec, fromAxisAngle, fromEuler); one such
    // item, first, in a later dispatch or batch, or in the padded tail, makes the call take the host's
    // reduction; items just inside the bound (|v| = 15.99: marked by the kernel's margin, not reduced)
    // and infinities (marked, left alone) keep the direct results.
    for (const char* ctxName : {"default", "small"}) {
        INFO("context " << ctxName);
        std::optional<Context> own;
        if (std::string(ctxName) == "small")
            own.emplace(quatvk_test::makeContext(quatvk_test::contextOptions("small")));
        Context& ctx = own ? *own : quatvk_test::gpu();
        const std::size_t n = 1027;  // chunks of 256 in "small", and a tail of 3
        for (std::size_t at : {std::size_t(0), std::size_t(600), n - 1, n}) {  // n: none large
            for (double big : {15.99, 1e10, 1e38}) {
                INFO("large angle " << big << " at " << at);
                std::mt19937_64 rng(at + 7);
                std::uniform_real_distribution<double> u(-3, 3);
                std::vector<Vec3> v(n), eul(n);
                std::vector<AxisAngle> aa(n);
                for (std::size_t i = 0; i < n; ++i) {
                    v[i] = {float(u(rng)), float(u(rng)), float(u(rng))};
                    eul[i] = {float(u(rng)), float(u(rng)), float(u(rng))};
                    aa[i] = {float(u(rng)), float(u(rng)), 1.0f, float(u(rng))};
                }
                if (at < n) {
                    v[at] = {float(big), 0.0f, 0.0f};
                    eul[at].y = float(big);
                    aa[at].angle = float(-big);
                }
                const EulerSeq seq = EulerSeq::parse("ZYX");
                std::vector<Quat> gv(n), ga(n), ge(n);
                gpu::fromRotvec(ctx, v, gv);
                gpu::fromAxisAngle(ctx, aa, ga);
                gpu::fromEuler(ctx, eul, seq, ge);
                std::vector<Quatd> cv(n), ca(n), ce(n);
                std::vector<AxisAngled> aad;
                for (auto& a : aa) aad.push_back({a.x, a.y, a.z, a.angle});
                cpu::fromRotvec<double>(toDs(v), cv);
                cpu::fromAxisAngle<double>(aad, ca);
                cpu::fromEuler<double>(toDs(eul), seq, ce);
                for (std::size_t i = 0; i < n; ++i) {
                    INFO("row " << i);
                    CHECK(compare::quat(gv[i], cv[i], true) <= kQuatTol);
                    CHECK(compare::quat(ga[i], ca[i], true) <= kQuatTol);
                    CHECK(compare::quat(ge[i], ce[i], true) <= kQuatTol);
                }
                // Rows other than the large one: the bits of a call without it (the direct kernel).
                if (at < n) {
                    std::vector<Vec3> v2 = v, e2 = eul;
                    std::vector<AxisAngle> a2 = aa;
                    v2[at] = {0.5f, 0, 0}, e2[at].y = 0.5f, a2[at].angle = 0.5f;
                    std::vector<Quat> hv(n), ha(n), he(n);
                    gpu::fromRotvec(ctx, v2, hv);
                    gpu::fromAxisAngle(ctx, a2, ha);
                    gpu::fromEuler(ctx, e2, seq, he);
                    for (std::size_t i = 0; i < n; ++i)
                        if (i != at) {
                            INFO("row " << i);
                            CHECK(std::memcmp(&gv[i], &hv[i], sizeof(Quat)) == 0);
                            CHECK(std::memcmp(&ga[i], &ha[i], sizeof(Quat)) == 0);
                            CHECK(std::memcmp(&ge[i], &he[i], sizeof(Quat)) == 0);
                        }
                }
            }
        }
    }
}
