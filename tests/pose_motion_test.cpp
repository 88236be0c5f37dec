// Screw motion and the rigid mean (quatvk/pose_motion.hpp): the CPU reference against closed forms
// (pure translation: linear interpolation; pure rotation: slerp; a screw about a known axis with
// pitch), q and -q, t outside [0, 1], half-turns and nearly equal poses; the GPU against the CPU
// reference for N = 0, 1 and sizes off the workgroup, with broadcast inputs; the rigid mean and
// the pose of an alignment.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "quatvk/align.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/pose_motion.hpp"
#include "quatvk/slerp.hpp"
#include "quatvk/tolerances.hpp"
#include "support.hpp"

using namespace quatvk;

namespace {

constexpr double kPi = std::numbers::pi;

Quatd aa(double x, double y, double z, double angle) {
    const double n = std::sqrt(x * x + y * y + z * z), s = std::sin(angle / 2) / n;
    return {x * s, y * s, z * s, std::cos(angle / 2)};
}
Quatd mulq(const Quatd& a, const Quatd& b) {
    return {a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y, a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
            a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w, a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z};
}
Quatd neg(const Quatd& q) { return {-q.x, -q.y, -q.z, -q.w}; }
Pose toF(const Posed& p) {
    return {{float(p.q.x), float(p.q.y), float(p.q.z), float(p.q.w)}, {float(p.t.x), float(p.t.y), float(p.t.z)}};
}
Posed toD(const Pose& p) { return {{p.q.x, p.q.y, p.q.z, p.q.w}, {p.t.x, p.t.y, p.t.z}}; }
/// The largest component difference of two double poses (the quaternions of either sign).
double poseErr(const Posed& got, const Posed& ref) {
    const double d = got.q.x * ref.q.x + got.q.y * ref.q.y + got.q.z * ref.q.z + got.q.w * ref.q.w;
    const double s = d < 0 ? -1 : 1;
    const double g[7] = {got.q.x, got.q.y, got.q.z, got.q.w, got.t.x, got.t.y, got.t.z};
    const double r[7] = {ref.q.x, ref.q.y, ref.q.z, ref.q.w, ref.t.x, ref.t.y, ref.t.z};
    double e = 0;
    for (int k = 0; k < 7; ++k) e = std::max(e, std::fabs(g[k] - (k < 4 ? s : 1) * r[k]));
    return d == d ? e : d;
}
Posed sclerp1(const Posed& a, const Posed& b, double t) {
    Posed out;
    cpu::poseSclerp<double>(std::span(&a, 1), std::span(&b, 1), std::span(&t, 1), std::span(&out, 1));
    return out;
}
Posed pow1(const Posed& p, double t) {
    Posed out;
    cpu::posePow<double>(std::span(&p, 1), std::span(&t, 1), std::span(&out, 1));
    return out;
}
Posed compose(const Posed& a, const Posed& b) {
    Posed out;
    cpu::poseCompose<double>(std::span(&a, 1), std::span(&b, 1), std::span(&out, 1));
    return out;
}
/// The screw about the axis u (unit) through the point c: rotation by theta, translation pitch *
/// theta along u: x -> R (x - c) + c + pitch theta u.
Posed screw(const Vec3d& u, const Vec3d& c, double theta, double pitch) {
    const Quatd q = aa(u.x, u.y, u.z, theta);
    Vec3d rc;
    cpu::rotate<double>(std::span(&q, 1), std::span(&c, 1), std::span(&rc, 1));
    const double d = pitch * theta;
    return {q, {c.x - rc.x + d * u.x, c.y - rc.y + d * u.y, c.z - rc.z + d * u.z}};
}

/// Random poses a and partners b: random, nearly equal (1e-7 rad apart), a half-turn apart
/// (exactly and within 1e-6), the same rotation; every fourth b with its quaternion negated.
void pairs(std::size_t n, unsigned seed, std::vector<Posed>& a, std::vector<Posed>& b) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> g(0, 1);
    std::uniform_real_distribution<double> u(-5, 5);
    a.clear();
    b.clear();
    for (std::size_t i = 0; i < n; ++i) {
        const Quatd qa = aa(g(rng), g(rng), g(rng), 3 * std::fabs(g(rng)));
        const double angle = i % 6 == 0   ? 1e-7
                             : i % 6 == 1 ? kPi
                             : i % 6 == 2 ? kPi - 1e-6
                             : i % 6 == 3 ? 0.0
                                          : 3 * std::fabs(g(rng));
        Quatd qb = mulq(qa, aa(g(rng), g(rng), g(rng), angle));
        if (i % 4 == 0) qb = neg(qb);
        a.push_back({qa, {u(rng), u(rng), u(rng)}});
        // nearly equal poses: nearly equal translations too
        const Vec3d tb =
            i % 6 == 0 ? Vec3d{a.back().t.x + 1e-7, a.back().t.y, a.back().t.z - 2e-7} : Vec3d{u(rng), u(rng), u(rng)};
        b.push_back({qb, tb});
    }
}

}  // namespace

