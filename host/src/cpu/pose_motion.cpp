// CPU reference of screw motion and the rigid mean (quatvk/pose_motion.hpp), in double,
// independent of the shader (shaders/pose_sclerp.comp). Outputs may alias inputs of the same type:
// each element is read completely before it is written, broadcast inputs are read once.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "common/checks.hpp"
#include "cpu/detail.hpp"
#include "cpu/pose_mean.hpp"
#include "cpu/vec3d.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/pose_motion.hpp"

namespace quatvk::cpu {

using namespace detail;

namespace {

template <class T> Posed loadPose(const PoseT<T>& p) { return {load(p.q), load(p.t)}; }
template <class T> PoseT<T> storePose(const Posed& p) { return {store<T>(p.q), storeVec<T>(p.t)}; }

/// d^t for a unit quaternion qd (any sign: its angle 2 atan2(|xyz|, w) may exceed pi) and the
/// translation td: exp(t log d) in scipy's exponential coordinates.
Posed powUnit(const Quatd& qd, const Vec3d& td, double t) {
    const double s = std::sqrt(qd.x * qd.x + qd.y * qd.y + qd.z * qd.z);
    const double h = std::atan2(s, qd.w), th = 2 * h;
    const Vec3d u = s > 0 ? Vec3d{qd.x / s, qd.y / s, qd.z / s} : Vec3d{0, 0, 0};
    const Vec3d phi = mulv(th, u);
    const Vec3d v = leftJacobianInverseTimes(phi, h, qd.w, s, td);  // v = J_l(phi)^-1 td
    // the power: the rotation by t theta about u, and J_l(t phi) (t v)
    const double hp = t * h;
    const Quatd q{std::sin(hp) * u.x, std::sin(hp) * u.y, std::sin(hp) * u.z, std::cos(hp)};
    const Vec3d P = mulv(t, phi), V = mulv(t, v);
    const Vec3d tp = leftJacobianTimes(P, std::fabs(t) * th, V);
    return {q, tp};
}

bool finitePose(const Posed& p) { return finite(p.q) && finite(p.t); }

}  // namespace

Posed sclerpOne(const Posed& a, const Posed& b, double t, bool otherArc) {
    if (!finitePose(a) || !finitePose(b) || !finite(t)) return {nanQuat(), nanVec()};
    const Quatd qa = normalized(a.q), qb = normalized(b.q);
    Quatd qd = canonical(mul(conj(qa), qb));
    if (otherArc) qd = scale(qd, -1.0);
    const Vec3d td = rotateUnit(conj(qa), sub(b.t, a.t));
    const Posed p = powUnit(qd, td, t);
    return {canonical(normalized(mul(qa, p.q))), add(a.t, rotateUnit(qa, p.t))};
}

template <class T>
void poseSclerp(std::span<const PoseT<T>> a, std::span<const PoseT<T>> b, std::span<const T> t,
                std::span<PoseT<T>> out) {
    const char* op = "cpu::poseSclerp";
    const std::size_t n = out.size();
    checkBroadcast(op, "a", a.size(), n, "size of out");
    checkBroadcast(op, "b", b.size(), n, "size of out");
    checkBroadcast(op, "t", t.size(), n, "size of out");
    quatvk::detail::checkSlerpTimes<T>(op, t);
    if (n == 0) return;
    const Posed a0 = loadPose(a[0]), b0 = loadPose(b[0]);
    const double t0 = double(t[0]);
    const bool ba = a.size() == 1, bb = b.size() == 1, bt = t.size() == 1;
    for (std::size_t i = 0; i < n; ++i) {
        const Posed pa = ba ? a0 : loadPose(a[i]), pb = bb ? b0 : loadPose(b[i]);
        out[i] = storePose<T>(sclerpOne(pa, pb, bt ? t0 : double(t[i])));
    }
}

template <class T> void posePow(std::span<const PoseT<T>> pose, std::span<const T> t, std::span<PoseT<T>> out) {
    const PoseT<T> id = PoseT<T>::identity();
    const char* op = "cpu::posePow";
    checkBroadcast(op, "pose", pose.size(), out.size(), "size of out");
    checkBroadcast(op, "t", t.size(), out.size(), "size of out");
    poseSclerp<T>(std::span(&id, 1), pose, t, out);
}

namespace {

template <class T> std::vector<QuatT<T>> quats(std::span<const PoseT<T>> p) {
    std::vector<QuatT<T>> q(p.size());
    for (std::size_t i = 0; i < p.size(); ++i) q[i] = p[i].q;
    return q;
}

}  // namespace

template <class T> PoseMeanResult poseMean(std::span<const PoseT<T>> pose, std::span<const T> weights) {
    if (!weights.empty()) checkSize("cpu::poseMean", "weights", weights.size(), pose.size(), "one per pose, or none");
    const std::vector<QuatT<T>> q = quats(pose);
    const MeanResult m = mean<T>(q, weights);
    return finishPoseMean(m, pose.data(), weights.empty() ? nullptr : weights.data(), pose.size());
}

template <class T>
void poseMeanGroups(std::span<const PoseT<T>> pose, std::span<const std::uint32_t> offsets,
                    std::span<PoseMeanResult> out, std::span<const T> weights) {
    const char* op = "cpu::poseMeanGroups";
    if (!weights.empty()) checkSize(op, "weights", weights.size(), pose.size(), "one per pose, or none");
    checkOffsets(op, offsets, pose.size(), out.size());
    const std::vector<QuatT<T>> q = quats(pose);
    std::vector<MeanResult> m(out.size());
    meanGroups<T>(q, offsets, m, weights);
    for (std::size_t g = 0; g < out.size(); ++g) {
        const std::size_t b = offsets[g];
        out[g] =
            finishPoseMean(m[g], pose.data() + b, weights.empty() ? nullptr : weights.data() + b, offsets[g + 1] - b);
    }
}

template void poseSclerp<float>(std::span<const Pose>, std::span<const Pose>, std::span<const float>, std::span<Pose>);
template void poseSclerp<double>(std::span<const Posed>, std::span<const Posed>, std::span<const double>,
                                 std::span<Posed>);
template void posePow<float>(std::span<const Pose>, std::span<const float>, std::span<Pose>);
template void posePow<double>(std::span<const Posed>, std::span<const double>, std::span<Posed>);
template PoseMeanResult poseMean<float>(std::span<const Pose>, std::span<const float>);
template PoseMeanResult poseMean<double>(std::span<const Posed>, std::span<const double>);
template void poseMeanGroups<float>(std::span<const Pose>, std::span<const std::uint32_t>, std::span<PoseMeanResult>,
                                    std::span<const float>);
template void poseMeanGroups<double>(std::span<const Posed>, std::span<const std::uint32_t>, std::span<PoseMeanResult>,
                                     std::span<const double>);

}  // namespace quatvk::cpu

