// Uses the installed headers and library: one rotation on the GPU and on the CPU reference.
#include <quatvk/context.hpp>
#include <quatvk/cpu.hpp>
#include <quatvk/ops.hpp>
#include <quatvk/version.hpp>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

int main() {
    std::vector<quatvk::AxisAngle> a = {{0, 0, 1, 1.5707963f}};
    std::vector<quatvk::Quat> q(1), r(1);
    quatvk::cpu::fromAxisAngle<float>(a, q);
    quatvk::Context ctx;
    quatvk::gpu::fromAxisAngle(ctx, a, r);
    std::printf("consumer: %s cpu (%g %g %g %g) gpu (%g %g %g %g)\n", ctx.device().name.c_str(), q[0].x, q[0].y, q[0].z,
                q[0].w, r[0].x, r[0].y, r[0].z, r[0].w);
    if (std::strcmp(quatvk::kVersion, QUATVK_EXPECTED_VERSION) != 0) {
        std::printf("consumer: the installed header says version %s, the package %s\n", quatvk::kVersion,
                    QUATVK_EXPECTED_VERSION);
        return 1;
    }
    bool ok = std::fabs(q[0].z - r[0].z) < 1e-6f && std::fabs(q[0].z - std::sqrt(0.5f)) < 1e-6f;
    return ok ? 0 : 1;
}
