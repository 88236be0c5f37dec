// CPU reference of skin (quatvk/skin.hpp), in double: per character and vertex, the weighted sum
// of the bones' R v + t (linear), or the sign-aligned, weighted sum of their unit dual quaternions,
// normalised by the norm of its real part and applied to v (dualQuaternion). Independent of the
// shader (shaders/skin.comp).
#include <cmath>
#include <mutex>
#include <vector>

#include "common/parallel.hpp"
#include "common/skin_checks.hpp"
#include "cpu/detail.hpp"
#include "quatvk/skin.hpp"

namespace quatvk::cpu {
namespace {

struct DualQuat {
    Quatd real, dual;
};

Vec3d add(const Vec3d& a, const Vec3d& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
Vec3d scaled(const Vec3d& a, double s) { return {a.x * s, a.y * s, a.z * s}; }

}  // namespace

template <class T>
void skin(SkinMethod method, const SkinRigT<T>& rig, std::span<const T> transforms, std::span<Vec3T<T>> out) {
    const char* op = "cpu::skin";
    const std::size_t C = quatvk::detail::checkSkinSizes(op, rig, transforms.size(), out.size());
    quatvk::detail::checkSkinValues(op, rig, transforms);
    const std::size_t V = rig.vertices.size(), K = rig.influences, B = rig.bones;
    // every bone as a unit quaternion and a translation, and as a unit dual quaternion
    std::vector<Quatd> rot(C * B);
    std::vector<Vec3d> trans(C * B);
    std::vector<DualQuat> dq(C * B);
    for (std::size_t i = 0; i < C * B; ++i) {
        const T* p = transforms.data() + i * kSkinPoseSize;
        rot[i] = detail::normalized(Quatd{double(p[0]), double(p[1]), double(p[2]), double(p[3])});
        trans[i] = {double(p[4]), double(p[5]), double(p[6])};
        dq[i] = {rot[i], detail::scale(detail::mul(Quatd{trans[i].x, trans[i].y, trans[i].z, 0.0}, rot[i]), 0.5)};
    }
    // the first item (character-major) whose result is not finite, and whether its blend had no rotation
    bool bad = false, badBlend = false;
    std::size_t badItem = 0;
    std::mutex badMutex;
    const std::size_t minParallel = 1 << 14;
    quatvk::detail::parallelFor(C * V, minParallel, [&](std::size_t b, std::size_t e) {
        for (std::size_t item = b; item < e; ++item) {
            const std::size_t c = item / V, i = item % V;
            const Vec3d v = detail::load(rig.vertices[i]);
            const std::uint32_t* idx = rig.boneIndex.data() + i * K;
            const T* w = rig.boneWeight.data() + i * K;
            Vec3d p{0, 0, 0};
            bool ok = true;
            if (method == SkinMethod::linear) {
                for (std::size_t k = 0; k < K; ++k) {
                    const std::size_t j = c * B + idx[k];
                    p = add(p, scaled(add(detail::rotateUnit(rot[j], v), trans[j]), double(w[k])));
                }
            } else {
                const Quatd& first = dq[c * B + idx[0]].real;
                Quatd r{0, 0, 0, 0}, d{0, 0, 0, 0};
                for (std::size_t k = 0; k < K; ++k) {
                    const DualQuat& q = dq[c * B + idx[k]];
                    const double s = detail::dot(first, q.real) < 0 ? -double(w[k]) : double(w[k]);
                    r = {r.x + s * q.real.x, r.y + s * q.real.y, r.z + s * q.real.z, r.w + s * q.real.w};
                    d = {d.x + s * q.dual.x, d.y + s * q.dual.y, d.z + s * q.dual.z, d.w + s * q.dual.w};
                }
                const double n = detail::norm(r);
                if (!(n > 0)) {
                    ok = false;
                } else {
                    const Quatd r0 = detail::scale(r, 1.0 / n), d0 = detail::scale(d, 1.0 / n);
                    const Quatd t = detail::mul(d0, detail::conj(r0));  // translation / 2 (Kavan's formula)
                    p = add(detail::rotateUnit(r0, v), Vec3d{2 * t.x, 2 * t.y, 2 * t.z});
                }
            }
            const Vec3T<T> o = detail::storeVec<T>(p);
            if (!ok || !(std::isfinite(o.x) && std::isfinite(o.y) && std::isfinite(o.z))) {
                std::lock_guard lock(badMutex);
                if (!bad || item < badItem) badItem = item, badBlend = !ok;
                bad = true;
                continue;
            }
            out[item] = o;
        }
    });
    if (bad && badBlend) quatvk::detail::failSkinBlend(op, badItem / V, badItem % V);
    if (bad) quatvk::detail::failSkinResult(op, badItem / V, badItem % V);
}

template void skin<float>(SkinMethod, const SkinRigT<float>&, std::span<const float>, std::span<Vec3>);
template void skin<double>(SkinMethod, const SkinRigT<double>&, std::span<const double>, std::span<Vec3d>);

}  // namespace quatvk::cpu
