// What the demo writes: summary.json, the plots (each an .svg) and report.html, which holds the
// table, the plots inline and the quatvk commands that reproduce each stage from exported files.
#pragma once

#include <string>
#include <vector>

#include "pipeline.hpp"
#include "take.hpp"

namespace quatvk::demo {

struct RunInfo {
    std::string device, deviceType, driver;
    std::string command;    ///< the command line that ran
    double seconds = 0;     ///< wall time of the whole run
    double generateMs = 0;  ///< building the take (generator or BVH + forward kinematics)
    bool exported = false;  ///< --export wrote the .npy files
};

/// summary.json: device, sizes, one object per stage (name, items, gpu_ms, cpu_ms,
/// max_err_vs_cpu, truth_err_median, truth_err_p99, truth_err_max, verdict, ...).
std::string summaryJson(const Take& take, const PipelineResult& r, const RunInfo& info);

/// One plain-text line per stage (the CLI's table) and its header.
std::string stageTable(const PipelineResult& r);

/// A named file of the report (relative name and contents).
struct ReportFile {
    std::string name, contents;
};
/// report.html, every plot as its own .svg, summary.json.
std::vector<ReportFile> buildReport(const Take& take, const PipelineResult& r, const RunInfo& info);

/// The quatvk commands that reproduce each stage from the files --export writes.
std::vector<std::pair<std::string, std::string>> reproduceCommands(const PipelineResult& r);

}  // namespace quatvk::demo
