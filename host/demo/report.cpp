#include "report.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <functional>
#include <nlohmann/json.hpp>
#include <numbers>

#include "plot_fits.hpp"
#include "plot_skin.hpp"
#include "qmath.hpp"
#include "svg.hpp"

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
                 {"label_swaps", take.swapCount},
                 {"ghost_markers", take.ghostCount},
                 {"groups_with_faults", r.faultyCount},
                 {"unfittable_groups", r.unfittableCount},
                 {"robust_refitted_groups", r.robustRefitCount},
                 {"ambiguous_groups", r.ambiguousCount},
                 {"robust_flagged_groups", r.robustFlaggedCount},
                 {"robust_threshold_m", r.robustThreshold},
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
                  {"device_ms", s.deviceMs},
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
    // Joint names are checked when the BVH file is read; the command line and the file's path are
    // whatever the user gave: bytes that are not UTF-8 become U+FFFD instead of an error after the run.
    return j.dump(2, ' ', false, json::error_handler_t::replace) + "\n";
}

std::string stageTable(const PipelineResult& r) {
    std::string out;
    char b[400];
    std::snprintf(b, sizeof b, "%-17s %9s %8s %8s %8s  %-17s %-28s %s\n", "stage", "items", "GPU ms", "CPU ms",
                  "speed-up", "max err vs CPU", "truth err deg: median/p99/max (bound)", "verdict");
    out += b;
    for (const auto& s : r.rows) {
        std::string unit = s.errUnit == "component" ? "comp" : s.errUnit;
        std::string err = fmt("%.1e", s.maxErrVsCpu) + " " + unit;
        std::string truth = s.hasTruth
                                ? fmt("%.3g", s.truthMedian * kDeg) + " / " + fmt("%.3g", s.truthP99 * kDeg) + " / " +
                                      fmt("%.3g", s.truthMax * kDeg) + " (" + fmt("%.2g", s.truthBoundMax * kDeg) + ")"
                                : (&s == &r.rows.back() ? fmt("worst %.2f of the bounds", s.worstTruthRatio) : "-");
        std::snprintf(b, sizeof b, "%-17s %9zu %8.1f %8.1f %7.1fx  %-17s %-37s %s\n", s.name.c_str(), s.items, s.gpuMs,
                      s.cpuMs, s.gpuMs > 0 ? s.cpuMs / s.gpuMs : 0.0, err.c_str(), truth.c_str(), s.ok ? "ok" : "FAIL");
        out += b;
    }
    return out;
}

std::vector<std::pair<std::string, std::string>> reproduceCommands(const PipelineResult& r) {
    const std::string skin =
        "quatvk skin --vertices skin_vertices.npy --indices skin_indices.npy --weights "
        "skin_weights.npy --transforms skin_transforms.npy --bones " +
        std::to_string(r.skin.bones) + " --method ";
    std::vector<std::pair<std::string, std::string>> v = {
        {"1 poses",
         "quatvk align --groups --src markers_src.npy --dst markers_dst.npy --weights marker_weights.npy -o poses.npy"},
        {"2 resample SLERP", "quatvk slerp --tracks --keys keys.npy --times queries.npy --clamp -o tracks_slerp.npy"},
        {"2 resample NLERP", "quatvk slerp --pairs nlerp_pairs.npy --nlerp -o tracks_nlerp.npy"},
        {"3 joints", "quatvk compose -a joint_parent_inv.npy -b joint_child.npy -o joints.npy"},
        {"3 Euler", "quatvk convert --from quat --to euler --seq " + r.eulerSeq + " -i euler_in.npy -o euler.npy"},
        {"4 means", "quatvk mean --groups -i mean_in.npy -o means.npy"},
    };
    if (r.skin.ran) {
        v.push_back({"5 skin LBS", skin + "lbs -o skin_lbs.npy"});
        v.push_back({"5 skin DQS", skin + "dqs -o skin_dqs.npy"});
    }
    return v;
}

