// CPU reference: conversions between quaternions and rotation matrices, rotation vectors,
// axis-angle pairs and Euler angles. All arithmetic in double; see cpu.hpp for the contract.
//
// Choices the header leaves open (documented here once):
//  - Every quaternion -> X conversion uses the rotation of q/|q|. toRotvec, toAxisAngle and toEuler
//    first bring q to its canonical sign (canonical()), so q and -q give bitwise identical results;
//    a zero quaternion gives NaNs.
//  - Every X -> quaternion conversion returns the canonical sign (w >= 0).
//  - Euler angles follow scipy.spatial.transform.Rotation exactly: the direct method of Bernardes &
//    Viollet (2022) as scipy implements it in `_compute_euler_from_quat`, scipy's ranges, and
//    scipy's gimbal-lock rule: when the middle angle is within kGimbalEps of 0 or pi (Tait-Bryan:
//    of -pi/2 or +pi/2), the third angle of the output is set to exactly 0 and the first angle
//    carries the whole rotation about the locked axis. This holds for intrinsic sequences too (the
//    algorithm runs on the reversed, extrinsic-equivalent sequence; the angle it zeroes is the one
//    that ends up third in the intrinsic output). Threshold: quatvk::kGimbalEps (scipy: 1e-7).
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <utility>

#include "cpu/detail.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/tolerances.hpp"

namespace quatvk::cpu {

using namespace detail;

namespace {

constexpr double kPi = std::numbers::pi;

// ---- matrices --------------------------------------------------------------------------------------

/// Shepperd / Markley: each branch computes 4*c*q for the component c of largest magnitude, read
/// from the largest of trace, m00, m11, m22, so the divisor is never small (no failure near 180
/// degrees as with the trace-only formula).
Quatd matrixToQuat(const Mat3d& m) {
    const double tr = m(0, 0) + m(1, 1) + m(2, 2);
    int best = 3;  // 3 = trace, else the diagonal index
    double bestValue = tr;
    for (int i = 0; i < 3; ++i)
        if (m(i, i) > bestValue) {
            bestValue = m(i, i);
            best = i;
        }
    Quatd q{};
    if (best == 3) {
        q = {m(2, 1) - m(1, 2), m(0, 2) - m(2, 0), m(1, 0) - m(0, 1), 1.0 + tr};
    } else {
        const int i = best, j = (i + 1) % 3, k = (j + 1) % 3;
        component(q, i) = 1.0 + 2.0 * m(i, i) - tr;
        component(q, j) = m(i, j) + m(j, i);
        component(q, k) = m(i, k) + m(k, i);
        q.w = m(k, j) - m(j, k);
    }
    return canonical(normalized(q));
}

// ---- rotation vectors and axis-angle ------------------------------------------------------------------

// Below this angle ratio the Taylor series are used; their first omitted terms are < 1e-18
// relative, far below double rounding.
constexpr double kSmall = 1e-3;

Vec3d quatToRotvec(Quatd q) {
    q = canonical(q);
    const double s = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z);
    double f;  // rotvec = f * (x, y, z)
    if (s < kSmall * q.w) {
        // angle/s = 2 atan(t)/(w t) with t = s/w: atan(t)/t = 1 - t^2/3 + t^4/5 - ...
        const double t2 = (s / q.w) * (s / q.w);
        f = (2.0 / q.w) * (1.0 - t2 * (1.0 / 3.0 - t2 * (1.0 / 5.0)));
    } else {
        f = 2.0 * std::atan2(s, q.w) / s;  // defined at pi (w = 0): f = pi/s
    }
    return {f * q.x, f * q.y, f * q.z};
}

Quatd rotvecToQuat(const Vec3d& v) {
    const double t2 = v.x * v.x + v.y * v.y + v.z * v.z;
    const double theta = std::sqrt(t2);
    double k;  // sin(theta/2)/theta
    if (theta < kSmall) k = 0.5 - t2 * (1.0 / 48.0 - t2 * (1.0 / 3840.0));
    else k = std::sin(0.5 * theta) / theta;
    return canonical(Quatd{k * v.x, k * v.y, k * v.z, std::cos(0.5 * theta)});
}

AxisAngled quatToAxisAngle(Quatd q) {
    q = canonical(q);
    const double s = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z);
    if (s == 0.0) {
        if (q.w == 0.0) {  // zero quaternion
            const double nan = std::numeric_limits<double>::quiet_NaN();
            return {nan, nan, nan, nan};
        }
        return {1.0, 0.0, 0.0, 0.0};  // identity
    }
    return {q.x / s, q.y / s, q.z / s, 2.0 * std::atan2(s, q.w)};
}