TEST_CASE("cpu: poseSclerp closed forms: translation lerps, rotation slerps, a screw with pitch", "[cpu][pose]") {
    for (double t : {-1.5, 0.0, 0.25, 0.5, 1.0, 2.5}) {
        INFO(t);
        // pure translation: linear interpolation
        const Posed a{{0, 0, 0, 1}, {1, -2, 3}}, b{{0, 0, 0, 1}, {-4, 6, 0.5}};
        const Posed lin{{0, 0, 0, 1}, {1 + t * -5, -2 + t * 8, 3 + t * -2.5}};
        CHECK(poseErr(sclerp1(a, b, t), lin) <= 1e-14);
        // pure rotation: slerp, no translation
        const Quatd qa = aa(1, 2, -1, 0.7), qb = aa(-2, 0.5, 1, 2.2);
        const Posed r = sclerp1({qa, {0, 0, 0}}, {qb, {0, 0, 0}}, t);
        CHECK(poseErr(r, {cpu::slerpOne(qa, qb, t), {0, 0, 0}}) <= 1e-14);
        // a screw about a known axis with pitch: T(theta)^t = T(t theta), and a o T^t from a
        const Vec3d u{0.48, 0.6, 0.64}, c{1, -2, 0.5};
        const Posed T = screw(u, c, 2.0, 0.3);
        CHECK(poseErr(pow1(T, t), screw(u, c, 2.0 * t, 0.3)) <= 1e-13);
        const Posed p{aa(0.3, -1, 2, 1.1), {2, 0.5, -1}};
        CHECK(poseErr(sclerp1(p, compose(p, T), t), compose(p, screw(u, c, 2.0 * t, 0.3))) <= 1e-13);
        // a half-turn apart: exact, the canonical sign's way round (w = 0: x > 0 here)
        const Posed half = screw({1, 0, 0}, {0, 1, 1.5}, kPi, 1 / kPi);
        CHECK(poseErr(pow1(half, t), screw({1, 0, 0}, {0, 1, 1.5}, kPi * t, 1 / kPi)) <= 1e-13);
    }
    // the half-turn of the closed form at t = 1/2: 90 degrees about +x, translation (0.5, 2.5, 0.5)
    const Posed half = pow1({{1, 0, 0, 0}, {1, 2, 3}}, 0.5);
    CHECK(poseErr(half, {aa(1, 0, 0, kPi / 2), {0.5, 2.5, 0.5}}) <= 1e-15);
}

