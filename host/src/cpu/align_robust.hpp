// The CPU reference's robust alignment of one problem, also used by the GPU path for the problems
// it solves on the host. Internal.
#pragma once

#include <cstddef>
#include <cstdint>

#include "quatvk/align_robust.hpp"

namespace quatvk::cpu::detail {

/// The robust fit of points [a, a + n) (w0: prior weights or null) from `start` (its plain fit
/// where no other is given), into out and the per-point outputs (null: not wanted). robust.loss !=
/// none, options checked; `warm`: tls starts from a Huber fit.
template <class T>
void robustRange(const Vec3T<T>* a, const Vec3T<T>* b, const T* w0, std::size_t n, const AlignOptions& options,
                 const RobustOptions& robust, const AlignResult& plain, const AlignResult& start, bool warm,
                 AlignResult& out, double* wOut, std::uint8_t* inOut);

}  // namespace quatvk::cpu::detail
