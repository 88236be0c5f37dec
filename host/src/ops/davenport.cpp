// GPU Davenport angles (shaders/davenport.comp, ShaderId davenport; semantics: quatvk/davenport.hpp).
// The frame of the axes (lambda, the rotation onto a symmetric sequence) is computed once in double
// on the host (cpu::detail::davenportFrame) and bound as one broadcast element; the shader does the
// per-rotation work in float32, the frame's products compensated (see the shader). Items run through
// ops::runElementwise (storage buffers, chunks and batches within the device's limits).
#include <bit>
#include <cstdint>
#include <vector>

#include "common/checks.hpp"
#include "common/impl_access.hpp"
#include "cpu/davenport_frame.hpp"
#include "ops/elementwise.hpp"
#include "quatvk/davenport.hpp"
#include "quatvk/tolerances.hpp"
#include "vk/vk.hpp"

namespace quatvk::gpu {

void toDavenport(Context& ctx, std::span<const Quat> q, const DavenportAxes& axes, std::span<Vec3> angles,
                 std::span<std::uint8_t> gimbal) {
    const cpu::detail::DavenportFrame f = cpu::detail::davenportFrame("toDavenport", axes);
    const std::size_t n = q.size();
    detail::checkSize("toDavenport", "angles", angles.size(), n, "size of q");
    if (!gimbal.empty()) detail::checkSize("toDavenport", "gimbal", gimbal.size(), n, "size of q, or empty");
    // the frame's matrix and lambda as float pairs hi + lo (the shader's compensated products)
    float frame[36] = {};
    for (int j = 0; j < 4; ++j)
        for (int k = 0; k < 4; ++k) {
            frame[4 * j + k] = float(f.m[j][k]);
            frame[16 + 4 * j + k] = float(f.m[j][k] - double(float(f.m[j][k])));
        }
    frame[32] = float(f.lambda);
    frame[33] = float(f.lambda - double(float(f.lambda)));
    frame[34] = f.flip ? 1.0f : 0.0f;
    frame[35] = f.extrinsic ? 1.0f : 0.0f;
    std::vector<std::uint32_t> flags(n);
    ops::ElementwiseCall call{vk::ShaderId::davenport, {}, {}, n, {}};
    call.streams = {{q.data(), nullptr, n, 16},
                    {frame, nullptr, 1, sizeof frame},
                    {nullptr, angles.data(), n, 12},
                    {nullptr, flags.data(), n, 4}};
    call.params[0] = std::bit_cast<std::uint32_t>(float(kGimbalEps));
    ops::runElementwise(detail::implOf(ctx), call);
    for (std::size_t i = 0; i < gimbal.size(); ++i) gimbal[i] = flags[i] != 0 ? 1 : 0;
}

}  // namespace quatvk::gpu