TEST_CASE("cpu: poseSclerp ends, q and -q, symmetry, nearly equal and half-turn poses", "[cpu][pose]") {
    std::vector<Posed> a, b;
    pairs(48, 3, a, b);
    for (std::size_t i = 0; i < a.size(); ++i) {
        INFO(i);
        Posed a0 = a[i];
        a0.q = cpu::canonical(a0.q);
        CHECK(poseErr(sclerp1(a[i], b[i], 0), a0) <= 1e-15);
        CHECK(poseErr(sclerp1(a[i], b[i], 1), b[i]) <= 1e-13);
        for (double t : {-0.75, 0.3, 0.5, 1.8}) {
            const Posed r = sclerp1(a[i], b[i], t);
            // q and -q of either end: the same numbers
            const Posed m = sclerp1({neg(a[i].q), a[i].t}, {neg(b[i].q), b[i].t}, t);
            CHECK(poseErr(m, r) == 0);
            CHECK(r.q.w >= 0);
            // the rotation is slerp's (the shortest arc) away from the half-turn's ambiguity
            const double dot = a[i].q.x * b[i].q.x + a[i].q.y * b[i].q.y + a[i].q.z * b[i].q.z + a[i].q.w * b[i].q.w;
            if (std::fabs(dot) > 1e-6) {
                CHECK(poseErr({r.q, {0, 0, 0}}, {cpu::slerpOne(a[i].q, b[i].q, t), {0, 0, 0}}) <= 1e-13);
                // from the other end: sclerp(b, a, 1 - t)
                CHECK(poseErr(sclerp1(b[i], a[i], 1 - t), r) <= 1e-12);
            }
            // a step of the motion from the point it reached: sclerp(a, r, 1 / t) = b (where |t|
            // times the angle stays below pi: else a^-1 r is the shorter way round)
            if (std::fabs(t) < 1) CHECK(poseErr(sclerp1(a[i], r, 1 / t), sclerp1(a[i], b[i], 1)) <= 1e-11);
        }
        if (i % 6 == 0) {  // nearly equal poses: the translation interpolates linearly to first order
            const Posed r = sclerp1(a[i], b[i], 0.5);
            const Vec3d mid{(a[i].t.x + b[i].t.x) / 2, (a[i].t.y + b[i].t.y) / 2, (a[i].t.z + b[i].t.z) / 2};
            CHECK(poseErr({{0, 0, 0, 1}, r.t}, {{0, 0, 0, 1}, mid}) <= 1e-12);
        }
    }
    // otherArc: the other way round a half-turn (-90 degrees about x at t = 1/2)
    const Posed o = cpu::sclerpOne(Posed::identity(), {{1, 0, 0, 0}, {0, 0, 0}}, 0.5, true);
    CHECK(poseErr(o, {aa(1, 0, 0, -kPi / 2), {0, 0, 0}}) <= 1e-15);
}

TEST_CASE("cpu: posePow is from_exp_coords of t times as_exp_coords, integer powers compose, inverse, roots",
          "[cpu][pose]") {
    std::vector<Posed> a, b;
    pairs(12, 5, a, b);
    for (std::size_t i = 0; i < b.size(); ++i) {
        INFO(i);
        const Posed& T = b[i];
        CHECK(poseErr(pow1(T, 2), compose(T, T)) <= 1e-12);
        CHECK(poseErr(pow1(T, 3), compose(T, compose(T, T))) <= 1e-11);
        Posed inv;
        cpu::poseInverse<double>(std::span(&T, 1), std::span(&inv, 1));
        CHECK(poseErr(pow1(T, -1), inv) <= 1e-12);
        const Posed h = pow1(T, 0.5);
        CHECK(poseErr(compose(h, h), T) <= 1e-12);
        for (double t : {0.3, -2.5, 7.0}) {
            ExpCoordsd e;
            cpu::poseToExpCoords<double>(std::span(&T, 1), std::span(&e, 1));
            e = {{t * e.rotvec.x, t * e.rotvec.y, t * e.rotvec.z}, {t * e.v.x, t * e.v.y, t * e.v.z}};
            Posed want;
            cpu::poseFromExpCoords<double>(std::span(&e, 1), std::span(&want, 1));
            CHECK(poseErr(pow1(T, t), want) <= 1e-11 * std::max(1.0, std::fabs(t)));
        }
    }
}

TEST_CASE("cpu: poseSclerp checks sizes and t, non-finite poses give NaN", "[cpu][pose]") {
    const std::vector<Pose> a(3, Pose::identity()), b(3, Pose{{0, 0, 1, 0}, {1, 2, 3}});
    std::vector<Pose> out(3);
    const std::vector<float> t{0.5f, std::nanf(""), 0.5f}, big{0.5f, 0.5f, 70000.0f}, two{0.5f, 0.5f};
    CHECK_THROWS_AS(cpu::poseSclerp<float>(a, b, t, out), InvalidArgument);
    CHECK_THROWS_WITH(cpu::poseSclerp<float>(a, b, t, out), Catch::Contains("t[1]"));
    CHECK_THROWS_WITH(cpu::poseSclerp<float>(a, b, big, out), Catch::Contains("t[2]"));
    CHECK_THROWS_WITH(cpu::poseSclerp<float>(a, b, two, out), Catch::Contains("t"));
    CHECK_THROWS_AS(cpu::posePow<float>(std::span(a).first(2), std::vector<float>{1}, out), InvalidArgument);
    const std::vector<Pose> nan{{{0, 0, 0, 1}, {std::numeric_limits<float>::infinity(), 0, 0}}};
    std::vector<Pose> o1(1);
    cpu::poseSclerp<float>(nan, std::span(b).first(1), std::vector<float>{0.5f}, o1);
    CHECK(std::isnan(o1[0].q.w));
    CHECK(std::isnan(o1[0].t.y));
    cpu::poseSclerp<float>({}, {}, {}, std::span<Pose>());  // N = 0
}

