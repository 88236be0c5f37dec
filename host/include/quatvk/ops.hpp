// GPU operations: the same batched span signatures as quatvk::cpu (see cpu.hpp for the
// semantics of each), float32 data, with the Context first. One call = one submit per batch
// (a batch is as much data as the device's memory budget allows); any N works, including 0 and
// more elements than one storage-buffer binding can hold.
#pragma once

#include <cstdint>
#include <span>

#include "quatvk/context.hpp"
#include "quatvk/types.hpp"

namespace quatvk::gpu {

void normalize(Context& ctx, std::span<const Quat> q, std::span<Quat> out);
void conjugate(Context& ctx, std::span<const Quat> q, std::span<Quat> out);
void inverse(Context& ctx, std::span<const Quat> q, std::span<Quat> out);
void multiply(Context& ctx, std::span<const Quat> a, std::span<const Quat> b, std::span<Quat> out);
void rotate(Context& ctx, std::span<const Quat> q, std::span<const Vec3> p, std::span<Vec3> out);

void toMatrix(Context& ctx, std::span<const Quat> q, std::span<Mat3> out);
void fromMatrix(Context& ctx, std::span<const Mat3> m, std::span<Quat> out);
void toRotvec(Context& ctx, std::span<const Quat> q, std::span<Vec3> out);
void fromRotvec(Context& ctx, std::span<const Vec3> v, std::span<Quat> out);
void toAxisAngle(Context& ctx, std::span<const Quat> q, std::span<AxisAngle> out);
void fromAxisAngle(Context& ctx, std::span<const AxisAngle> a, std::span<Quat> out);
void toEuler(Context& ctx, std::span<const Quat> q, EulerSeq seq, std::span<Vec3> angles,
             std::span<std::uint8_t> gimbal = {});
void fromEuler(Context& ctx, std::span<const Vec3> angles, EulerSeq seq, std::span<Quat> out);
/// Modified Rodrigues parameters of q/|q| with |p| <= 1 (cpu::toMrp).
void toMrp(Context& ctx, std::span<const Quat> q, std::span<Vec3> out);
/// Quaternions (w >= 0) of modified Rodrigues parameters, any finite p (cpu::fromMrp).
void fromMrp(Context& ctx, std::span<const Vec3> p, std::span<Quat> out);

}  // namespace quatvk::gpu
