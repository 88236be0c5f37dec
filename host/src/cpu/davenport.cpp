// Davenport angles in double (see quatvk/davenport.hpp): Shuster & Markley's generalisation of the
// Euler angles, in the form scipy 1.16 uses (Bernardes & Viollet's extraction after rotating the
// sequence onto a symmetric one by lambda about the second axis).
#include <cmath>
#include <numbers>
#include <string>

#include "cpu/davenport_frame.hpp"
#include "cpu/detail.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/davenport.hpp"
#include "quatvk/tolerances.hpp"

namespace quatvk {
namespace {

double dot3(const Vec3d& a, const Vec3d& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
Vec3d cross3(const Vec3d& a, const Vec3d& b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
Vec3d neg3(const Vec3d& a) { return {-a.x, -a.y, -a.z}; }
bool finite3(const Vec3d& a) { return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z); }

Vec3d unit(const char* op, const Vec3d& a, int i) {
    const double n = std::sqrt(dot3(a, a));
    if (!finite3(a) || !(n > 0) || !std::isfinite(n))
        throw InvalidArgument(std::string(op) + ": axes[" + std::to_string(i) +
                              "] must be a finite vector of non-zero length");
    return {a.x / n, a.y / n, a.z / n};
}

/// The angles of one rotation (unit or not, any sign); returns true at gimbal lock.
bool davenportAngles(const cpu::detail::DavenportFrame& f, Quatd q, Vec3d& out) {
    using namespace cpu::detail;
    q = canonical(q);
    const Quatd t = mul(f.qLambda, q);
    const Vec3d v{t.x, t.y, t.z};
    // -0 becomes +0 (as in toEuler): exact half-turns give +pi whatever the zeros' signs
    const double a = t.w + 0.0, b = dot3(v, f.n1) + 0.0, c = dot3(v, f.n2) + 0.0, d = dot3(v, f.ncross) + 0.0;
    double ang[3];
    const bool locked = halfAngleAngles(a, b, c, d, f.extrinsic, ang);
    ang[1] -= f.lambda;
    for (double& x : ang) x = wrapPi(x);
    if (f.flip) ang[1] = -ang[1];
    out = {ang[0], ang[1], ang[2]};
    return locked;
}

}  // namespace

void checkDavenportAxes(const char* op, const DavenportAxes& axes) {
    const Vec3d n1 = unit(op, axes.axis[0], 0), n2 = unit(op, axes.axis[1], 1), n3 = unit(op, axes.axis[2], 2);
    if (std::fabs(dot3(n1, n2)) >= 1e-7 || std::fabs(dot3(n2, n3)) >= 1e-7)
        throw InvalidArgument(std::string(op) +
                              ": Consecutive axes must be orthogonal (axes[1] must be "
                              "orthogonal to axes[0] and axes[2])");
}

namespace cpu::detail {

DavenportFrame davenportFrame(const char* op, const DavenportAxes& axes) {
    checkDavenportAxes(op, axes);
    DavenportFrame f;
    f.extrinsic = !axes.intrinsic;
    Vec3d n1 = unit(op, axes.axis[0], 0), n2 = unit(op, axes.axis[1], 1), n3 = unit(op, axes.axis[2], 2);
    // The method is stated for extrinsic sequences: an intrinsic one is the extrinsic one reversed.
    if (axes.intrinsic) std::swap(n1, n3);
    Vec3d nc = cross3(n1, n2);
    double lambda = std::atan2(dot3(n3, nc), dot3(n3, n1));
    if (lambda < 0) {  // the alternative set of angles, as toEuler's for odd sequences
        n2 = neg3(n2);
        nc = neg3(nc);
        lambda = -lambda;
        f.flip = true;
    }
    f.n1 = n1;
    f.n2 = n2;
    f.ncross = nc;
    f.lambda = lambda;
    const double s = std::sin(0.5 * lambda);
    f.qLambda = {s * n2.x, s * n2.y, s * n2.z, std::cos(0.5 * lambda)};
    for (int k = 0; k < 4; ++k) {  // the columns of m: the images of the basis quaternions
        Quatd e{k == 0 ? 1.0 : 0.0, k == 1 ? 1.0 : 0.0, k == 2 ? 1.0 : 0.0, k == 3 ? 1.0 : 0.0};
        const Quatd t = mul(f.qLambda, e);
        const Vec3d v{t.x, t.y, t.z};
        f.m[0][k] = t.w;
        f.m[1][k] = dot3(v, n1);
        f.m[2][k] = dot3(v, n2);
        f.m[3][k] = dot3(v, nc);
    }
    return f;
}

}  // namespace cpu::detail

namespace cpu {

template <class T>
void toDavenport(std::span<const QuatT<T>> q, const DavenportAxes& axes, std::span<Vec3T<T>> angles,
                 std::span<std::uint8_t> gimbal) {
    const detail::DavenportFrame f = detail::davenportFrame("toDavenport", axes);
    quatvk::detail::checkSize("cpu::toDavenport", "angles", angles.size(), q.size(), "size of q");
    if (!gimbal.empty())
        quatvk::detail::checkSize("cpu::toDavenport", "gimbal", gimbal.size(), q.size(), "size of q, or empty");
    for (std::size_t i = 0; i < q.size(); ++i) {
        Vec3d e = detail::nanVec();
        const Quatd d = detail::load(q[i]);
        const bool locked =
            detail::finite(d) && (d.x != 0 || d.y != 0 || d.z != 0 || d.w != 0) && davenportAngles(f, d, e);
        angles[i] = detail::storeVec<T>(e);
        if (!gimbal.empty()) gimbal[i] = locked ? 1 : 0;
    }
}

template void toDavenport<float>(std::span<const Quat>, const DavenportAxes&, std::span<Vec3>, std::span<std::uint8_t>);
template void toDavenport<double>(std::span<const Quatd>, const DavenportAxes&, std::span<Vec3d>,
                                  std::span<std::uint8_t>);

}  // namespace cpu
}  // namespace quatvk