namespace {

const char* kColors[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};

/// Spans of consecutive true entries as bands at x = index / rate (half a frame either side).
void addSpans(std::vector<svg::Band>& bands, const std::vector<bool>& on, double rate, const std::string& name,
              const std::string& color) {
    for (std::size_t i = 0; i < on.size();) {
        if (!on[i]) {
            ++i;
            continue;
        }
        std::size_t j = i;
        while (j < on.size() && on[j]) ++j;
        bands.push_back({(double(i) - 0.5) / rate, (double(j) - 0.5) / rate, name, color});
        i = j;
    }
}

struct Window {
    double t0, t1;
};
Window plotWindow(double dur) {
    if (dur <= 2) return {0, dur};
    double t0 = dur > 3 ? 1.0 : 0.0;
    return {t0, t0 + 2};
}

/// (a) angular speed of one segment's track: truth, SLERP and NLERP resampled.
std::string plotSpeed(const Take& take, const PipelineResult& r, bool standalone, std::string* caption) {
    const std::size_t S = take.segments(), Q = r.gridQueries;
    int seg = take.skeleton.find("left_forearm");
    Window w = plotWindow(take.duration());
    const double qr = Q > 1 ? double(Q - 1) / take.duration() : 240;
    std::size_t i0 = std::size_t(std::floor(w.t0 * qr + 1e-9)),
                i1 = std::min(Q - 1, std::size_t(std::floor(w.t1 * qr + 1e-9)));
    if (seg < 0) {  // the segment of performer 0 that turns the most in the window
        double best = -1;
        for (std::size_t s = 0; s < S; ++s) {
            double tot = 0;
            for (std::size_t i = i0; i < i1; ++i)
                tot += qangle(r.truthAtQuery[r.queryOffsets[s] + i], r.truthAtQuery[r.queryOffsets[s] + i + 1]);
            if (tot > best) best = tot, seg = int(s);
        }
    }
    std::size_t base = r.queryOffsets[std::size_t(seg)];
    svg::Plot p;
    p.title = "angular speed of " + take.skeleton.names[std::size_t(seg)] + ", performer 1";
    p.x = {"time", "s"};
    p.y = {"angular speed", "deg/s"};
    svg::Series truth{"ground truth", {}, {}, svg::Series::Line, "#555555", "5,3", 2.0};
    svg::Series sl{"SLERP (sampleTracks)", {}, {}, svg::Series::Line, kColors[0], "", 1.6};
    svg::Series nl{"NLERP (nlerp)", {}, {}, svg::Series::Line, kColors[1], "", 1.2};
    for (std::size_t i = i0; i < i1; ++i) {
        double t = (double(i) + 0.5) / qr;
        truth.x.push_back(t), sl.x.push_back(t), nl.x.push_back(t);
        truth.y.push_back(qangle(r.truthAtQuery[base + i], r.truthAtQuery[base + i + 1]) * qr * kDeg);
        sl.y.push_back(qangle(r.slerpOut[base + i], r.slerpOut[base + i + 1]) * qr * kDeg);
        nl.y.push_back(qangle(r.nlerpOut[base + i], r.nlerpOut[base + i + 1]) * qr * kDeg);
    }
    svg::Series keys{"keys (" + fmt("%.3g", r.keyRateActual) + " Hz, flagged dropped)",
                     {},
                     {},
                     svg::Series::Markers,
                     "#000000",
                     "",
                     2.5};
    for (std::uint32_t k = r.keyOffsets[std::size_t(seg)]; k < r.keyOffsets[std::size_t(seg) + 1]; ++k)
        if (r.keyTimes[k] >= w.t0 && r.keyTimes[k] <= w.t1) keys.x.push_back(r.keyTimes[k]), keys.y.push_back(0);
    p.series = {truth, nl, sl, keys};
    // The ripple: speed minus the mean speed of its key interval (SLERP: 0 within rounding).
    svg::Plot d;
    d.title = "speed within each key interval minus its mean";
    d.x = {"time", "s"};
    d.y = {"speed - interval mean", "deg/s"};
    svg::Series dsl{"SLERP", {}, {}, svg::Series::Line, kColors[0], "", 1.6};
    svg::Series dnl{"NLERP", {}, {}, svg::Series::Line, kColors[1], "", 1.2};
    {
        const std::uint32_t k0 = r.keyOffsets[std::size_t(seg)], k1 = r.keyOffsets[std::size_t(seg) + 1];
        std::size_t i = i0;
        for (std::uint32_t k = k0; k + 1 < k1; ++k) {
            double ta = r.keyTimes[k], tb = r.keyTimes[k + 1];
            std::vector<std::size_t> idx;
            for (; i < i1 && (double(i) + 0.5) / qr < tb; ++i)
                if ((double(i) / qr) >= ta - 1e-9 && (double(i) + 1) / qr <= tb + 1e-9) idx.push_back(i);
            if (idx.size() < 2) continue;
            double ms = 0, mn = 0;
            for (std::size_t j : idx) ms += sl.y[j - i0], mn += nl.y[j - i0];
            ms /= double(idx.size()), mn /= double(idx.size());
            for (std::size_t j : idx) {
                double t = (double(j) + 0.5) / qr;
                dsl.x.push_back(t), dsl.y.push_back(sl.y[j - i0] - ms);
                dnl.x.push_back(t), dnl.y.push_back(nl.y[j - i0] - mn);
            }
            dsl.x.push_back(NAN), dsl.y.push_back(NAN), dnl.x.push_back(NAN), dnl.y.push_back(NAN);
        }
    }
    d.series = {dnl, dsl};
    if (caption)
        *caption = "(a) Angular speed of one segment's orientation track, keys at " + fmt("%.3g", r.keyRateActual) +
                   " Hz (from the noisy stage-1 poses, flagged frames dropped), resampled at 240 Hz. Left: SLERP turns "
                   "at constant "
                   "speed within each key interval (flat steps; the steps jump with the key noise), the truth is "
                   "smooth. Right: the "
                   "speed minus its interval's mean: NLERP ripples (faster mid-interval), SLERP stays flat.";
    return svg::document({p, d}, 620, 360, "", standalone);
}

/// (b) Euler angles of the three joints over time, gimbal-lock frames marked.
std::string plotEuler(const Take& take, const PipelineResult& r, bool standalone, std::string* caption) {
    const std::size_t P = take.performers, F = take.frames;
    std::vector<svg::Plot> panels;
    EulerSeq seq = EulerSeq::parse(r.eulerSeq);
    const char axn[] = {'x', 'y', 'z'};
    for (std::size_t k = 0; k < r.eulerJoints.size(); ++k) {
        svg::Plot p;
        int seg = r.jointSeg[std::size_t(r.eulerJoints[k])];
        p.title = take.skeleton.names[std::size_t(seg)] + " (" + r.eulerSeq + ")";
        p.x = {"time", "s"};
        p.y = {"angle", "deg"};
        svg::Series ang[3];
        std::vector<bool> near(F), flag(F);
        for (int c = 0; c < 3; ++c) {
            ang[c].name = std::string(c == 0   ? "1st"
                                      : c == 1 ? "2nd"
                                               : "3rd") +
                          " about " + char(std::toupper(axn[seq.axis[c]]));
            ang[c].color = kColors[c];
            ang[c].width = 1.3;
        }
        svg::Series locks{"gimbal-lock flag", {}, {}, svg::Series::Markers, "#000000", "", 3};
        for (std::size_t f = 0; f < F; ++f) {
            std::size_t i = (k * P + 0) * F + f;
            double t = double(f) / take.rate;
            const Vec3& e = r.euler[i];
            double v[3] = {e.x, e.y, e.z};
            for (int c = 0; c < 3; ++c) ang[c].x.push_back(t), ang[c].y.push_back(v[c] * kDeg);
            double mid = r.eulerTruth[i].y;
            double lock = seq.proper() ? std::fabs(std::sin(mid)) : std::fabs(std::cos(mid));
            near[f] = lock < std::sin(15 / kDeg);
            if (r.gimbal[i]) locks.x.push_back(t), locks.y.push_back(v[1] * kDeg);
        }
        p.series = {ang[0], ang[1], ang[2], locks};
        addSpans(p.bands, near, take.rate, "within 15 deg of lock", "#fdd0a2");
        p.y.lo = -180, p.y.hi = 180;
        panels.push_back(p);
    }
    if (caption)
        *caption = "(b) Joint angles (" + r.eulerSeq +
                   ", intrinsic when upper case) of three joints of performer 1 over the take, from "
                   "parent^-1 * child; shaded: within 15 deg of gimbal lock (the first and third angles swing fast "
                   "there), dots: "
                   "frames toEuler flagged as locked (" +
                   std::to_string(r.gimbalCount) + " in the whole crowd).";
    return svg::document(panels, 420, 340, "", standalone);
}

/// (c) recovery error per frame against the truth: median and max over the segments.
std::string plotError(const Take& take, const PipelineResult& r, bool standalone, std::string* caption) {
    const std::size_t F = take.frames, S = take.segments();
    svg::Plot p;
    p.title = "recovery error per frame, performer 1 (all " + std::to_string(S) + " segments)";
    p.x = {"time", "s"};
    p.y = {"rotation error vs truth", "deg"};
    p.y.log = true;
    svg::Series med{"median over segments", {}, {}, svg::Series::Line, kColors[0], "", 1.2};
    svg::Series mx{"max over segments", {}, {}, svg::Series::Line, kColors[1], "", 1.0};
    svg::Series bound{"max bound (noise)", {}, {}, svg::Series::Line, "#777777", "4,3", 1.0};
    std::vector<bool> occ(F);
    std::vector<double> e(S);
    for (std::size_t f = 0; f < F; ++f) {
        double t = double(f) / take.rate, b = 0;
        for (std::size_t s = 0; s < S; ++s) {
            std::size_t g = take.group(0, f, s);
            e[s] = std::max(r.poseErr[g], 1e-6) * kDeg;
            b = std::max(b, r.poseBound[g]);
            occ[f] = occ[f] || r.flagged[g];
        }
        std::nth_element(e.begin(), e.begin() + std::ptrdiff_t(S / 2), e.end());
        med.x.push_back(t), med.y.push_back(e[S / 2]);
        mx.x.push_back(t), mx.y.push_back(*std::max_element(e.begin(), e.end()));
        bound.x.push_back(t), bound.y.push_back(b * kDeg);
    }
    p.series = {bound, mx, med};
    addSpans(p.bands, occ, take.rate, "a segment with < 3 visible markers (filled by SLERP)", "#f4a582");
    if (caption)
        *caption =
            "(c) Rotation error of the recovered segment orientations against the ground truth, per frame (log scale), "
            "with "
            "marker noise " +
            fmt("%.2g", take.noise * 1000) +
            " mm; shaded: frames where a segment had fewer than 3 visible "
            "markers, so stage 1 flagged it and stage 2 filled it from the SLERP track.";
    return svg::document({p}, 900, 340, "", standalone);
}

/// (d) stick figure of performer 1 at a few instants, recovered vs truth, side and front views.
std::string plotFigure(const Take& take, const PipelineResult& r, bool standalone, std::string* caption) {
    const Skeleton& sk = take.skeleton;
    const std::size_t S = sk.size(), F = take.frames;
    std::vector<bool> hasChild(S);
    for (std::size_t s = 0; s < S; ++s)
        if (sk.parent[s] >= 0) hasChild[std::size_t(sk.parent[s])] = true;
    // size of the figure (for spacing): the spread of the truth at frame 0
    double extent = 0;
    for (std::size_t s = 0; s < S; ++s)
        extent = std::max(extent, vnorm(vsub(take.trueT[take.group(0, 0, s)], take.trueT[take.group(0, 0, 0)])));
    extent = std::max(extent, 0.3);
    const int instants = 4;
    svg::Plot side, front;
    side.title = "side view (forward vs up)";
    front.title = "front view (left vs up)";
    side.x = {"forward, figures spaced in time", "m"};
    front.x = {"left, figures spaced in time", "m"};
    side.y = front.y = {"up (relative to pelvis)", "m"};
    side.equalAspect = front.equalAspect = true;
    side.legendBottom = front.legendBottom = true;
    svg::Series rec[2], tru[2];
    for (int v = 0; v < 2; ++v) {
        rec[v] = {"recovered (stages 1-2)", {}, {}, svg::Series::Line, kColors[0], "", 2.2};
        tru[v] = {"ground truth", {}, {}, svg::Series::Line, "#d62728", "4,3", 1.2};
    }
    for (int k = 0; k < instants; ++k) {
        std::size_t f = std::size_t(std::llround(double(F - 1) * k / (instants - 1)));
        std::size_t g0 = take.group(0, f, 0);
        const Quatd& rootQ = take.trueQ[g0];
        Vec3d fwd = qrot(rootQ, take.forward);
        double yaw = std::atan2(fwd.y, fwd.x);
        Quatd unyaw = qaxis(0, 0, 1, -yaw);
        Vec3d origin = take.trueT[g0];
        double shift = 1.3 * extent * k;
        // joint positions: truth, and forward kinematics of the recovered orientations from the recovered root
        std::vector<Vec3d> pt(S), pr(S);
        std::vector<Quatd> qr(S);
        for (std::size_t s = 0; s < S; ++s) {
            std::size_t g = g0 + s;
            pt[s] = take.trueT[g];
            qr[s] = toQd(r.filled[g]);
            pr[s] = sk.parent[s] < 0
                        ? toVd(r.poseT[g])
                        : vadd(pr[std::size_t(sk.parent[s])], qrot(qr[std::size_t(sk.parent[s])], sk.offset[s]));
        }
        auto emit = [&](svg::Series* out, const Vec3d& a, const Vec3d& b) {
            Vec3d la = qrot(unyaw, vsub(a, origin)), lb = qrot(unyaw, vsub(b, origin));
            out[0].x.insert(out[0].x.end(), {la.x + shift, lb.x + shift, NAN});
            out[0].y.insert(out[0].y.end(), {la.z, lb.z, NAN});
            out[1].x.insert(out[1].x.end(), {-la.y + shift, -lb.y + shift, NAN});
            out[1].y.insert(out[1].y.end(), {la.z, lb.z, NAN});
        };
        for (std::size_t s = 0; s < S; ++s) {
            if (sk.parent[s] >= 0) {
                emit(tru, pt[std::size_t(sk.parent[s])], pt[s]);
                emit(rec, pr[std::size_t(sk.parent[s])], pr[s]);
            }
            if (!hasChild[s]) {
                emit(tru, pt[s], vadd(pt[s], qrot(take.trueQ[g0 + s], sk.bone[s])));
                emit(rec, pr[s], vadd(pr[s], qrot(qr[s], sk.bone[s])));
            }
        }
        std::string lab = "t = " + fmt("%.2f", double(f) / take.rate) + " s";
        side.labels.push_back({shift, 1.15 * extent, lab});
        front.labels.push_back({shift, 1.15 * extent, lab});
    }
    front.x.label = "right, figures spaced in time";  // -y: seen from the front, the performer's left is on the right
    side.series = {rec[0], tru[0]};
    front.series = {rec[1], tru[1]};
    side.y.lo = front.y.lo = -1.6 * extent;
    side.y.hi = front.y.hi = 1.3 * extent;
    if (caption)
        *caption =
            "(d) Performer 1 at " + std::to_string(instants) +
            " instants, in its own heading frame: the recovered skeleton "
            "(forward kinematics of the recovered orientations from the recovered pelvis) over the ground truth.";
    return svg::document({side, front}, 560, 360, "", standalone);
}

/// (e) throughput per stage, GPU vs the CPU reference.
std::string plotThroughput(const PipelineResult& r, const RunInfo& info, bool standalone, std::string* caption) {
    svg::Plot p;
    p.title = "throughput per stage: Vulkan on " + info.device + " vs the CPU reference";
    p.x = {"stage", ""};
    p.y = {"throughput", "items/s"};
    p.y.log = true;
    svg::Series g{"quatvk::gpu (" + info.deviceType + " device)", {}, {}, svg::Series::Bars, kColors[0]};
    svg::Series c{"quatvk::cpu reference (double)", {}, {}, svg::Series::Bars, "#aaaaaa"};
    for (const auto& s : r.rows) {
        if (&s == &r.rows.back()) continue;  // the validation summary
        p.categories.push_back(s.name);
        g.y.push_back(s.gpuMs > 0 ? double(s.items) / (s.gpuMs / 1000) : NAN);
        c.y.push_back(s.cpuMs > 0 ? double(s.items) / (s.cpuMs / 1000) : NAN);
    }
    p.series = {g, c};
    if (caption)
        *caption = "(e) Items per second of each stage's library calls (wall time; log scale) on " + info.device +
                   " and of the double-precision CPU reference on the same inputs (which runs on one thread).";
    return svg::document({p}, 900, 340, "", standalone);
}

std::string htmlEscape(const std::string& s) { return svg::escape(s); }

}  // namespace