namespace {

/// GPU against the CPU reference for n pairs: a, b, t per item; a broadcast; t broadcast.
void gpuSclerp(std::size_t n, unsigned seed) {
    INFO("n = " << n);
    Context& ctx = quatvk_test::gpu();
    std::vector<Posed> ad, bd;
    pairs(n, seed, ad, bd);
    std::vector<Pose> a(n), b(n);
    for (std::size_t i = 0; i < n; ++i) a[i] = toF(ad[i]), b[i] = toF(bd[i]);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<float> t(n);
    // the ends, inside, outside [0, 1], and beyond kSclerpDeviceMaxT (the host's double)
    for (std::size_t i = 0; i < n; ++i)
        t[i] = i % 7 == 0   ? 0.0f
               : i % 7 == 1 ? 1.0f
               : i % 7 == 2 ? float(-2 + 5 * u(rng))
               : i % 7 == 3 ? -37.5f
                            : float(u(rng));
    auto check = [&](std::span<const Pose> ga, std::span<const float> gt, const char* what) {
        INFO(what);
        std::vector<Pose> got(n);
        gpu::poseSclerp(ctx, ga, b, gt, got);
        for (std::size_t i = 0; i < n; ++i) {
            INFO(i);
            const Pose& pa = ga.size() == 1 ? ga[0] : ga[i];
            const double ti = gt.size() == 1 ? gt[0] : gt[i];
            const double tol = kPoseTol * std::max({1.0, std::fabs(ti), std::fabs(1 - ti)});
            CHECK(compare::sclerp(got[i], toD(pa), toD(b[i]), ti) <= tol);
            if (ti == 0) CHECK(compare::pose(got[i], {cpu::canonical(toD(pa).q), toD(pa).t}) <= kPoseTol);
            if (ti == 1) {
                const double w =
                    toD(pa).q.x * b[i].q.x + toD(pa).q.y * b[i].q.y + toD(pa).q.z * b[i].q.z + toD(pa).q.w * b[i].q.w;
                if (std::fabs(w) > kSlerpArcEps)
                    CHECK(compare::pose(got[i], {cpu::canonical(toD(b[i]).q), toD(b[i]).t}) <= kPoseTol);
            }
        }
    };
    check(a, t, "per item");
    if (n > 0) {
        check(std::span<const Pose>(a).first(1), t, "one a");
        const float t1[1] = {0.375f};
        check(a, t1, "one t");
    }
    // posePow: sclerp from the identity
    std::vector<Pose> pw(n), ref(n);
    gpu::posePow(ctx, b, t, pw);
    cpu::posePow<float>(b, t, ref);
    for (std::size_t i = 0; i < n; ++i) {
        INFO(i);
        const double tol = kPoseTol * std::max({1.0, std::fabs(double(t[i])), std::fabs(1 - double(t[i]))});
        CHECK(compare::sclerp(pw[i], Posed::identity(), toD(b[i]), t[i]) <= tol);
    }
}

}  // namespace

