// gpu::fromAnyMatrix (see quatvk/any_matrix.hpp): fromMatrix's kernel (shaders/convert.comp) with the
// specialization constant MATRIX_ANY = 1, scipy's case choice and formula.
#include "quatvk/any_matrix.hpp"

#include "ops/gpu_wrappers.hpp"
#include "shaders/ops.h"

namespace quatvk::gpu {

void fromAnyMatrix(Context& ctx, std::span<const Mat3> m, std::span<Quat> out) {
    detail::checkSize("fromAnyMatrix", "out", out.size(), m.size());
    // The automatic policy's host path as fromMatrix's (its crossover): the CPU reference.
    if (hostpath::onHost(detail::implOf(ctx), hostpath::Op::fromMatrix, m.size())) {
        cpu::fromAnyMatrix<float>(m, out);
        return;
    }
    // Specialization constants 1, 2 (the Euler sequence, unused here) and 3 (MATRIX_ANY).
    ops::unary<Mat3, Quat>(ctx, QVK_OP_FROM_MATRIX, "fromAnyMatrix", m, out, {}, hostpath::Op::count_, nullptr,
                           {0, 0, 1});
}

}  // namespace quatvk::gpu
