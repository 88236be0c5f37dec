// Conversion throughput: GPU (device time and wall time per call) vs the CPU reference and GLM,
// one thread, in the same run, with the machine's memcpy bandwidth as the ceiling.
//   bench_convert [N] [json path]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <random>
#include <span>
#include <vector>

#define GLM_FORCE_QUAT_DATA_XYZW
#include <glm/gtc/quaternion.hpp>

#include "common.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/tolerances.hpp"

using namespace quatvk;

int main(int argc, char** argv) {
    std::size_t n = argc > 1 ? std::size_t(std::atoll(argv[1])) : (std::size_t(1) << 22);
    std::string json = argc > 2 ? argv[2] : "bench_convert.json";
    std::mt19937 rng(1);
    std::normal_distribution<float> g;
    std::vector<Quat> q(n);
    for (auto& e : q) {
        float x = g(rng), y = g(rng), z = g(rng), w = g(rng), s = 1 / std::sqrt(x * x + y * y + z * z + w * w);
        e = {x * s, y * s, z * s, w * s};
    }
    std::vector<Vec3> p(n, Vec3{1, 2, 3}), pout(n);
    std::vector<Mat3> m(n), mc(n);
    Context ctx;
    const double bw = bench::memcpyBandwidthGBs();
    std::printf("quatvk bench_convert: N = %zu on %s; memcpy bandwidth %.1f GB/s (read + write)\n\n", n,
                ctx.device().name.c_str(), bw);

    // Check before timing.
    gpu::toMatrix(ctx, q, m);
    cpu::toMatrix<float>(q, mc);
    double worst = 0;
    for (std::size_t i = 0; i < n; i += 101) {
        Mat3d ref;
        for (int k = 0; k < 9; ++k) ref.m[k] = mc[i].m[k];
        worst = std::max(worst, compare::matrix(m[i], ref));
    }
    if (worst > kMatrixTol) {
        std::printf("toMatrix results out of tolerance (%g): not timing\n", worst);
        return 1;
    }

    struct Case {
        const char* op;
        double bytesPerItem;
        std::function<void()> gpu, cpuRef, glmLoop;
    };
    std::vector<Case> cases = {
        {"toMatrix", 16 + 36, [&] { gpu::toMatrix(ctx, q, m); }, [&] { cpu::toMatrix<float>(q, mc); },
         [&] {
             for (std::size_t i = 0; i < n; ++i) {
                 glm::mat3 r = glm::mat3_cast(glm::quat(q[i].w, q[i].x, q[i].y, q[i].z));
                 for (int c = 0; c < 3; ++c)
                     for (int k = 0; k < 3; ++k) mc[i].m[3 * k + c] = r[c][k];
             }
         }},
        {"rotate (one q per point)", 16 + 12 + 12, [&] { gpu::rotate(ctx, q, p, pout); }, [&] { cpu::rotate<float>(q, p, pout); },
         [&] {
             for (std::size_t i = 0; i < n; ++i) {
                 glm::vec3 r = glm::quat(q[i].w, q[i].x, q[i].y, q[i].z) * glm::vec3(p[i].x, p[i].y, p[i].z);
                 pout[i] = {r.x, r.y, r.z};
             }
         }},
    };
    std::vector<bench::Json> rows;
    std::printf("%-26s %12s %12s %12s %12s %10s %10s %9s\n", "op", "GPU dev ms", "GPU wall ms", "cpu:: ms", "GLM ms",
                "GPU Mit/s", "GB/s", "vs GLM");
    for (auto& c : cases) {
        std::vector<double> dev, wall, cpuT, glmT;
        c.gpu();  // warm-up: compiles the pipeline
        for (int r = 0; r < 5; ++r) {  // interleaved passes
            double t0 = bench::now();
            c.gpu();
            wall.push_back(bench::now() - t0);
            dev.push_back(ctx.lastDeviceTimeNs() * 1e-9);
            t0 = bench::now();
            c.cpuRef();
            cpuT.push_back(bench::now() - t0);
            t0 = bench::now();
            c.glmLoop();
            glmT.push_back(bench::now() - t0);
        }
        double d = bench::median(dev), w = bench::median(wall), cr = bench::median(cpuT), gl = bench::median(glmT);
        double t = d > 0 ? d : w;
        std::printf("%-26s %12.2f %12.2f %12.2f %12.2f %10.1f %10.2f %8.2fx\n", c.op, d * 1e3, w * 1e3, cr * 1e3, gl * 1e3,
                    double(n) / t / 1e6, c.bytesPerItem * double(n) / t / 1e9, gl / t);
        bench::Json j;
        j.str("op", c.op).num("n", double(n)).num("gpu_device_s", d).num("gpu_wall_s", w).num("cpu_ref_s", cr).num("glm_s", gl)
            .num("gpu_items_per_s", double(n) / t).num("gpu_GBps", c.bytesPerItem * double(n) / t / 1e9)
            .num("memcpy_GBps", bw).num("speedup_vs_glm", gl / t).str("device", ctx.device().name);
        rows.push_back(j);
    }
    bench::writeJson(json, rows);
    std::printf("\nGPU time is device time (timestamps) of the dispatches; wall = one call end to end\n"
                "(copies into and out of mapped memory included). JSON: %s\n", json.c_str());
    return 0;
}