std::vector<ReportFile> buildReport(const Take& take, const PipelineResult& r, const RunInfo& info) {
    struct PlotDef {
        std::string file;
        std::function<std::string(bool, std::string*)> make;
    };
    std::vector<PlotDef> defs = {
        {"a_angular_speed.svg", [&](bool sa, std::string* c) { return plotSpeed(take, r, sa, c); }},
        {"b_joint_angles.svg", [&](bool sa, std::string* c) { return plotEuler(take, r, sa, c); }},
        {"c_recovery_error.svg", [&](bool sa, std::string* c) { return plotError(take, r, sa, c); }},
        {"d_stick_figure.svg", [&](bool sa, std::string* c) { return plotFigure(take, r, sa, c); }},
        {"e_throughput.svg", [&](bool sa, std::string* c) { return plotThroughput(r, info, sa, c); }},
        {"g_fit_errors.svg", [&](bool sa, std::string* c) { return plotFitErrors(take, r, sa, c); }},
    };
    if (r.skin.ran && r.skin.joint >= 0)
        defs.push_back({"f_skinning.svg", [&](bool sa, std::string* c) { return plotSkin(take, r, sa, c); }});
    std::vector<ReportFile> files;
    files.push_back({"summary.json", summaryJson(take, r, info)});
    std::string figures;
    for (const auto& d : defs) {
        std::string caption;
        files.push_back({d.file, d.make(true, &caption)});
        figures += "<figure>\n" + d.make(false, nullptr) + "<figcaption>" + htmlEscape(caption) + " (also <code>" +
                   d.file + "</code>)</figcaption>\n</figure>\n";
    }
    std::string h;
    h += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\"/>\n<title>quatvk demo "
         "report</title>\n<style>\n"
         "body { font-family: sans-serif; margin: 2em auto; max-width: 1280px; color: #222; line-height: 1.4; }\n"
         "h1 { font-size: 1.6em; } h2 { font-size: 1.2em; margin-top: 1.6em; border-bottom: 1px solid #ddd; }\n"
         "table { border-collapse: collapse; font-size: 0.9em; } td, th { border: 1px solid #ccc; padding: 3px 8px; "
         "text-align: right; }\n"
         "th { background: #f0f0f0; } td.l, th.l { text-align: left; }\n"
         ".ok { color: #1a7f37; font-weight: bold; } .fail { color: #c00; font-weight: bold; }\n"
         "figure { margin: 1.2em 0; } figcaption { font-size: 0.9em; color: #444; max-width: 900px; }\n"
         "code, pre { background: #f6f6f6; font-size: 0.9em; } pre { padding: 0.6em; overflow-x: auto; }\n"
         "</style>\n</head>\n<body>\n";
    h += "<h1>quatvk demo: " + htmlEscape(take.source) + "</h1>\n";
    char buf[600];
    std::snprintf(
        buf, sizeof buf,
        "%zu performers &#215; %zu segments &#215; %zu frames at %.0f Hz (%.1f s): %zu pose problems from %zu marker "
        "points "
        "(noise %.2g mm per coordinate), processed on <b>%s</b> (%s) in %.1f s. Verdict: <span class=\"%s\">%s</span>.",
        take.performers, take.segments(), take.frames, take.rate, take.duration(), take.groups(), take.src.size(),
        take.noise * 1000, htmlEscape(info.device).c_str(), htmlEscape(info.deviceType).c_str(), info.seconds,
        r.ok ? "ok" : "fail", r.ok ? "every stage within tolerance" : "SOME STAGES FAILED");
    h += std::string("<p>") + buf + "</p>\n<p>Command: <code>" + htmlEscape(info.command) + "</code></p>\n";
    h += "<h2>Stages</h2>\n<table>\n<tr><th class=\"l\">stage</th><th class=\"l\">library "
         "calls</th><th>items</th><th>GPU ms</th>"
         "<th>of it device ms</th><th>CPU ms</th><th>speed-up</th><th>max err vs CPU</th><th>truth err median / p99 / "
         "max (deg)</th><th>bound (deg)</th>"
         "<th>verdict</th></tr>\n";
    for (const auto& s : r.rows) {
        std::snprintf(
            buf, sizeof buf,
            "<tr><td class=\"l\">%s</td><td "
            "class=\"l\">%s</td><td>%zu</td><td>%.1f</td><td>%.1f</td><td>%.1f</td><td>%.1fx</td><td>%.1e %s</td>",
            htmlEscape(s.name).c_str(), htmlEscape(s.calls).c_str(), s.items, s.gpuMs, s.deviceMs, s.cpuMs,
            s.gpuMs > 0 ? s.cpuMs / s.gpuMs : 0.0, s.maxErrVsCpu, htmlEscape(s.errUnit).c_str());
        h += buf;
        if (s.hasTruth)
            h += "<td>" + fmt("%.3g", s.truthMedian * kDeg) + " / " + fmt("%.3g", s.truthP99 * kDeg) + " / " +
                 fmt("%.3g", s.truthMax * kDeg) + "</td><td>" + fmt("%.2g", s.truthBoundMax * kDeg) + "</td>";
        else if (&s == &r.rows.back())
            h += "<td>" + fmt("%.2f", s.worstTruthRatio) + " of the bound (worst)</td><td>-</td>";
        else h += "<td>-</td><td>-</td>";
        h += std::string("<td class=\"") + (s.ok ? "ok\">ok" : "fail\">FAIL") + "</td></tr>\n";
    }
    h += "</table>\n<ul>\n";
    for (const auto& s : r.rows)
        if (!s.note.empty()) h += "<li><b>" + htmlEscape(s.name) + "</b>: " + htmlEscape(s.note) + "</li>\n";
    h += "</ul>\n";
    h += "<p>GPU ms: wall time of the stage's batched library calls (one call per operation, after a warm-up that "
         "compiles the "
         "pipelines); device ms: the part the device spent in its kernels (timestamp queries), the rest is data "
         "movement "
         "and the host's share of the work (Horn's 4x4 eigenproblems and the means' are finished on the host). CPU ms: "
         "the double-precision CPU reference (quatvk::cpu) on the same inputs. Max err vs CPU is held to the "
         "library's tolerances (quaternion components 2e-6, angles 4e-6 rad, SLERP 1e-6, rotations from alignGroups "
         "2e-6 rad, "
         "from meanGroups 2e-6 rad scaled by conditioning as <code>quatvk validate</code> does, skinned points "
         "2e-6 &#215; max(1, |p|)). The truth error is "
         "the rotation angle to the ground truth; each item is held to its own bound: stage 1 "
         "7&#963;/&#8730;&#955;<sub>min</sub> "
         "of its visible markers' inertia (&#963; = the noise plus float32 rounding; the plain fit: groups without "
         "marker faults, the robust fit: the clean markers it kept), stage 2 the interpolation error "
         "of the exact "
         "keys plus the worst key bound of the track, stage 3 the sum of the two segments' bounds (Euler angles: "
         "divided by the "
         "distance to gimbal lock), stage 4 4 &#215; the worst item bound / the relative eigenvalue gap.</p>\n";
    h += "<h2>Plots</h2>\n" + figures;
    h += "<h2>What each stage demonstrates</h2>\n<ol>\n"
         "<li><b>Markers &#8594; segment poses</b> (<code>alignGroups</code>): every segment of every frame of every "
         "performer is one "
         "weighted Horn problem (weights = visibility) in one call; frames with fewer than 3 visible markers come back "
         "flagged "
         "(exactly those: checked) and are not trusted. The take's markers carry faults (label swaps between "
         "neighbouring markers, ghost markers far off): the groups with a visible marker beyond 5&#963; of the plain "
         "fit are fitted again, by <code>alignRansac</code> and then <code>alignGroupsRobust</code> (truncated least "
         "squares, threshold 5&#963;) from the RANSAC fit; a group where another rigid fit explains as many markers "
         "is ambiguous and flagged. These poses, within the noise bound of the clean markers, feed the later stages, "
         "and plot (g) compares both fits' errors.</li>\n"
         "<li><b>Poses &#8594; animation at another rate</b> (<code>sampleTracks</code>, <code>nlerp</code>): ragged "
         "keyframe tracks "
         "(flagged frames dropped) resampled at 240 Hz; the flagged frames are filled from the SLERP track.</li>\n"
         "<li><b>Joint angles</b> (<code>inverse</code>, <code>multiply</code>, <code>toEuler</code>): "
         "parent&#8315;&#185;&#183;child for every "
         "joint, Euler angles of three joints with gimbal-lock flags.</li>\n"
         "<li><b>Means</b> (<code>meanGroups</code>): the mean orientation of every segment over the session and of "
         "one segment over "
         "the crowd per frame, in one call.</li>\n"
         "<li><b>Skinning</b> (<code>skin</code>): a capsule mesh around the skeleton moved by every performer's "
         "poses, by linear blending and by dual quaternions, many characters per call.</li>\n"
         "<li><b>Validation</b>: every stage against the CPU reference and against the ground truth.</li>\n</ol>\n";
    h += "<h2>Reproduce a stage with the quatvk command</h2>\n<p>";
    h +=
        info.exported
            ? "The .npy files below were written by <code>--export</code> into this folder."
            : "Run the demo with <code>--export</code> to write the .npy files these commands read (into this folder).";
    h += " Layouts are the CLI's own (<code>quatvk &lt;command&gt; --help</code>); ids are group or track "
         "indices.</p>\n<pre>";
    for (const auto& [stage, cmd] : reproduceCommands(r)) h += htmlEscape("# " + stage + "\n" + cmd + "\n");
    h += "</pre>\n</body>\n</html>\n";
    files.push_back({"report.html", h});
    return files;
}

}  // namespace quatvk::demo