namespace quatvk {

Posed poseFromAlign(const AlignResult& r) {
    if (r.scale != 1.0)
        detail::failArgument("poseFromAlign", "the alignment has scale " + std::to_string(r.scale) +
                                                  " (not 1); a pose is a rigid transform (fit without "
                                                  "AlignOptions::scale, or apply the scale separately)");
    return {r.q, r.translation};
}

}  // namespace quatvk

namespace quatvk::compare {

namespace {

double len(const Vec3d& v) { return std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z); }

/// compare::pose's measure with the translation relative to `scale`.
double sclerpErr(const Pose& got, const Posed& ref, double scale) {
    namespace d = cpu::detail;
    const double dt = d::maxNan(d::maxNan(std::fabs(double(got.t.x) - ref.t.x), std::fabs(double(got.t.y) - ref.t.y)),
                                std::fabs(double(got.t.z) - ref.t.z));
    return d::maxNan(quat(got.q, ref.q, true), dt / d::maxNan(scale, len(ref.t)));
}

}  // namespace

double sclerp(const Pose& got, const Posed& a, const Posed& b, double t) {
    namespace d = cpu::detail;
    const double scale = std::max({1.0, len(a.t), len(b.t)});
    const double e = sclerpErr(got, cpu::sclerpOne(a, b, t), scale);
    const Quatd qa = d::normalized(a.q), qb = d::normalized(b.q);
    const double w = d::mul(d::conj(qa), qb).w;
    if (!(std::fabs(w) < kSlerpArcEps)) return e;
    return d::minNan(e, sclerpErr(got, cpu::sclerpOne(a, b, t, true), scale));
}

}  // namespace quatvk::compare
