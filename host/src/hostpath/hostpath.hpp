// The host path of the `auto` device policy (ContextOptions::policy): the element-wise operations
// on the CPU cores, for calls too small to pay for a dispatch. Each is the CPU reference
// (quatvk/cpu.hpp: float32 data, double arithmetic, the same conventions and tolerances as the
// GPU path) run on contiguous slices of the items by up to hardware_concurrency() threads, so the
// results are bitwise those of one cpu:: call whatever the thread count. Internal.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "quatvk/types.hpp"

namespace quatvk::hostpath {

/// Items below which a call stays on the calling thread (a thread start costs more).
constexpr std::size_t kParallelFrom = std::size_t(1) << 15;

void normalize(std::span<const Quat> q, std::span<Quat> out);
void conjugate(std::span<const Quat> q, std::span<Quat> out);
void inverse(std::span<const Quat> q, std::span<Quat> out);
void multiply(std::span<const Quat> a, std::span<const Quat> b, std::span<Quat> out);
void rotate(std::span<const Quat> q, std::span<const Vec3> p, std::span<Vec3> out);
void toMatrix(std::span<const Quat> q, std::span<Mat3> out);
void fromMatrix(std::span<const Mat3> m, std::span<Quat> out);
void toRotvec(std::span<const Quat> q, std::span<Vec3> out);
void fromRotvec(std::span<const Vec3> v, std::span<Quat> out);
void toAxisAngle(std::span<const Quat> q, std::span<AxisAngle> out);
void fromAxisAngle(std::span<const AxisAngle> a, std::span<Quat> out);
void toEuler(std::span<const Quat> q, EulerSeq seq, std::span<Vec3> angles, std::span<std::uint8_t> gimbal);
void fromEuler(std::span<const Vec3> angles, EulerSeq seq, std::span<Quat> out);

}  // namespace quatvk::hostpath
