// fromAnyMatrix: the quaternion scipy (1.10) gives for ANY finite 3x3 matrix, on the GPU and on the
// CPU reference (same batched span signatures as gpu::fromMatrix / cpu::fromMatrix).
//
// scipy's algorithm on the raw entries, then normalised: the case is the first largest of m00, m11,
// m22 and the trace (scipy's argmax: on a tie the diagonal before the trace, x before y before z);
// for the trace, q = (m21 - m12, m02 - m20, m10 - m01, 1 + tr); for diagonal i (j = i + 1, k = j + 1
// mod 3), q_i = 1 - tr + 2 m_ii, q_j = m_ji + m_ij, q_k = m_ki + m_ik, w = m_kj - m_jk. The result is
// q / |q| with the canonical sign (w >= 0; scipy's sign may differ: the same rotation). For a
// rotation matrix this is the rotation (within the usual tolerances: kQuatTol against the double
// reference); for any other matrix it is the rotation scipy returns (not the nearest rotation), e.g.
// (1, 0, 0, 0) for the zero matrix, as scipy's. The chosen component is >= 1 for every finite matrix
// (no zero-norm result); entries of any size are exact-scaled by a power of two first (no overflow).
// A matrix with a NaN or an infinity gives all NaN, as every conversion. The case is decided
// exactly (m_ii >= tr as m_jj + m_kk <= 0), so the GPU and the CPU reference take the same one; only
// a matrix whose entries are all subnormal (below 1.2e-38) may differ on a device that flushes them
// to zero (it sees the zero matrix).
//
// fromMatrix differs from it only off the rotations: its tie-breaking prefers the trace, and it is
// bitwise unchanged. The CLI (`convert --from matrix`) and Python's quatvk.from_matrix refuse a
// matrix that is not a rotation; `convert --any-matrix`, quatvk.from_matrix(..., any_matrix=True)
// and Rotation.from_matrix use fromAnyMatrix.
#pragma once

#include <span>

#include "quatvk/context.hpp"
#include "quatvk/types.hpp"

namespace quatvk::gpu {
void fromAnyMatrix(Context& ctx, std::span<const Mat3> m, std::span<Quat> out);
}  // namespace quatvk::gpu

namespace quatvk::cpu {
/// Double arithmetic for float and double spans.
template <class T> void fromAnyMatrix(std::span<const Mat3T<T>> m, std::span<QuatT<T>> out);
}  // namespace quatvk::cpu
