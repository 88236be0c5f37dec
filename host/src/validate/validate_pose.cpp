// The validation rows of the rigid transforms (see validate_pose.hpp).
#include "validate_pose.hpp"

#include <cmath>
#include <random>
#include <sstream>

#include "quatvk/compare.hpp"
#include "quatvk/tolerances.hpp"
#include "validate_row.hpp"

namespace quatvk {
namespace {

std::string floats(const float* f, int n) {
    std::ostringstream os;
    os.precision(9);
    os << "(";
    for (int i = 0; i < n; ++i) os << (i ? ", " : "") << double(f[i]);
    return os.str() + ")";
}
std::string doubles(const double* f, int n) {
    std::ostringstream os;
    os.precision(12);
    os << "(";
    for (int i = 0; i < n; ++i) os << (i ? ", " : "") << f[i];
    return os.str() + ")";
}
std::string fmt(const Vec3& v) { return floats(&v.x, 3); }
std::string fmt(const Vec3d& v) { return doubles(&v.x, 3); }
Vec3d vd(const Vec3& v) { return {v.x, v.y, v.z}; }

}  // namespace

std::vector<Pose> validationPoses(std::span<const Quat> q) {
    std::vector<Pose> p(q.size());
    for (std::size_t i = 0; i < q.size(); ++i) {
        const double k = i % 5 == 0 ? 0.0 : std::pow(10.0, double(i % 7) / 4 - 0.5);  // 0, 0.3 .. 10
        p[i] = {q[i],
                {float(k * std::sin(0.7 * double(i))), float(-k * std::cos(1.3 * double(i))),
                 float(k * std::sin(2.1 * double(i) + 0.4))}};
    }
    return p;
}

Posed toD(const Pose& p) { return {{p.q.x, p.q.y, p.q.z, p.q.w}, {p.t.x, p.t.y, p.t.z}}; }
Mat4d toD(const Mat4& m) {
    Mat4d d;
    for (int k = 0; k < 16; ++k) d.m[k] = m.m[k];
    return d;
}
ExpCoordsd toD(const ExpCoords& e) { return {vd(e.rotvec), vd(e.v)}; }
DualQuatd toD(const DualQuat& d) {
    return {{d.real.x, d.real.y, d.real.z, d.real.w}, {d.dual.x, d.dual.y, d.dual.z, d.dual.w}};
}
std::string fmt(const Pose& p) { return floats(&p.q.x, 4) + floats(&p.t.x, 3); }
std::string fmt(const Mat4& m) { return floats(m.m, 16); }
std::string fmt(const ExpCoords& e) { return floats(&e.rotvec.x, 3) + floats(&e.v.x, 3); }
std::string fmt(const DualQuat& d) { return floats(&d.real.x, 4) + floats(&d.dual.x, 4); }
std::string fmt(const Posed& p) { return doubles(&p.q.x, 4) + doubles(&p.t.x, 3); }
std::string fmt(const Mat4d& m) { return doubles(m.m, 16); }
std::string fmt(const ExpCoordsd& e) { return doubles(&e.rotvec.x, 3) + doubles(&e.v.x, 3); }
std::string fmt(const DualQuatd& d) { return doubles(&d.real.x, 4) + doubles(&d.dual.x, 4); }

void appendPoseRows(Context& ctx, std::span<const Quat> q, std::vector<ValidationRow>& rows) {
    const std::vector<Pose> poses = validationPoses(q);
    const std::size_t n = poses.size();
    std::vector<Posed> pd(n);
    for (std::size_t i = 0; i < n; ++i) pd[i] = toD(poses[i]);
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-10, 10);
    std::vector<Vec3> p(n), got(n);
    std::vector<Vec3d> ppd(n), ref(n);
    for (std::size_t i = 0; i < n; ++i) {
        p[i] = {float(u(rng)), float(u(rng)), float(u(rng))};
        ppd[i] = vd(p[i]);
    }
    for (int inv = 0; inv < 2; ++inv)
        for (int bc = 0; bc < 2; ++bc) {
            std::span<const Pose> g = bc ? std::span<const Pose>(poses).last(1) : std::span<const Pose>(poses);
            std::span<const Posed> c = bc ? std::span<const Posed>(pd).last(1) : std::span<const Posed>(pd);
            if (inv) {
                gpu::poseApplyInverse(ctx, g, p, got);
                cpu::poseApplyInverse<double>(c, ppd, ref);
            } else {
                gpu::poseApply(ctx, g, p, got);
                cpu::poseApply<double>(c, ppd, ref);
            }
            std::string name = inv ? "poseApplyInverse" : "poseApply";
            detail::RowTracker t(bc ? name + " (one pose)" : name, kPointRelTol);
            for (std::size_t i = 0; i < n; ++i)
                t.add(compare::point(got[i], ref[i]), i,
                      [&] { return "p " + fmt(p[i]) + " gpu " + fmt(got[i]) + " cpu " + fmt(ref[i]); });
            rows.push_back(t.done(n));
        }
    {
        std::vector<Pose> b(poses.rbegin(), poses.rend()), gc(n);
        std::vector<Posed> bd(pd.rbegin(), pd.rend()), cc(n);
        for (int bc = 0; bc < 2; ++bc) {
            std::span<const Pose> a = bc ? std::span<const Pose>(poses).last(1) : std::span<const Pose>(poses);
            std::span<const Posed> ad = bc ? std::span<const Posed>(pd).last(1) : std::span<const Posed>(pd);
            gpu::poseCompose(ctx, a, b, gc);
            cpu::poseCompose<double>(ad, bd, cc);
            detail::RowTracker t(bc ? "poseCompose (broadcast a)" : "poseCompose", kPoseTol);
            for (std::size_t i = 0; i < n; ++i)
                t.add(compare::pose(gc[i], cc[i]), i,
                      [&] { return "b " + fmt(b[i]) + " gpu " + fmt(gc[i]) + " cpu " + fmt(cc[i]); });
            rows.push_back(t.done(n));
        }
    }
    {
        // Rotation vectors of every length up to 1e4 rad (the host's large angles above 16 rad).
        std::vector<ExpCoords> e(n);
        std::vector<ExpCoordsd> ed(n);
        std::vector<Pose> gp(n);
        std::vector<Posed> cp(n);
        std::uniform_real_distribution<double> lg(-3, 4);
        for (std::size_t i = 0; i < n; ++i) {
            Vec3d d{u(rng), u(rng), u(rng)};
            const double s = std::pow(10.0, lg(rng)) / std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
            e[i] = {{float(d.x * s), float(d.y * s), float(d.z * s)}, {float(u(rng)), float(u(rng)), float(u(rng))}};
            ed[i] = toD(e[i]);
        }
        gpu::poseFromExpCoords(ctx, e, gp);
        cpu::poseFromExpCoords<double>(ed, cp);
        // t = J_l(phi) v has |t| up to about |v|: held relative to max(1, |t|) as every pose.
        detail::RowTracker t("poseFromExpCoords (any angle)", kPoseTol);
        for (std::size_t i = 0; i < n; ++i)
            t.add(compare::pose(gp[i], cp[i]), i,
                  [&] { return "e " + fmt(e[i]) + " gpu " + fmt(gp[i]) + " cpu " + fmt(cp[i]); });
        rows.push_back(t.done(n));
    }
}

}  // namespace quatvk
