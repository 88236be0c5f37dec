// Paired timing of the staging path (docs/design/architecture.md, "Data path"):
// toMatrix or SLERP of N items on a direct or a staged (forceStaging) Context, configurations
// interleaved call by call in one process, min and median wall time of each. With
// QVK_HAS_RING (defined by CMakeLists.txt) "depth=K" sets Context::Impl::pipelineDepth (1: one
// batch at a time). Built with -DQUATVK_BUILD_TOOLS=ON; not part of the default build.
//   staging_bench to_matrix|slerp N REPS CONFIG...   CONFIG = direct | staged | staged:depth=K | staged:mib=M
//   (pipelineBatchBytes)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "quatvk/ops.hpp"
#include "quatvk/slerp.hpp"
#include "vk/vk.hpp"

using namespace quatvk;

int main(int argc, char** argv) {
    if (argc < 5) {
        std::fprintf(
            stderr,
            "usage: staging_bench to_matrix|slerp N REPS CONFIG...  (CONFIG: direct, staged, staged:depth=K)\n");
        return 2;
    }
    const std::string op = argv[1];
    const std::size_t n = std::strtoull(argv[2], nullptr, 0);
    const int reps = std::atoi(argv[3]);
    std::vector<std::string> names(argv + 4, argv + argc);
    std::vector<std::unique_ptr<Context>> ctxs;
    for (const std::string& c : names) {
        ContextOptions o;
        o.forceStaging = c.rfind("staged", 0) == 0;
        ctxs.push_back(std::make_unique<Context>(o));
        if (auto at = c.find("depth="); at != std::string::npos) {
#ifdef QVK_HAS_RING
            quatvk::detail::implOf(*ctxs.back()).pipelineDepth = std::uint32_t(std::atoi(c.c_str() + at + 6));
#else
            std::fprintf(stderr, "depth= needs a build with QVK_HAS_RING\n");
            return 2;
#endif
        }
#ifdef QVK_HAS_RING
        if (auto at = c.find("mib="); at != std::string::npos)
            quatvk::detail::implOf(*ctxs.back()).pipelineBatchBytes = std::uint64_t(std::atoi(c.c_str() + at + 4))
                                                                      << 20;
#endif
    }
    std::mt19937 rng(1);
    std::normal_distribution<float> g;
    std::uniform_real_distribution<float> u(0, 1);
    std::vector<Quat> a(n), b(n), out(n);
    std::vector<float> t(n);
    for (std::size_t i = 0; i < n; ++i)
        a[i] = {g(rng), g(rng), g(rng), g(rng)}, b[i] = {g(rng), g(rng), g(rng), g(rng)}, t[i] = u(rng);
    std::vector<Mat3> m(op == "to_matrix" ? n : 0);
    std::vector<std::vector<double>> ms(ctxs.size());
    for (int r = 0; r < reps + 1; ++r)  // the first round warms up (pipelines, buffers paged in)
        for (std::size_t c = 0; c < ctxs.size(); ++c) {
            const auto t0 = std::chrono::steady_clock::now();
            if (op == "to_matrix") gpu::toMatrix(*ctxs[c], a, m);
            else gpu::slerp(*ctxs[c], a, b, t, out);
            const double dt = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
            if (r) ms[c].push_back(dt);
        }
    for (std::size_t c = 0; c < ctxs.size(); ++c) {
        auto v = ms[c];
        std::sort(v.begin(), v.end());
        std::printf("%s n=%zu %-18s min %8.2f ms  median %8.2f ms  submits %llu\n", op.c_str(), n, names[c].c_str(),
                    v.front(), v[v.size() / 2], (unsigned long long)ctxs[c]->lastSubmits());
    }
    return 0;
}
