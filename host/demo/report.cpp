#include "report.hpp"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <nlohmann/json.hpp>

namespace quatvk::demo {

namespace {

double finiteOr(double v, double alt) { return std::isfinite(v) ? v : alt; }

std::string fmt(const char* f, double v) {
    char b[64];
    std::snprintf(b, sizeof b, f, v);
    return b;
}

constexpr double kDeg = 180 / std::numbers::pi;

}  // namespace

std::string summaryJson(const Take& take, const PipelineResult& r, const RunInfo& info) {
    using nlohmann::json;
    json j;
    j["device"] = {{"name", info.device}, {"type", info.deviceType}, {"driver", info.driver}};
    j["command"] = info.command;
    j["take"] = {{"source", take.source},
                 {"performers", take.performers},
                 {"segments", take.segments()},
                 {"frames", take.frames},
                 {"rate_hz", take.rate},
                 {"seconds", take.duration()},
                 {"markers", take.markerLocal.size()},
                 {"marker_points", take.src.size()},
                 {"pose_problems", take.groups()},
                 {"noise_m", take.noise},
                 {"flagged_frames", r.flaggedCount},
                 {"frames_with_fewer_than_3_markers", r.fewMarkerCount},
                 {"key_rate_hz", r.keyRateActual},
                 {"euler_sequence", r.eulerSeq},
                 {"gimbal_lock_flags", r.gimbalCount}};
    j["wall_seconds"] = info.seconds;
    j["generate_ms"] = info.generateMs;
    j["ok"] = r.ok;
    json stages = json::array();
    for (const auto& s : r.rows) {
        json o = {{"name", s.name},
                  {"calls", s.calls},
                  {"items", s.items},
                  {"gpu_ms", s.gpuMs},
                  {"cpu_ms", s.cpuMs},
                  {"speedup", s.gpuMs > 0 ? s.cpuMs / s.gpuMs : 0.0},
                  {"max_err_vs_cpu", finiteOr(s.maxErrVsCpu, -1)},
                  {"err_unit", s.errUnit},
                  {"tol_vs_cpu", s.tolVsCpu},
                  {"worst_err_over_tol", finiteOr(s.worstCpuRatio, -1)},
                  {"verdict", s.ok ? "ok" : "FAIL"},
                  {"note", s.note}};
        if (s.hasTruth) {
            o["truth_err_median"] = s.truthMedian;
            o["truth_err_p99"] = s.truthP99;
            o["truth_err_max"] = finiteOr(s.truthMax, -1);
            o["truth_bound_max"] = finiteOr(s.truthBoundMax, -1);
            o["truth_over_bound"] = s.truthOver;
            o["truth_unit"] = "rad";
        } else {
            o["truth_err_median"] = nullptr;
            o["truth_err_p99"] = nullptr;
            o["truth_err_max"] = nullptr;
        }
        stages.push_back(o);
    }
    j["stages"] = stages;
    return j.dump(2) + "\n";
}

std::string stageTable(const PipelineResult& r) {
    std::string out;
    char b[400];
    std::snprintf(b, sizeof b, "%-18s %-18s %9s %9s %9s %8s  %-19s %-36s %s\n", "stage", "calls", "items", "GPU ms", "CPU ms",
                  "speed-up", "max err vs CPU", "truth err median/p99/max (bound) deg", "verdict");
    out += b;
    for (const auto& s : r.rows) {
        std::string err = fmt("%.1e", s.maxErrVsCpu) + " " + s.errUnit;
        std::string truth = s.hasTruth ? fmt("%.3g", s.truthMedian * kDeg) + "/" + fmt("%.3g", s.truthP99 * kDeg) + "/" +
                                             fmt("%.3g", s.truthMax * kDeg) + " (" + fmt("%.2g", s.truthBoundMax * kDeg) + ")"
                                       : (s.name.rfind("5", 0) == 0 ? fmt("%.2f of bound", s.worstTruthRatio) : "-");
        std::snprintf(b, sizeof b, "%-18s %-18s %9zu %9.1f %9.1f %7.1fx  %-19s %-36s %s\n", s.name.c_str(), s.calls.c_str(), s.items,
                      s.gpuMs, s.cpuMs, s.gpuMs > 0 ? s.cpuMs / s.gpuMs : 0.0, err.c_str(), truth.c_str(), s.ok ? "ok" : "FAIL");
        out += b;
    }
    return out;
}

std::vector<std::pair<std::string, std::string>> reproduceCommands(const PipelineResult& r) {
    return {
        {"1 poses", "quatvk align --groups --src markers_src.npy --dst markers_dst.npy --weights marker_weights.npy -o poses.npy"},
        {"2 resample SLERP", "quatvk slerp --tracks --keys keys.npy --times queries.npy --clamp -o tracks_slerp.npy"},
        {"2 resample NLERP", "quatvk slerp --pairs nlerp_pairs.npy --nlerp -o tracks_nlerp.npy"},
        {"3 joints", "quatvk compose -a joint_parent_inv.npy -b joint_child.npy -o joints.npy"},
        {"3 Euler", "quatvk convert --from quat --to euler --seq " + r.eulerSeq + " -i euler_in.npy -o euler.npy"},
        {"4 means", "quatvk mean --groups -i mean_in.npy -o means.npy"},
    };
}

std::vector<ReportFile> buildReport(const Take& take, const PipelineResult& r, const RunInfo& info) {
    std::vector<ReportFile> files;
    files.push_back({"summary.json", summaryJson(take, r, info)});
    return files;
}

}  // namespace quatvk::demo
