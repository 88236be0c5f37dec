// One line of the demo's table: a stage (or part of one), its size, timings and verdicts.
#pragma once

#include <chrono>
#include <cstddef>
#include <string>

namespace quatvk::demo {

struct StageRow {
    std::string name;       ///< "1 poses", ...
    std::string calls;      ///< the library calls of the stage
    std::size_t items = 0;  ///< problems / queries / rotations processed
    double gpuMs = 0, cpuMs = 0;
    double deviceMs = 0;     ///< of gpuMs: the device's own time (timestamp queries; 0 if unsupported)
    double maxErrVsCpu = 0;  ///< in `errUnit`
    double tolVsCpu = 0;  ///< the library's tolerance for it (for stage 1 and 4 scaled by conditioning, see worstRatio)
    double worstCpuRatio = 0;  ///< max over items of error / its tolerance (<= 1 passes)
    std::string errUnit;       ///< "rad", "component"
    bool hasTruth = false;
    double truthMedian = 0, truthP99 = 0, truthMax = 0;  ///< rad
    double truthBoundMax = 0;                            ///< the largest per-item bound (rad)
    double worstTruthRatio = 0;                          ///< max over items of truth error / its bound (<= 1 passes)
    std::size_t truthOver = 0;                           ///< items beyond their bound
    std::string note;
    bool ok = true;
};

/// The wall time of f() in milliseconds.
template <class F> double timeMs(F&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace quatvk::demo
