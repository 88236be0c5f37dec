// CPU reference: modified Rodrigues parameters (MRP), p = axis * tan(angle / 4), scipy's as_mrp /
// from_mrp. All arithmetic in double, through the angle (atan2, tan, sin, cos), not the rational
// formulas the shaders use (shaders/quat.glsl: qvk_to_mrp, qvk_from_mrp), so that the two are
// independent.
#include <cmath>

#include "cpu/detail.hpp"
#include "quatvk/cpu.hpp"

namespace quatvk::cpu {

using namespace detail;

namespace {

/// The MRP of q/|q| with |p| <= 1: from the canonical q (w >= 0), half the angle a = atan2(|v|, w)
/// in [0, pi/2], p = v / |v| * tan(a / 2). The identity gives 0; a zero quaternion NaN.
Vec3d quatToMrp(Quatd q) {
    q = canonical(q);
    const double s = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z);
    if (s == 0.0) return q.w > 0.0 ? Vec3d{0, 0, 0} : nanVec();
    const double k = std::tan(0.5 * std::atan2(s, q.w)) / s;
    return {q.x * k, q.y * k, q.z * k};
}

/// The rotation of the MRP p: angle 4 atan|p| about p / |p|, with the canonical sign.
Quatd mrpToQuat(const Vec3d& p) {
    const double n = std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z);  // finite: float32 inputs
    if (n == 0.0) return {0, 0, 0, 1};
    const double h = 2.0 * std::atan(n);  // half the angle, in [0, pi)
    const double k = std::sin(h) / n;
    return canonical(Quatd{p.x * k, p.y * k, p.z * k, std::cos(h)});
}

}  // namespace

template <class T> void toMrp(std::span<const QuatT<T>> q, std::span<Vec3T<T>> out) {
    checkSize("cpu::toMrp", "out", out.size(), q.size(), "size of q");
    for (std::size_t i = 0; i < q.size(); ++i) {
        const Quatd d = load(q[i]);
        out[i] = storeVec<T>(finite(d) ? quatToMrp(d) : nanVec());
    }
}

template <class T> void fromMrp(std::span<const Vec3T<T>> p, std::span<QuatT<T>> out) {
    checkSize("cpu::fromMrp", "out", out.size(), p.size(), "size of p");
    for (std::size_t i = 0; i < p.size(); ++i) {
        const Vec3d d = load(p[i]);
        out[i] = store<T>(finite(d) ? mrpToQuat(d) : nanQuat());
    }
}

#define QUATVK_INSTANTIATE(T)                                               \
    template void toMrp<T>(std::span<const QuatT<T>>, std::span<Vec3T<T>>); \
    template void fromMrp<T>(std::span<const Vec3T<T>>, std::span<QuatT<T>>);

QUATVK_INSTANTIATE(float)
QUATVK_INSTANTIATE(double)

#undef QUATVK_INSTANTIATE

}  // namespace quatvk::cpu
