// Error measures of the rigid transforms (quatvk/pose.hpp: compare::pose, matrix4, expCoords,
// dualQuat). A NaN anywhere gives NaN.
#include <cmath>
#include <numbers>

#include "cpu/detail.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/pose.hpp"
#include "quatvk/tolerances.hpp"

namespace quatvk::compare {
namespace {

using cpu::detail::maxNan;

double len(double x, double y, double z) { return std::sqrt(x * x + y * y + z * z); }
/// max |got - s ref| over n values.
double diff(const float* got, const double* ref, int n, double s) {
    double e = 0;
    for (int k = 0; k < n; ++k) e = maxNan(e, std::fabs(double(got[k]) - s * ref[k]));
    return e;
}

}  // namespace

double pose(const Pose& got, const Posed& ref) {
    const double tq = quat(got.q, ref.q, true);  // -q accepted where w is within kQuatTol of 0
    const double tt = diff(&got.t.x, &ref.t.x, 3, 1) / maxNan(1.0, len(ref.t.x, ref.t.y, ref.t.z));
    return maxNan(tq, tt);
}

double matrix4(const Mat4& got, const Mat4d& ref) {
    double e = 0;
    const double scale = maxNan(1.0, len(ref.m[3], ref.m[7], ref.m[11]));
    for (int k = 0; k < 16; ++k) {
        const double d = std::fabs(double(got.m[k]) - ref.m[k]);
        e = maxNan(e, k % 4 == 3 && k < 12 ? d / scale : d);
    }
    return e;
}

double expCoords(const ExpCoords& got, const ExpCoordsd& ref) {
    const double er = rotvec(got.rotvec, ref.rotvec);
    double ev = diff(&got.v.x, &ref.v.x, 3, 1);
    const double angle = len(ref.rotvec.x, ref.rotvec.y, ref.rotvec.z);
    const double dPlus = diff(&got.rotvec.x, &ref.rotvec.x, 3, 1), dMinus = diff(&got.rotvec.x, &ref.rotvec.x, 3, -1);
    if (std::numbers::pi - angle < kAntipodalEps && dMinus < dPlus) {
        // The result took -phi: its v is J_l(-phi)^-1 t = v + phi x t (the series c2 is even in phi).
        Posed p;
        cpu::poseFromExpCoords<double>(std::span(&ref, 1), std::span(&p, 1));
        const Vec3d& f = ref.rotvec;
        const double alt[3] = {ref.v.x + (f.y * p.t.z - f.z * p.t.y), ref.v.y + (f.z * p.t.x - f.x * p.t.z),
                               ref.v.z + (f.x * p.t.y - f.y * p.t.x)};
        ev = diff(&got.v.x, alt, 3, 1);
    }
    return maxNan(er, ev / maxNan(1.0, len(ref.v.x, ref.v.y, ref.v.z)));
}

double dualQuat(const DualQuat& got, const DualQuatd& ref) {
    const double d = double(got.real.x) * ref.real.x + double(got.real.y) * ref.real.y +
                     double(got.real.z) * ref.real.z + double(got.real.w) * ref.real.w;
    const double s = d < 0 ? -1 : 1;
    const double scale = maxNan(1.0, 2 * std::sqrt(ref.dual.x * ref.dual.x + ref.dual.y * ref.dual.y +
                                                   ref.dual.z * ref.dual.z + ref.dual.w * ref.dual.w));
    const double e = maxNan(diff(&got.real.x, &ref.real.x, 4, s), diff(&got.dual.x, &ref.dual.x, 4, s) / scale);
    return d != d ? d : e;
}

}  // namespace quatvk::compare
