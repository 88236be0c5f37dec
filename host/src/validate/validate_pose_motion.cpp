// The validation rows of screw motion (quatvk/pose_motion.hpp; declared in validate_pose.hpp).
#include <algorithm>
#include <cmath>
#include <random>

#include "quatvk/compare.hpp"
#include "quatvk/pose_motion.hpp"
#include "quatvk/tolerances.hpp"
#include "validate_pose.hpp"
#include "validate_row.hpp"

namespace quatvk {
namespace {

/// b: the pose a moved by a relative rotation of every kind (random, 1e-7 rad, a half-turn, pi -
/// 1e-6, none) and a translation; every fifth quaternion negated (q and -q).
Pose partner(const Pose& a, std::size_t i, std::mt19937_64& rng) {
    std::normal_distribution<double> g(0, 1);
    std::uniform_real_distribution<double> u(-10, 10);
    const double kPi = 3.14159265358979323846;
    const double angle = i % 5 == 0   ? 1e-7
                         : i % 5 == 1 ? kPi
                         : i % 5 == 2 ? kPi - 1e-6
                         : i % 5 == 3 ? 0.0
                                      : 3 * std::fabs(g(rng));
    const double x = g(rng), y = g(rng), z = g(rng), n = std::sqrt(x * x + y * y + z * z);
    const double s = std::sin(angle / 2) / n;
    const Quatd r{x * s, y * s, z * s, std::cos(angle / 2)};
    const Quat& p = a.q;
    const Quatd q{p.w * r.x + p.x * r.w + p.y * r.z - p.z * r.y, p.w * r.y - p.x * r.z + p.y * r.w + p.z * r.x,
                  p.w * r.z + p.x * r.y - p.y * r.x + p.z * r.w, p.w * r.w - p.x * r.x - p.y * r.y - p.z * r.z};
    const double k = i % 5 == 0 ? 0.0 : 1.0, sg = i % 5 == 4 ? -1.0 : 1.0;
    return {{float(sg * q.x), float(sg * q.y), float(sg * q.z), float(sg * q.w)},
            {float(a.t.x + k * u(rng)), float(a.t.y + k * u(rng)), float(a.t.z + k * u(rng))}};
}

}  // namespace

void appendSclerpRows(Context& ctx, std::span<const Quat> q, std::vector<ValidationRow>& rows) {
    const std::vector<Pose> a = validationPoses(q);
    const std::size_t n = a.size();
    std::mt19937_64 rng(11);
    std::vector<Pose> b(n);
    for (std::size_t i = 0; i < n; ++i) b[i] = partner(a[i], i, rng);
    std::uniform_real_distribution<double> u01(0, 1), ext(-3, 4);
    // t in [0, 1] (the ends every seventh), then outside (the host's double beyond +-4)
    for (int outside = 0; outside < 2; ++outside) {
        std::vector<float> t(n);
        for (std::size_t i = 0; i < n; ++i)
            t[i] = outside ? float(i % 9 == 0 ? 40 * ext(rng) : ext(rng))
                           : (i % 7 == 0   ? 0.0f
                              : i % 7 == 1 ? 1.0f
                                           : float(u01(rng)));
        std::vector<Pose> got(n);
        gpu::poseSclerp(ctx, a, b, t, got);
        // held to kPoseTol * max(1, |t|, |1 - t|): the row shows the error in those units
        detail::RowTracker tr(outside ? "poseSclerp (t outside [0, 1], per max(1, |t|, |1 - t|))" : "poseSclerp",
                              kPoseTol);
        for (std::size_t i = 0; i < n; ++i) {
            const double ti = t[i], scale = std::max({1.0, std::fabs(ti), std::fabs(1 - ti)});
            tr.add(compare::sclerp(got[i], toD(a[i]), toD(b[i]), ti) / scale, i, [&] {
                return "a " + fmt(a[i]) + " b " + fmt(b[i]) + " t " + std::to_string(ti) + " gpu " + fmt(got[i]) +
                       " cpu " + fmt(cpu::sclerpOne(toD(a[i]), toD(b[i]), ti));
            });
        }
        rows.push_back(tr.done(n));
    }
    {
        // posePow of the poses, one exponent
        const float t1[1] = {-0.6f};
        std::vector<Pose> got(n);
        gpu::posePow(ctx, b, t1, got);
        detail::RowTracker tr("posePow (one t)", kPoseTol);
        for (std::size_t i = 0; i < n; ++i)
            tr.add(compare::sclerp(got[i], Posed::identity(), toD(b[i]), t1[0]) / 1.6, i,
                   [&] { return "pose " + fmt(b[i]) + " gpu " + fmt(got[i]); });
        rows.push_back(tr.done(n));
    }
}

}  // namespace quatvk