Quatd axisAngleToQuat(const AxisAngled& a) {
    const double n = std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z);
    if (n == 0.0) return Quatd::identity();
    const double k = std::sin(0.5 * a.angle) / n;
    return canonical(Quatd{k * a.x, k * a.y, k * a.z, std::cos(0.5 * a.angle)});
}

// ---- Euler angles --------------------------------------------------------------------------------------

void requireValidSeq(const char* op, const EulerSeq& seq) {
    const auto* a = seq.axis;
    if (a[0] <= 2 && a[1] <= 2 && a[2] <= 2 && a[1] != a[0] && a[1] != a[2]) return;
    throw InvalidArgument(std::string(op) + ": invalid Euler sequence (axes " + std::to_string(a[0]) + ", " +
                          std::to_string(a[1]) + ", " + std::to_string(a[2]) +
                          "): each axis must be 0, 1 or 2 and the middle axis must differ from "
                          "the first and the third");
}

/// Bernardes & Viollet (2022), direct from the quaternion, with scipy's conventions. Returns true
/// at gimbal lock.
bool quatToEuler(Quatd q, const EulerSeq& seq, Vec3d& out) {
    q = canonical(q);
    const bool extrinsic = !seq.intrinsic;
    // The method is stated for extrinsic sequences; an intrinsic sequence is the extrinsic one
    // with the axes (and the angles) reversed.
    int i = seq.axis[0], j = seq.axis[1], k = seq.axis[2];
    if (!extrinsic) std::swap(i, k);
    const bool symmetric = i == k;
    if (symmetric) k = 3 - i - j;                      // the axis not used
    const int sign = (i - j) * (j - k) * (k - i) / 2;  // +1 even permutation, -1 odd

    const double qi = component(q, i), qj = component(q, j), qk = component(q, k) * sign;
    double a, b, c, d;
    if (symmetric) {
        a = q.w;
        b = qi;
        c = qj;
        d = qk;
    } else {  // rotate the Tait-Bryan case onto a proper one (offset pi/2 on the middle angle)
        a = q.w - qj;
        b = qi + qk;
        c = qj + q.w;
        d = qk - qi;
    }
    // -0 becomes +0 (x + 0.0; no -ffast-math here): the angles do not depend on the signs of zero
    // components, so exact half-turns give +pi whatever the zeros' signs (std::atan2(-0, -1) would
    // be -pi), as in the shaders' qvk_atan2.
    a += 0.0;
    b += 0.0;
    c += 0.0;
    d += 0.0;

    double ang[3];
    const bool locked = halfAngleAngles(a, b, c, d, extrinsic, ang);
    const int third = extrinsic ? 2 : 0;
    if (!symmetric) {
        ang[third] *= sign;
        ang[1] -= 0.5 * kPi;
    }
    out = {wrapPi(ang[0]), wrapPi(ang[1]), wrapPi(ang[2])};
    return locked;
}

/// Extrinsic "abc" (t0, t1, t2): R = R_c(t2) R_b(t1) R_a(t0); intrinsic "ABC": R = R_a(t0) R_b(t1) R_c(t2).
Quatd eulerToQuat(const Vec3d& t, const EulerSeq& seq) {
    const Quatd q0 = elementary(seq.axis[0], t.x);
    const Quatd q1 = elementary(seq.axis[1], t.y);
    const Quatd q2 = elementary(seq.axis[2], t.z);
    const Quatd q = seq.intrinsic ? mul(mul(q0, q1), q2) : mul(mul(q2, q1), q0);
    return canonical(q);
}

}  // namespace

// ---- public entry points ----------------------------------------------------------------------------

template <class T> void toMatrix(std::span<const QuatT<T>> q, std::span<Mat3T<T>> out) {
    checkSize("cpu::toMatrix", "out", out.size(), q.size(), "size of q");
    for (std::size_t i = 0; i < q.size(); ++i) {
        const Quatd d = load(q[i]);
        out[i] = storeMat<T>(finite(d) ? quatToMatrix(d) : nanMat());
    }
}

template <class T> void fromMatrix(std::span<const Mat3T<T>> m, std::span<QuatT<T>> out) {
    checkSize("cpu::fromMatrix", "out", out.size(), m.size(), "size of m");
    for (std::size_t i = 0; i < m.size(); ++i) {
        const Mat3d d = load(m[i]);
        out[i] = store<T>(finite(d) ? matrixToQuat(d) : nanQuat());
    }
}

