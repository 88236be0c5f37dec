// CPU reference: rigid transforms (quatvk/pose.hpp). All arithmetic in double, independent of the
// shaders (shaders/pose.glsl). A NaN or infinity in an input element gives an all-NaN output
// element (poseFromMatrix4 refuses it). Outputs may alias inputs of the same type: each element is
// read completely before it is written, broadcast inputs are read once.
#include <cmath>

#include "cpu/detail.hpp"
#include "cpu/pose_checks.hpp"
#include "cpu/vec3d.hpp"
#include "quatvk/any_matrix.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/pose.hpp"

namespace quatvk::cpu {

using namespace detail;

namespace {

bool finite(const Posed& p) { return detail::finite(p.q) && detail::finite(p.t); }

template <class T> Posed load(const PoseT<T>& p) { return {detail::load(p.q), detail::load(p.t)}; }
template <class T> PoseT<T> storePose(const Posed& p) { return {store<T>(p.q), storeVec<T>(p.t)}; }
Posed nanPose() { return {nanQuat(), nanVec()}; }

/// The rotation of q/|q| applied to p.
Vec3d rot(const Quatd& q, const Vec3d& p) { return rotateUnit(normalized(q), p); }

/// J_l(phi)^-1 t (see poseToExpCoords): phi of the unit canonical quaternion u.
ExpCoordsd toExp(const Posed& p) {
    const Quatd u = canonical(normalized(p.q));
    const double s = std::sqrt(u.x * u.x + u.y * u.y + u.z * u.z);
    const double h = std::atan2(s, u.w), th = 2 * h;
    const Vec3d phi = s > 0 ? Vec3d{u.x * (th / s), u.y * (th / s), u.z * (th / s)} : Vec3d{0, 0, 0};
    const Vec3d v = leftJacobianInverseTimes(phi, h, u.w, s, p.t);
    return {phi, v};
}

/// t = J_l(phi) v with the unreduced phi; the rotation is fromRotvec's (any angle).
Posed fromExp(const ExpCoordsd& e) {
    const Vec3d& phi = e.rotvec;
    const Vec3d& v = e.v;
    Quatd q;
    fromRotvec<double>(std::span(&phi, 1), std::span(&q, 1));
    const Vec3d t = leftJacobianTimes(phi, std::sqrt(dot3(phi, phi)), v);
    return {q, t};
}

}  // namespace

template <class T>
void poseApply(std::span<const PoseT<T>> pose, std::span<const Vec3T<T>> p, std::span<Vec3T<T>> out) {
    const std::size_t n = p.size();
    checkBroadcast("cpu::poseApply", "pose", pose.size(), n, "size of p");
    checkSize("cpu::poseApply", "out", out.size(), n, "size of p");
    if (n == 0) return;
    const bool bc = pose.size() == 1;
    const Posed p0 = load(pose[0]);
    for (std::size_t i = 0; i < n; ++i) {
        const Posed x = bc ? p0 : load(pose[i]);
        const Vec3d pi = detail::load(p[i]);
        out[i] = storeVec<T>(finite(x) && detail::finite(pi) ? add(rot(x.q, pi), x.t) : nanVec());
    }
}

template <class T>
void poseApplyInverse(std::span<const PoseT<T>> pose, std::span<const Vec3T<T>> p, std::span<Vec3T<T>> out) {
    const std::size_t n = p.size();
    checkBroadcast("cpu::poseApplyInverse", "pose", pose.size(), n, "size of p");
    checkSize("cpu::poseApplyInverse", "out", out.size(), n, "size of p");
    if (n == 0) return;
    const bool bc = pose.size() == 1;
    const Posed p0 = load(pose[0]);
    for (std::size_t i = 0; i < n; ++i) {
        const Posed x = bc ? p0 : load(pose[i]);
        const Vec3d pi = detail::load(p[i]);
        out[i] = storeVec<T>(finite(x) && detail::finite(pi) ? rot(conj(x.q), sub(pi, x.t)) : nanVec());
    }
}

template <class T> void poseCompose(std::span<const PoseT<T>> a, std::span<const PoseT<T>> b, std::span<PoseT<T>> out) {
    const std::size_t n = out.size();
    checkBroadcast("cpu::poseCompose", "a", a.size(), n, "size of out");
    checkBroadcast("cpu::poseCompose", "b", b.size(), n, "size of out");
    if (n == 0) return;
    const bool bcA = a.size() == 1 && n != 1, bcB = b.size() == 1 && n != 1;
    const Posed a0 = load(a[0]), b0 = load(b[0]);
    for (std::size_t i = 0; i < n; ++i) {
        const Posed pa = bcA ? a0 : load(a[i]), pb = bcB ? b0 : load(b[i]);
        out[i] =
            storePose<T>(finite(pa) && finite(pb) ? Posed{mul(pa.q, pb.q), add(pa.t, rot(pa.q, pb.t))} : nanPose());
    }
}

template <class T> void poseInverse(std::span<const PoseT<T>> pose, std::span<PoseT<T>> out) {
    checkSize("cpu::poseInverse", "out", out.size(), pose.size(), "size of pose");
    for (std::size_t i = 0; i < pose.size(); ++i) {
        const Posed x = load(pose[i]);
        const Quatd c = conj(x.q);
        out[i] = storePose<T>(finite(x) ? Posed{c, mulv(-1, rot(c, x.t))} : nanPose());
    }
}

template <class T> void poseToMatrix4(std::span<const PoseT<T>> pose, std::span<Mat4T<T>> out) {
    checkSize("cpu::poseToMatrix4", "out", out.size(), pose.size(), "size of pose");
    for (std::size_t i = 0; i < pose.size(); ++i) {
        const Posed x = load(pose[i]);
        Mat4T<T> m{};
        if (!finite(x)) {
            for (T& e : m.m) e = T(kNan);
        } else {
            const Mat3d r = quatToMatrix(x.q);
            const double t[3] = {x.t.x, x.t.y, x.t.z};
            for (int row = 0; row < 3; ++row) {
                for (int c = 0; c < 3; ++c) m(row, c) = T(r(row, c));
                m(row, 3) = T(t[row]);
            }
            m(3, 3) = T(1);
        }
        out[i] = m;
    }
}

template <class T> void poseFromMatrix4(std::span<const Mat4T<T>> m, std::span<PoseT<T>> out) {
    checkSize("cpu::poseFromMatrix4", "out", out.size(), m.size(), "size of m");
    quatvk::detail::checkPoseMatrices("cpu::poseFromMatrix4", m);
    for (std::size_t i = 0; i < m.size(); ++i) {
        Mat3d r;
        for (int row = 0; row < 3; ++row)
            for (int c = 0; c < 3; ++c) r(row, c) = double(m[i](row, c));
        const Vec3d t{double(m[i](0, 3)), double(m[i](1, 3)), double(m[i](2, 3))};
        Quatd q;
        fromAnyMatrix<double>(std::span(&r, 1), std::span(&q, 1));
        out[i] = storePose<T>({q, t});
    }
}

template <class T> void poseToExpCoords(std::span<const PoseT<T>> pose, std::span<ExpCoordsT<T>> out) {
    checkSize("cpu::poseToExpCoords", "out", out.size(), pose.size(), "size of pose");
    for (std::size_t i = 0; i < pose.size(); ++i) {
        const Posed x = load(pose[i]);
        const ExpCoordsd e = finite(x) ? toExp(x) : ExpCoordsd{nanVec(), nanVec()};
        out[i] = {storeVec<T>(e.rotvec), storeVec<T>(e.v)};
    }
}

template <class T> void poseFromExpCoords(std::span<const ExpCoordsT<T>> e, std::span<PoseT<T>> out) {
    checkSize("cpu::poseFromExpCoords", "out", out.size(), e.size(), "size of e");
    for (std::size_t i = 0; i < e.size(); ++i) {
        const ExpCoordsd d{detail::load(e[i].rotvec), detail::load(e[i].v)};
        out[i] = storePose<T>(detail::finite(d.rotvec) && detail::finite(d.v) ? fromExp(d) : nanPose());
    }
}

template <class T> void poseToDualQuat(std::span<const PoseT<T>> pose, std::span<DualQuatT<T>> out) {
    checkSize("cpu::poseToDualQuat", "out", out.size(), pose.size(), "size of pose");
    for (std::size_t i = 0; i < pose.size(); ++i) {
        const Posed x = load(pose[i]);
        if (!finite(x)) {
            out[i] = {store<T>(nanQuat()), store<T>(nanQuat())};
            continue;
        }
        const Quatd r = canonical(normalized(x.q));
        const Quatd d = scale(mul(Quatd{x.t.x, x.t.y, x.t.z, 0}, r), 0.5);
        out[i] = {store<T>(r), store<T>(d)};
    }
}

template <class T> void poseFromDualQuat(std::span<const DualQuatT<T>> d, std::span<PoseT<T>> out) {
    checkSize("cpu::poseFromDualQuat", "out", out.size(), d.size(), "size of d");
    quatvk::detail::checkDualQuats("cpu::poseFromDualQuat", d);
    for (std::size_t i = 0; i < d.size(); ++i) {
        const Quatd r = detail::load(d[i].real), du = detail::load(d[i].dual);
        if (!detail::finite(r) || !detail::finite(du)) {
            out[i] = storePose<T>(nanPose());
            continue;
        }
        const double n2 = norm2(r);
        const Quatd td = mul(du, conj(r));
        out[i] = storePose<T>({canonical(normalized(r)), {2 * td.x / n2, 2 * td.y / n2, 2 * td.z / n2}});
    }
}

#define QUATVK_INSTANTIATE(T)                                                                                     \
    template void poseApply<T>(std::span<const PoseT<T>>, std::span<const Vec3T<T>>, std::span<Vec3T<T>>);        \
    template void poseApplyInverse<T>(std::span<const PoseT<T>>, std::span<const Vec3T<T>>, std::span<Vec3T<T>>); \
    template void poseCompose<T>(std::span<const PoseT<T>>, std::span<const PoseT<T>>, std::span<PoseT<T>>);      \
    template void poseInverse<T>(std::span<const PoseT<T>>, std::span<PoseT<T>>);                                 \
    template void poseToMatrix4<T>(std::span<const PoseT<T>>, std::span<Mat4T<T>>);                               \
    template void poseFromMatrix4<T>(std::span<const Mat4T<T>>, std::span<PoseT<T>>);                             \
    template void poseToExpCoords<T>(std::span<const PoseT<T>>, std::span<ExpCoordsT<T>>);                        \
    template void poseFromExpCoords<T>(std::span<const ExpCoordsT<T>>, std::span<PoseT<T>>);                      \
    template void poseToDualQuat<T>(std::span<const PoseT<T>>, std::span<DualQuatT<T>>);                          \
    template void poseFromDualQuat<T>(std::span<const DualQuatT<T>>, std::span<PoseT<T>>);

QUATVK_INSTANTIATE(float)
QUATVK_INSTANTIATE(double)

#undef QUATVK_INSTANTIATE

}  // namespace quatvk::cpu