TEST_CASE("gpu: poseSclerp and posePow against the CPU, N = 0 .. 257, broadcast, q and -q, half-turns, bad input",
          "[gpu][pose]") {
    for (std::size_t n : {0, 1, 3, 63, 65, 257}) gpuSclerp(n, unsigned(40 + n));
    // q and -q, a half-turn, nearly equal poses (1e-7 rad), non-finite input, a bad t
    Context& ctx = quatvk_test::gpu();
    const std::vector<Pose> a{{{0, 0, 0, 1}, {0, 0, 0}}, {{0.6f, 0, 0, 0.8f}, {1, 2, 3}}};
    const std::vector<Pose> am{{{0, 0, 0, -1}, {0, 0, 0}}, {{-0.6f, 0, 0, -0.8f}, {1, 2, 3}}};
    const std::vector<Pose> b{{{1, 0, 0, 0}, {1, 2, 3}}, {{0.6f, 0.8f, 0, 0}, {1, 2, 3.0000001f}}};
    const std::vector<float> t{0.5f, 0.25f};
    std::vector<Pose> g1(2), g2(2);
    gpu::poseSclerp(ctx, a, b, t, g1);
    gpu::poseSclerp(ctx, am, b, t, g2);
    for (int i = 0; i < 2; ++i) {
        INFO(i);
        CHECK(compare::pose(g2[i], toD(g1[i])) <= 1e-7);
    }
    // exactly a half-turn: 90 degrees about +x at t = 1/2, translation (0.5, 2.5, 0.5)
    CHECK(compare::pose(g1[0], {aa(1, 0, 0, kPi / 2), {0.5, 2.5, 0.5}}) <= kPoseTol);
    // nearly equal poses (1e-7 rad): the CPU's answer
    const Posed na{aa(1, 2, 3, 0.8), {1, 2, 3}}, nb{mulq(aa(1, 2, 3, 0.8), aa(-1, 0, 2, 1e-7)), {1, 2, 3.0000002}};
    const std::vector<Pose> fa{toF(na)}, fb{toF(nb)};
    std::vector<Pose> g(1);
    for (float tt : {0.0f, 0.5f, 1.0f, 3.0f}) {
        gpu::poseSclerp(ctx, fa, fb, std::vector<float>{tt}, g);
        CHECK(compare::sclerp(g[0], toD(fa[0]), toD(fb[0]), tt) <= kPoseTol * std::max(1.0f, std::fabs(tt)));
    }
    // non-finite input: all NaN; bad t: InvalidArgument naming the index
    const std::vector<Pose> bad{{{0, 0, 0, 1}, {std::numeric_limits<float>::quiet_NaN(), 0, 0}}, b[1]};
    gpu::poseSclerp(ctx, bad, b, t, g1);
    for (float x : {g1[0].q.x, g1[0].q.w, g1[0].t.z}) CHECK(std::isnan(x));
    CHECK(!std::isnan(g1[1].q.w));
    CHECK_THROWS_WITH(gpu::poseSclerp(ctx, a, b, std::vector<float>{0.5f, std::numeric_limits<float>::infinity()}, g1),
                      Catch::Contains("t[1]"));
    CHECK_THROWS_AS(gpu::poseSclerp(ctx, a, b, std::vector<float>{0, 0, 0}, g1), InvalidArgument);
}

