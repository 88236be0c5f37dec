// Davenport angles (quatvk/davenport.hpp): the double CPU reference against toEuler (basis axes, all
// 24 sequences), round trips on non-basis axes, gimbal lock and bad axes; the GPU kernel
// (shaders/davenport.comp) against the CPU reference for N = 0, 1, sizes around the workgroup, and
// a context whose bindings split the call into many chunks.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "quatvk/cpu.hpp"
#include "quatvk/davenport.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/tolerances.hpp"
#include "support.hpp"

using quatvk::DavenportAxes;
using quatvk::EulerSeq;
using quatvk::Quat;
using quatvk::Quatd;
using quatvk::Vec3;
using quatvk::Vec3d;
namespace cpu = quatvk::cpu;
using quatvk_test::kPi;
using quatvk_test::rotationDistance;

namespace {

double wrapDiff(double a, double b) { return std::fabs(std::remainder(a - b, 2 * kPi)); }

Vec3d basis(int i) { return {i == 0 ? 1.0 : 0.0, i == 1 ? 1.0 : 0.0, i == 2 ? 1.0 : 0.0}; }

Quatd mulq(const Quatd& a, const Quatd& b) {
    return {a.w * b.x + b.w * a.x + a.y * b.z - a.z * b.y, a.w * b.y + b.w * a.y + a.z * b.x - a.x * b.z,
            a.w * b.z + b.w * a.z + a.x * b.y - a.y * b.x, a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z};
}

Quatd about(const Vec3d& n, double angle) { return quatvk_test::axisAngle(n.x, n.y, n.z, angle); }

/// The rotation of Davenport angles t about `ax` (the definition, independent of the extraction).
Quatd compose(const DavenportAxes& ax, const Vec3d& t) {
    const Quatd q1 = about(ax.axis[0], t.x), q2 = about(ax.axis[1], t.y), q3 = about(ax.axis[2], t.z);
    return ax.intrinsic ? mulq(mulq(q1, q2), q3) : mulq(q3, mulq(q2, q1));
}

Vec3d unitv(Vec3d v) {
    const double n = std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
    return {v.x / n, v.y / n, v.z / n};
}
Vec3d crossv(const Vec3d& a, const Vec3d& b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

/// Non-basis axes: n2 random, n1 and n3 random unit vectors orthogonal to it (any angle between
/// them), lengths other than 1.
DavenportAxes randomAxes(std::mt19937& rng, bool intrinsic) {
    std::normal_distribution<double> g;
    const Vec3d n2 = unitv({g(rng), g(rng), g(rng)});
    auto perp = [&] {
        Vec3d v{g(rng), g(rng), g(rng)};
        const double d = v.x * n2.x + v.y * n2.y + v.z * n2.z;
        return unitv({v.x - d * n2.x, v.y - d * n2.y, v.z - d * n2.z});
    };
    const Vec3d n1 = perp(), n3 = perp();
    DavenportAxes a;
    a.axis[0] = {2.5 * n1.x, 2.5 * n1.y, 2.5 * n1.z};
    a.axis[1] = n2;
    a.axis[2] = {0.5 * n3.x, 0.5 * n3.y, 0.5 * n3.z};
    a.intrinsic = intrinsic;
    return a;
}

std::vector<DavenportAxes> axesSets() {
    std::vector<DavenportAxes> sets;
    std::mt19937 rng(7);
    for (int k = 0; k < 4; ++k) sets.push_back(randomAxes(rng, k % 2 == 1));
    DavenportAxes xyz;  // basis axes, extrinsic xyz and intrinsic ZXZ
    sets.push_back(xyz);
    DavenportAxes zxz;
    zxz.axis[0] = basis(2);
    zxz.axis[1] = basis(0);
    zxz.axis[2] = basis(2);
    zxz.intrinsic = true;
    sets.push_back(zxz);
    DavenportAxes n3eqmn1;  // n3 = -n1: lambda = pi
    n3eqmn1.axis[0] = {1, 1, 0};
    n3eqmn1.axis[1] = {0, 0, 3};
    n3eqmn1.axis[2] = {-1, -1, 0};
    sets.push_back(n3eqmn1);
    return sets;
}

}  // namespace

TEST_CASE("cpu: Davenport angles of basis axes are the Euler angles of the sequence (24 sequences)", "[davenport]") {
    std::size_t count = 0;
    const EulerSeq* seqs = EulerSeq::all(&count);
    std::vector<Quatd> q = quatvk_test::randomQuatsd(2000, 11);
    // gimbal-locked rotations of every sequence are added below, per sequence
    for (std::size_t s = 0; s < count; ++s) {
        const EulerSeq& seq = seqs[s];
        DavenportAxes ax;
        for (int i = 0; i < 3; ++i) ax.axis[i] = basis(seq.axis[i]);
        ax.intrinsic = seq.intrinsic;
        std::vector<Quatd> in = q;
        const double lock = seq.proper() ? 0.0 : kPi / 2;
        for (double b : {lock, seq.proper() ? kPi : -kPi / 2}) {
            std::vector<Vec3d> a{{0.3, b, -1.1}, {-2.0, b, 0.7}};
            std::vector<Quatd> ql(2);
            cpu::fromEuler<double>(a, seq, ql);
            in.insert(in.end(), ql.begin(), ql.end());
        }
        std::vector<Vec3d> dav(in.size()), eul(in.size());
        std::vector<std::uint8_t> gd(in.size()), ge(in.size());
        cpu::toDavenport<double>(in, ax, dav, gd);
        cpu::toEuler<double>(in, seq, eul, ge);
        double worst = 0;
        for (std::size_t i = 0; i < in.size(); ++i) {
            INFO(seq.name() << " item " << i);
            REQUIRE(gd[i] == ge[i]);
            worst = std::max(
                {worst, wrapDiff(dav[i].x, eul[i].x), wrapDiff(dav[i].y, eul[i].y), wrapDiff(dav[i].z, eul[i].z)});
        }
        INFO(seq.name());
        CHECK(worst <= 1e-12);
        CHECK(gd[in.size() - 1] == 1);  // the constructed locks are detected
    }
}

TEST_CASE("cpu: Davenport angles of non-basis axes give back the rotation, within scipy's ranges", "[davenport]") {
    std::mt19937 rng(3);
    for (int k = 0; k < 20; ++k) {
        const DavenportAxes ax = randomAxes(rng, k % 2 == 0);
        const std::vector<Quatd> q = quatvk_test::randomQuatsd(500, 100 + unsigned(k));
        std::vector<Vec3d> ang(q.size());
        std::vector<std::uint8_t> g(q.size());
        cpu::toDavenport<double>(q, ax, ang, g);
        // lambda: the angle between n1 and n3 (about n2, either sense): the second angle lies in
        // [-lambda, pi - lambda] or, for the other sense, its negation
        const Vec3d n1 = unitv(ax.axis[0]), n3 = unitv(ax.axis[2]);
        const double lam = std::acos(std::clamp(n1.x * n3.x + n1.y * n3.y + n1.z * n3.z, -1.0, 1.0));
        for (std::size_t i = 0; i < q.size(); ++i) {
            INFO("axes set " << k << " item " << i);
            CHECK(rotationDistance(compose(ax, ang[i]), q[i]) <= 1e-12);
            CHECK(std::fabs(ang[i].x) <= kPi);
            CHECK(std::fabs(ang[i].z) <= kPi);
            const double b = ang[i].y;
            CHECK(((b >= -lam - 1e-12 && b <= kPi - lam + 1e-12) || (-b >= -lam - 1e-12 && -b <= kPi - lam + 1e-12)));
            CHECK(g[i] == 0);
        }
    }
}

TEST_CASE("cpu: Davenport gimbal lock: third angle 0, flag set, the rotation kept", "[davenport]") {
    std::mt19937 rng(5);
    for (int k = 0; k < 10; ++k) {
        const DavenportAxes ax = randomAxes(rng, k % 2 == 1);
        // find the lock values of the second angle from a regular rotation's angles: b0 = -lambda or
        // pi - lambda in the extraction's own sense; both signs are tried, locks are what gets flagged
        std::vector<Quatd> in;
        for (double b : {-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0}) in.push_back(compose(ax, {0.4, b, -0.9}));
        const Vec3d n1 = unitv(ax.axis[0]), n3 = unitv(ax.axis[2]);
        const double lam = std::acos(std::clamp(n1.x * n3.x + n1.y * n3.y + n1.z * n3.z, -1.0, 1.0));
        for (double b : {-lam, kPi - lam, lam, lam - kPi}) in.push_back(compose(ax, {0.4, b, -0.9}));
        std::vector<Vec3d> ang(in.size());
        std::vector<std::uint8_t> g(in.size());
        cpu::toDavenport<double>(in, ax, ang, g);
        int locks = 0;
        for (std::size_t i = 0; i < in.size(); ++i) {
            INFO("axes set " << k << " item " << i);
            CHECK(rotationDistance(compose(ax, ang[i]), in[i]) <= 1e-9);
            if (g[i]) {
                ++locks;
                CHECK(ang[i].z == 0.0);
            }
        }
        CHECK(locks >= 2);  // the two lock values of the sense the extraction uses
    }
}

TEST_CASE("cpu: Davenport axes that are zero, not finite or not orthogonal are refused", "[davenport]") {
    const std::vector<Quatd> q{Quatd::identity()};
    std::vector<Vec3d> out(1);
    DavenportAxes ax;
    ax.axis[1] = {0, 0, 0};
    CHECK_THROWS_AS(cpu::toDavenport<double>(q, ax, out), quatvk::InvalidArgument);
    ax.axis[1] = {0, std::nan(""), 1};
    CHECK_THROWS_AS(cpu::toDavenport<double>(q, ax, out), quatvk::InvalidArgument);
    ax.axis[1] = {0.1, 1, 0};  // not orthogonal to axes[0]
    CHECK_THROWS_WITH(cpu::toDavenport<double>(q, ax, out), Catch::Contains("Consecutive axes must be orthogonal"));
    ax.axis[1] = {0, 1, 0};
    ax.axis[2] = {0, 1, 1};  // not orthogonal to axes[1]
    CHECK_THROWS_AS(cpu::toDavenport<double>(q, ax, out), quatvk::InvalidArgument);
    ax.axis[2] = {1, 0, 1};  // fine: n3 at 45 degrees to n1
    CHECK_NOTHROW(cpu::toDavenport<double>(q, ax, out));
    std::vector<Vec3d> wrong(2);
    CHECK_THROWS_AS(cpu::toDavenport<double>(q, ax, wrong), quatvk::InvalidArgument);
}

namespace {

/// GPU angles against the CPU reference on the same float input: within kAngleTol (mod 2 pi) where
/// neither flags gimbal lock; where either does, both rotations recomposed equal the input.
void checkGpu(quatvk::Context& ctx, const std::vector<Quat>& q, const DavenportAxes& ax) {
    const std::size_t n = q.size();
    std::vector<Vec3> got(n), ref(n);
    std::vector<std::uint8_t> gg(n, 7), gr(n);
    quatvk::gpu::toDavenport(ctx, q, ax, got, gg);
    cpu::toDavenport<float>(q, ax, ref, gr);
    double worst = 0;
    for (std::size_t i = 0; i < n; ++i) {
        INFO("item " << i << " of " << n);
        REQUIRE(gg[i] <= 1);
        const Vec3d a{got[i].x, got[i].y, got[i].z}, b{ref[i].x, ref[i].y, ref[i].z};
        if (gg[i] || gr[i]) {
            CHECK(rotationDistance(compose(ax, a), quatvk_test::toD(q[i])) <= 4 * quatvk::kAngleTol);
            continue;
        }
        worst = std::max({worst, wrapDiff(a.x, b.x), wrapDiff(a.y, b.y), wrapDiff(a.z, b.z)});
    }
    CHECK(worst <= quatvk::kAngleTol);
}

}  // namespace

TEST_CASE("gpu: toDavenport matches the CPU reference (N = 0, 1, around the workgroup size, gimbal lock)",
          "[gpu][davenport]") {
    quatvk::Context& ctx = quatvk_test::gpu();
    for (const DavenportAxes& ax : axesSets()) {
        for (std::size_t n : {0u, 1u, 63u, 64u, 65u, 1001u}) {
            INFO("n = " << n);
            checkGpu(ctx, quatvk_test::randomQuats(n, unsigned(n) + 1), ax);
        }
        // exact gimbal locks of these axes: flagged by both sides, third angle 0
        const Vec3d n1 = unitv(ax.axis[0]), n3 = unitv(ax.axis[2]);
        const double lam = std::acos(std::clamp(n1.x * n3.x + n1.y * n3.y + n1.z * n3.z, -1.0, 1.0));
        std::vector<Quat> locked;
        for (double b : {-lam, kPi - lam, lam, lam - kPi})
            for (double a : {-2.5, 0.3, 1.9}) locked.push_back(quatvk_test::toF(compose(ax, {a, b, 0.7})));
        checkGpu(ctx, locked, ax);
        // next to the locks the outer angles are atan2 of small components: the kernel's compensated
        // products keep them within the contract (a plain float dot product was 6e-5 rad off)
        std::vector<Quat> near;
        for (double b : {-lam, kPi - lam, lam, lam - kPi})
            for (double delta : {-3e-2, -1e-2, -1e-3, 1e-4, 1e-3, 1e-2, 3e-2})
                for (double a : {-2.5, 1.9}) near.push_back(quatvk_test::toF(compose(ax, {a, b + delta, -0.7})));
        checkGpu(ctx, near, ax);
        std::vector<Vec3> got(locked.size());
        std::vector<std::uint8_t> gg(locked.size()), gr(locked.size());
        std::vector<Vec3> ref(locked.size());
        quatvk::gpu::toDavenport(ctx, locked, ax, got, gg);
        cpu::toDavenport<float>(locked, ax, ref, gr);
        int locks = 0;
        for (std::size_t i = 0; i < locked.size(); ++i) {
            if (gr[i]) {
                ++locks;
                CHECK(gg[i] == 1);
                CHECK(got[i].z == 0.0f);
            }
        }
        CHECK(locks >= 6);
    }
}

TEST_CASE("gpu: toDavenport over many chunks, without a gimbal span, and bad axes refused", "[gpu][davenport]") {
    quatvk::Context small = quatvk_test::makeContext(quatvk_test::contextOptions("small"));
    std::mt19937 rng(9);
    const DavenportAxes ax = randomAxes(rng, true);
    checkGpu(small, quatvk_test::randomQuats(3000, 4), ax);
    const std::vector<Quat> q = quatvk_test::randomQuats(100, 5);
    std::vector<Vec3> a(100), b(100);
    quatvk::gpu::toDavenport(small, q, ax, a);
    cpu::toDavenport<float>(q, ax, b);
    for (std::size_t i = 0; i < q.size(); ++i)
        CHECK(std::max({wrapDiff(a[i].x, b[i].x), wrapDiff(a[i].y, b[i].y), wrapDiff(a[i].z, b[i].z)}) <=
              quatvk::kAngleTol);
    DavenportAxes bad = ax;
    bad.axis[2] = bad.axis[1];
    CHECK_THROWS_AS(quatvk::gpu::toDavenport(small, q, bad, a), quatvk::InvalidArgument);
    std::vector<Vec3> shortOut(99);
    CHECK_THROWS_AS(quatvk::gpu::toDavenport(small, q, ax, shortOut), quatvk::InvalidArgument);
}