template <class T> void toRotvec(std::span<const QuatT<T>> q, std::span<Vec3T<T>> out) {
    checkSize("cpu::toRotvec", "out", out.size(), q.size(), "size of q");
    for (std::size_t i = 0; i < q.size(); ++i) {
        const Quatd d = load(q[i]);
        out[i] = storeVec<T>(finite(d) ? quatToRotvec(d) : nanVec());
    }
}

template <class T> void fromRotvec(std::span<const Vec3T<T>> v, std::span<QuatT<T>> out) {
    checkSize("cpu::fromRotvec", "out", out.size(), v.size(), "size of v");
    for (std::size_t i = 0; i < v.size(); ++i) {
        const Vec3d d = load(v[i]);
        out[i] = store<T>(finite(d) ? rotvecToQuat(d) : nanQuat());
    }
}

template <class T> void toAxisAngle(std::span<const QuatT<T>> q, std::span<AxisAngleT<T>> out) {
    checkSize("cpu::toAxisAngle", "out", out.size(), q.size(), "size of q");
    for (std::size_t i = 0; i < q.size(); ++i) {
        const Quatd d = load(q[i]);
        out[i] = storeAxisAngle<T>(finite(d) ? quatToAxisAngle(d) : nanAxisAngle());
    }
}

template <class T> void fromAxisAngle(std::span<const AxisAngleT<T>> a, std::span<QuatT<T>> out) {
    checkSize("cpu::fromAxisAngle", "out", out.size(), a.size(), "size of a");
    for (std::size_t i = 0; i < a.size(); ++i) {
        const AxisAngled d = load(a[i]);
        out[i] = store<T>(finite(d) ? axisAngleToQuat(d) : nanQuat());
    }
}

template <class T>
void toEuler(std::span<const QuatT<T>> q, EulerSeq seq, std::span<Vec3T<T>> angles, std::span<std::uint8_t> gimbal) {
    requireValidSeq("toEuler", seq);
    checkSize("cpu::toEuler", "angles", angles.size(), q.size(), "size of q");
    if (!gimbal.empty()) checkSize("cpu::toEuler", "gimbal", gimbal.size(), q.size(), "size of q, or empty");
    for (std::size_t i = 0; i < q.size(); ++i) {
        Vec3d e = nanVec();
        const Quatd d = load(q[i]);
        const bool locked = finite(d) && quatToEuler(d, seq, e);
        angles[i] = storeVec<T>(e);
        if (!gimbal.empty()) gimbal[i] = locked ? 1 : 0;
    }
}

template <class T> void fromEuler(std::span<const Vec3T<T>> angles, EulerSeq seq, std::span<QuatT<T>> out) {
    requireValidSeq("fromEuler", seq);
    checkSize("cpu::fromEuler", "out", out.size(), angles.size(), "size of angles");
    for (std::size_t i = 0; i < angles.size(); ++i) {
        const Vec3d d = load(angles[i]);
        out[i] = store<T>(finite(d) ? eulerToQuat(d, seq) : nanQuat());
    }
}

#define QUATVK_INSTANTIATE(T)                                                                                    \
    template void toMatrix<T>(std::span<const QuatT<T>>, std::span<Mat3T<T>>);                                   \
    template void fromMatrix<T>(std::span<const Mat3T<T>>, std::span<QuatT<T>>);                                 \
    template void toRotvec<T>(std::span<const QuatT<T>>, std::span<Vec3T<T>>);                                   \
    template void fromRotvec<T>(std::span<const Vec3T<T>>, std::span<QuatT<T>>);                                 \
    template void toAxisAngle<T>(std::span<const QuatT<T>>, std::span<AxisAngleT<T>>);                           \
    template void fromAxisAngle<T>(std::span<const AxisAngleT<T>>, std::span<QuatT<T>>);                         \
    template void toEuler<T>(std::span<const QuatT<T>>, EulerSeq, std::span<Vec3T<T>>, std::span<std::uint8_t>); \
    template void fromEuler<T>(std::span<const Vec3T<T>>, EulerSeq, std::span<QuatT<T>>);

QUATVK_INSTANTIATE(float)
QUATVK_INSTANTIATE(double)

#undef QUATVK_INSTANTIATE

}  // namespace quatvk::cpu