TEST_CASE("gpu: poseSclerp bytes chunked, staged and in place, and poseMean with weights, groups and flags",
          "[gpu][pose]") {
    {
        std::vector<Posed> ad, bd;
        pairs(700, 21, ad, bd);
        std::vector<Pose> a(ad.size()), b(bd.size());
        std::vector<float> t(a.size());
        for (std::size_t i = 0; i < a.size(); ++i)
            a[i] = toF(ad[i]), b[i] = toF(bd[i]), t[i] = i % 50 == 0 ? 9.5f : float(i % 13) / 8 - 0.4f;
        std::vector<Pose> want(a.size());
        gpu::poseSclerp(quatvk_test::gpu(), a, b, t, want);
        for (const auto& [name, options] : quatvk_test::contextMatrix()) {
            INFO(name);
            Context ctx = quatvk_test::makeContext(options);
            std::vector<Pose> got(a.size());
            gpu::poseSclerp(ctx, a, b, t, got);
            CHECK(std::memcmp(got.data(), want.data(), got.size() * sizeof(Pose)) == 0);
        }
        // results over an input (the host's items of |t| > 4 read their inputs before the kernel runs)
        std::vector<Pose> over = b;
        gpu::poseSclerp(quatvk_test::gpu(), a, over, t, over);
        CHECK(std::memcmp(over.data(), want.data(), over.size() * sizeof(Pose)) == 0);
    }
    Context& ctx = quatvk_test::gpu();
    std::vector<Posed> ad, bd;
    pairs(30, 9, ad, bd);
    std::vector<Pose> p(ad.size());
    std::vector<float> w(ad.size());
    std::vector<Quat> q(ad.size());
    for (std::size_t i = 0; i < p.size(); ++i) {
        ad[i].q = cpu::canonical(ad[i].q);
        p[i] = toF(ad[i]);
        if (i % 2) p[i].q = {-p[i].q.x, -p[i].q.y, -p[i].q.z, -p[i].q.w};  // q and -q count the same
        q[i] = p[i].q;
        w[i] = float(0.5 + double(i % 5));
    }
    const PoseMeanResult c = cpu::poseMean<float>(p, w), g = gpu::poseMean(ctx, p, w);
    const MeanResult m = cpu::mean<float>(q, w);
    CHECK(quatvk_test::maxAbsDiff(c.pose.q, m.q) == 0);
    CHECK(c.rotation.flags == m.flags);
    double sw = 0, sx = 0, sy = 0, sz = 0;
    for (std::size_t i = 0; i < p.size(); ++i)
        sw += w[i], sx += double(w[i]) * p[i].t.x, sy += double(w[i]) * p[i].t.y, sz += double(w[i]) * p[i].t.z;
    CHECK(quatvk_test::maxAbsDiff(c.pose.t, Vec3d{sx / sw, sy / sw, sz / sw}) <= 1e-13);
    CHECK(compare::alignRotation(g.pose.q, c.pose.q, c.rotation.eigenvalues) <= 1);
    CHECK(quatvk_test::maxAbsDiff(g.pose.t, c.pose.t) <= 1e-12);
    CHECK(g.rotation.flags == c.rotation.flags);
    // unweighted, grouped with an empty group, a bad total weight
    const std::vector<std::uint32_t> off{0, 10, 10, 30};
    std::vector<PoseMeanResult> cg(3), gg(3);
    cpu::poseMeanGroups<float>(p, off, cg);
    gpu::poseMeanGroups(ctx, p, off, gg);
    const PoseMeanResult first = cpu::poseMean<float>(std::span<const Pose>(p).first(10));
    CHECK(quatvk_test::maxAbsDiff(cg[0].pose.t, first.pose.t) <= 1e-15);
    CHECK(cg[1].rotation.flags & kAlignFewPoints);
    CHECK(gg[1].rotation.flags & kAlignFewPoints);
    CHECK(quatvk_test::maxAbsDiff(gg[1].pose.t, Vec3d{0, 0, 0}) == 0);
    for (int k : {0, 2}) {
        INFO(k);
        CHECK(compare::alignRotation(gg[k].pose.q, cg[k].pose.q, cg[k].rotation.eigenvalues) <= 1);
        CHECK(quatvk_test::maxAbsDiff(gg[k].pose.t, cg[k].pose.t) <= 1e-12);
    }
    std::vector<float> zero(p.size(), 0.0f);
    const PoseMeanResult z = gpu::poseMean(ctx, p, zero);
    CHECK(z.rotation.flags & kAlignBadWeight);
    CHECK(quatvk_test::maxAbsDiff(z.pose.t, Vec3d{0, 0, 0}) == 0);
    CHECK_THROWS_AS(gpu::poseMean(ctx, p, std::span<const float>(w).first(3)), InvalidArgument);
    CHECK_THROWS_AS(cpu::poseMean<float>(p, std::span<const float>(w).first(3)), InvalidArgument);
}

TEST_CASE("cpu: poseFromAlign gives the rigid fit as a pose and refuses a fitted scale", "[cpu][pose]") {
    const Posed truth{aa(1, -1, 2, 0.9), {0.5, -2, 3}};
    std::vector<Vec3d> src{{1, 0, 0}, {0, 2, 0}, {0, 0, 3}, {1, 1, 1}, {-1, 2, -0.5}}, dst(src.size());
    cpu::poseApply<double>(std::span(&truth, 1), src, dst);
    const AlignResult r = cpu::align<double>(src, dst);
    CHECK(poseErr(poseFromAlign(r), truth) <= 1e-12);
    AlignOptions o;
    o.scale = true;
    for (Vec3d& d : dst) d = {2 * d.x, 2 * d.y, 2 * d.z};
    const AlignResult s = cpu::align<double>(src, dst, {}, o);
    CHECK_THROWS_AS(poseFromAlign(s), InvalidArgument);
    CHECK_THROWS_WITH(poseFromAlign(s), Catch::Contains("scale"));
}
