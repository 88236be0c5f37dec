// Screw motion and the rigid mean: batched operations on poses (quatvk/pose.hpp, the layout
// x, y, z, w, tx, ty, tz), on the GPU (quatvk::gpu, float32) and on the CPU reference (quatvk::cpu,
// double arithmetic for float and double spans).
//
//  - poseSclerp(a, b, t): screw linear interpolation a o (a^-1 o b)^t, and posePow(T, t) = T^t
//    (= poseSclerp(identity, T, t)). A fractional power is scipy's RigidTransform power:
//    T^t = exp(t log T) in scipy's exponential coordinates (poseToExpCoords: the rotation vector of
//    the canonical quaternion, angle in [0, pi], and v = J_l^-1 t), so that the motion is a screw:
//    a rotation about a fixed axis with a proportional translation along it (constant speed in t).
//    - The quaternions are used as q/|q|; the result's quaternion is unit with w >= 0. t = 0 gives
//      a (normalised) and t = 1 gives b, within the accuracy bound (not bit for bit).
//    - Shortest arc: the relative rotation a^-1 b is taken with the canonical sign (angle <= pi),
//      so q and -q (of a or b) give the same result. At exactly pi (the two rotations a half-turn
//      apart) the sign rule of the canonical quaternion decides (w = 0: the first non-zero of x,
//      y, z positive) on both paths; within rounding of pi (|w| of the relative rotation below
//      kSlerpArcEps) the float32 GPU path may take the other way round, and compare::sclerp
//      accepts either there.
//    - Stable at every angle: series near 0 (poses 1e-7 rad apart interpolate within the bound),
//      exact formulas at pi.
//    - t outside [0, 1] extrapolates along the same screw. t must be finite with |t| <=
//      kSlerpMaxT (slerp's rule), else InvalidArgument naming the index, nothing written (both
//      paths). On the GPU, items with |t| > kSclerpDeviceMaxT are computed on the host in double.
//    - Non-finite values in a or b (or a zero quaternion): an all-NaN result element.
//    - Shapes: out.size() = N; a, b and t each have N elements or one (broadcast). posePow: pose
//      and t N or one.
//    Accuracy of the GPU path against the double reference: compare::sclerp <= kPoseTol *
//    max(1, |t|, |1 - t|) (quaternion components absolute, translations relative to
//    max(1, |t_a|, |t_b|, |t_ref|): the float32 rounding of the relative motion a^-1 b is that of
//    the inputs' translations, also where the result lies nearer the origin).
//  - poseMean: the weighted mean of rigid transforms, scipy's RigidTransform.mean: the rotation is
//    Markley's mean of the quaternions (quatvk/align.hpp mean / meanGroups, the same flags and
//    eigenvalues, the GPU reduction on the GPU path), the translation the weighted mean
//    sum w t / sum w in double. Weights as mean's (empty: all 1; a total <= 0 or not finite:
//    kAlignBadWeight, the identity and a zero translation); non-finite values: kAlignNonFinite,
//    the identity and a zero translation. poseMeanGroups: ragged groups by CSR offsets, as meanGroups.
//  - poseFromAlign: the pose (R, t) of an alignment result b = s R a + t. A pose is rigid:
//    InvalidArgument unless the scale is exactly 1 (AlignOptions::scale off).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "quatvk/align.hpp"
#include "quatvk/context.hpp"
#include "quatvk/pose.hpp"
#include "quatvk/slerp.hpp"
#include "quatvk/tolerances.hpp"

namespace quatvk {

// kSclerpDeviceMaxT (the |t| above which the GPU path computes an item on the host in double) is
// in quatvk/tolerances.hpp, included here.

/// The weighted mean of poses: the pose (rotation: Markley's mean, unit, w >= 0; translation: the
/// weighted mean) and the rotation mean's details (eigenvalues, total weight, AlignFlags).
struct PoseMeanResult {
    Posed pose = Posed::identity();
    MeanResult rotation;
};

/// The rigid transform (R, t) of an alignment (b = R a + t). InvalidArgument unless r.scale == 1.
Posed poseFromAlign(const AlignResult& r);

}  // namespace quatvk

namespace quatvk::cpu {

template <class T>
void poseSclerp(std::span<const PoseT<T>> a, std::span<const PoseT<T>> b, std::span<const T> t,
                std::span<PoseT<T>> out);
template <class T> void posePow(std::span<const PoseT<T>> pose, std::span<const T> t, std::span<PoseT<T>> out);
/// One ScLERP in double (the reference). otherArc: interpolate through -(a^-1 b), the other way
/// round (the angle 2 pi - theta the opposite way); for the comparisons within rounding of pi.
Posed sclerpOne(const Posed& a, const Posed& b, double t, bool otherArc = false);

template <class T> PoseMeanResult poseMean(std::span<const PoseT<T>> pose, std::span<const T> weights = {});
template <class T>
void poseMeanGroups(std::span<const PoseT<T>> pose, std::span<const std::uint32_t> offsets,
                    std::span<PoseMeanResult> out, std::span<const T> weights = {});

}  // namespace quatvk::cpu

namespace quatvk::gpu {

void poseSclerp(Context& ctx, std::span<const Pose> a, std::span<const Pose> b, std::span<const float> t,
                std::span<Pose> out);
void posePow(Context& ctx, std::span<const Pose> pose, std::span<const float> t, std::span<Pose> out);

/// The rotation by gpu::mean / meanGroups (the device's reduction), the translation on the host.
PoseMeanResult poseMean(Context& ctx, std::span<const Pose> pose, std::span<const float> weights = {});
void poseMeanGroups(Context& ctx, std::span<const Pose> pose, std::span<const std::uint32_t> offsets,
                    std::span<PoseMeanResult> out, std::span<const float> weights = {});

}  // namespace quatvk::gpu

namespace quatvk::compare {

/// A ScLERP result against the double reference of (a, b, t), cpu::sclerpOne: the quaternion error
/// as compare::pose's, the translation error relative to max(1, |t_a|, |t_b|, |t_ref|) (the scale
/// of the positions the motion goes through), the larger; where the relative rotation is within
/// kSlerpArcEps (|w|) of a half-turn the smaller of the errors against either arc. NaN gives NaN.
double sclerp(const Pose& got, const Posed& a, const Posed& b, double t);

}  // namespace quatvk::compare
