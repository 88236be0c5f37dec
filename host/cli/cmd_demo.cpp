// quatvk demo: a motion-capture session processed on the GPU, checked against the CPU reference
// and the ground truth, written up as a report. The work is library-level code in host/demo/
// (take.hpp, pipeline.hpp, report.hpp); this file is options, output folder and export.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <mutex>
#include <optional>
#include <system_error>
#include <thread>

#include "bvh.hpp"
#include "bvh_take.hpp"
#include "commands.hpp"
#include "io/output.hpp"
#include "pipeline.hpp"
#include "report.hpp"
#include "take.hpp"

namespace quatvk::cli {
namespace {

namespace fs = std::filesystem;
constexpr const char* kMarker = ".quatvk-demo";  // marks a folder this command wrote (and may replace)

struct DemoOptions {
    demo::TakeOptions take;
    std::string bvh;
    std::string out = "quatvk-demo";
    std::string device;
    bool json = false, exportNpy = false, skin = true;
};

DemoOptions parseOptions(const Args& args) {
    DemoOptions o;
    o.bvh = args.value("bvh", "");
    if (args.flag("bvh") && o.bvh.empty()) throw UsageError("--bvh needs a file name");
    const bool bvh = !o.bvh.empty();
    if (bvh && args.flag("segments"))
        throw UsageError("--segments applies to the built-in skeleton; a BVH file brings its own");
    long long performers = args.integer("performers", bvh ? 1 : 32);
    if (performers < 1 || performers > 4096)
        throw UsageError("--performers must be 1..4096, got " + std::to_string(performers));
    o.take.performers = std::size_t(performers);
    double seconds = args.number("seconds", bvh ? 0 : 20);  // BVH: 0 = the whole take
    if (!(seconds >= 0.1 && seconds <= 600) && !(bvh && !args.flag("seconds")))
        throw UsageError("--seconds must be 0.1..600, got " + args.value("seconds", ""));
    o.take.seconds = seconds;
    long long segments = args.integer("segments", long(demo::kBuiltinSegments));
    if (segments < 2 || segments > long(demo::kBuiltinSegments))
        throw UsageError("--segments must be 2.." + std::to_string(demo::kBuiltinSegments) + ", got " +
                         std::to_string(segments));
    o.take.segments = std::size_t(segments);
    double noise = args.number("noise", 1.0);
    // The truth bound is first order in the noise: it holds while the noise is small against the
    // marker clusters (radius 2.5..13 cm); at 10 mm it was measured to fail now and then.
    if (!(noise >= 0 && noise <= 5)) throw UsageError("--noise (mm) must be 0..5, got " + args.value("noise", ""));
    o.take.noise = noise / 1000;
    long long seed = args.integer("seed", 1);
    if (seed < 0) throw UsageError("--seed must be >= 0, got " + std::to_string(seed));
    o.take.seed = std::uint64_t(seed);
    o.out = args.value("out", "quatvk-demo");
    if (o.out.empty()) throw UsageError("--out needs a folder name");
    o.device = args.value("device", "");
    if (o.device == "cpu")
        throw UsageError(
            "--device cpu: the demo compares a Vulkan device with the CPU reference; name a Vulkan device");
    if (const char* env = std::getenv("QUATVK_DEVICE"); o.device.empty() && env && std::string(env) == "cpu")
        throw UsageError(
            "QUATVK_DEVICE=cpu: the demo compares a Vulkan device with the CPU reference; unset it or give --device "
            "NAME|INDEX");
    o.json = args.flag("json");
    o.exportNpy = args.flag("export");
    o.skin = !args.flag("no-skin");
    // about 10^7 pose problems at most (memory: ~0.5 KB per problem); a BVH take is checked once read
    double groups = bvh ? 0 : double(o.take.performers) * (o.take.seconds * o.take.rate + 1) * double(o.take.segments);
    if (groups > 1e7)
        throw UsageError("the take would have " + std::to_string(std::llround(groups)) +
                         " pose problems (performers x frames x segments); at most 10^7");
    return o;
}

/// The folder must be new, empty, or one this command wrote before (it holds the marker file).
void checkReplaceable(const fs::path& out) {
    std::error_code ec;
    if (!fs::exists(fs::symlink_status(out, ec))) return;
    if (!fs::is_directory(fs::symlink_status(out, ec)))
        throw UsageError("--out " + out.string() + " exists and is not a folder; not replacing it");
    if (fs::is_empty(out, ec)) return;
    if (!fs::exists(out / kMarker))
        throw UsageError("--out " + out.string() + " exists and was not written by quatvk demo (no " + kMarker +
                         " file); not replacing it");
}

/// --out as a folder path: "rep/" names the folder rep; ".", ".." and "/" name no folder that
/// could be replaced (exit 2, before the run).
fs::path outputFolder(const std::string& arg) {
    std::string s = arg;
    while (s.size() > 1 && s.back() == '/') s.pop_back();
    const fs::path out(s);
    const std::string name = out.filename().string();
    if (name.empty() || name == "." || name == "..") throw UsageError("--out must name a folder (got '" + arg + "')");
    return out;
}

fs::path tempSibling(const fs::path& out, const char* kind) {
    const fs::path parent = out.has_parent_path() ? out.parent_path() : fs::path(".");
    std::string name = ".";  // appended piece by piece (GCC 12 warns falsely on "." + string)
    name += out.filename().string();
    name += '.';
    name += kind;
    name += '.';
    name += std::to_string(getpid());
    return parent / name;
}

/// Before the run: the folder's parent must take a new folder with a file in it, as the report
/// will need at the end (a missing or read-only parent, a read-only or full file system: exit 3
/// now, not after the whole run). The probe is removed again, so that an interrupted run leaves
/// nothing behind. Space for the whole report is not reserved: a disk that fills up during the
/// run still fails at the end (exit 3, the old folder kept).
void probeOutput(const fs::path& out) {
    const fs::path tmp = tempSibling(out, "probe"), file = tmp / kMarker;
    auto fail = [&](int err) {
        std::error_code ec;
        fs::remove_all(tmp, ec);
        throw SystemError("cannot write the report folder " + out.string() + ": " + std::strerror(err));
    };
    std::error_code ec;
    fs::remove_all(tmp, ec);
    if (::mkdir(tmp.c_str(), 0700) != 0) fail(errno);
    const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
    if (fd < 0) fail(errno);
    static const char kProbe[] = "written by quatvk demo: a check that the folder can be written\n";
    const ssize_t n = ::write(fd, kProbe, sizeof kProbe - 1);
    const int err = n < 0 ? errno : n != ssize_t(sizeof kProbe - 1) ? ENOSPC : 0;
    if (::close(fd) != 0 && err == 0 && errno != EINTR) fail(errno);
    if (err) fail(err);
    fs::remove_all(tmp, ec);
}

/// Writes everything into a temporary sibling folder (each file through the one output writer,
/// output.hpp), then swaps it into place. Failures are SystemError (exit 3), the old folder kept.
void writeOutput(const fs::path& out, const std::vector<demo::ReportFile>& files,
                 const std::function<void(const fs::path&)>& extra) {
    fs::path tmp = tempSibling(out, "tmp");
    fs::path old = tempSibling(out, "old");
    std::error_code ec;
    fs::remove_all(tmp, ec);
    try {
        fs::create_directories(tmp);
        for (const auto& f : files) writeText((tmp / f.name).string(), f.contents);
        if (extra) extra(tmp);
        writeText((tmp / kMarker).string(), "written by quatvk demo; the next run replaces this folder\n");
        bool had = fs::exists(fs::symlink_status(out, ec));
        if (had) fs::rename(out, old);
        try {
            fs::rename(tmp, out);
        } catch (...) {
            if (had) fs::rename(old, out, ec);
            throw;
        }
        if (had) fs::remove_all(old, ec);
    } catch (const fs::filesystem_error& e) {
        fs::remove_all(tmp, ec);
        throw SystemError(std::string("cannot write the report folder: ") + e.what());
    } catch (...) {
        fs::remove_all(tmp, ec);
        throw;
    }
}

void exportNpy(const fs::path& dir, const demo::Take& take, const demo::PipelineResult& r) {
    auto put = [&](const char* name, std::size_t rows, std::size_t cols, const std::vector<float>& v) {
        writeTable((dir / name).string(), rows, cols, v);
    };
    const std::size_t G = take.groups(), N = take.src.size();
    std::vector<float> v;
    auto points = [&](const std::vector<Vec3>& p, const char* name) {
        v.assign(N * 4, 0);
        for (std::size_t g = 0; g < G; ++g)
            for (std::uint32_t i = take.offsets[g]; i < take.offsets[g + 1]; ++i)
                v[4 * i] = float(g), v[4 * i + 1] = p[i].x, v[4 * i + 2] = p[i].y, v[4 * i + 3] = p[i].z;
        put(name, N, 4, v);
    };
    points(take.src, "markers_src.npy");
    points(take.dst, "markers_dst.npy");
    put("marker_weights.npy", N, 1, take.weight);
    v.assign(G * 10, 0);
    for (std::size_t g = 0; g < G; ++g) {
        float* o = &v[10 * g];
        o[0] = r.poseQ[g].x, o[1] = r.poseQ[g].y, o[2] = r.poseQ[g].z, o[3] = r.poseQ[g].w;
        o[4] = r.poseT[g].x, o[5] = r.poseT[g].y, o[6] = r.poseT[g].z, o[7] = 1, o[8] = 0, o[9] = float(r.poseFlags[g]);
    }
    put("poses.npy", G, 10, v);
    const std::size_t T = r.keyOffsets.size() - 1, K = r.keys.size(), Q = r.queryTimes.size();
    v.assign(K * 6, 0);
    for (std::size_t j = 0; j < T; ++j)
        for (std::uint32_t k = r.keyOffsets[j]; k < r.keyOffsets[j + 1]; ++k) {
            float* o = &v[6 * k];
            o[0] = float(j), o[1] = float(r.keyTimes[k]), o[2] = r.keys[k].x, o[3] = r.keys[k].y, o[4] = r.keys[k].z,
            o[5] = r.keys[k].w;
        }
    put("keys.npy", K, 6, v);
    v.assign(Q * 2, 0);
    for (std::size_t j = 0; j < T; ++j)
        for (std::uint32_t i = r.queryOffsets[j]; i < r.queryOffsets[j + 1]; ++i)
            v[2 * i] = float(j), v[2 * i + 1] = float(r.queryTimes[i]);
    put("queries.npy", Q, 2, v);
    auto quats = [&](const std::vector<Quat>& q, const char* name) {
        v.resize(q.size() * 4);
        for (std::size_t i = 0; i < q.size(); ++i)
            v[4 * i] = q[i].x, v[4 * i + 1] = q[i].y, v[4 * i + 2] = q[i].z, v[4 * i + 3] = q[i].w;
        put(name, q.size(), 4, v);
    };
    quats(r.slerpOut, "tracks_slerp.npy");
    quats(r.nlerpOut, "tracks_nlerp.npy");
    quats(r.filled, "poses_filled.npy");
    quats(r.jointA, "joint_parent_inv.npy");
    quats(r.jointB, "joint_child.npy");
    quats(r.relative, "joints.npy");
    quats(r.eulerIn, "euler_in.npy");
    v.resize(r.nlerpT.size() * 9);
    for (std::size_t i = 0; i < r.nlerpT.size(); ++i) {
        const Quat &a = r.nlerpQ0[i], &b = r.nlerpQ1[i];
        float* o = &v[9 * i];
        o[0] = a.x, o[1] = a.y, o[2] = a.z, o[3] = a.w, o[4] = b.x, o[5] = b.y, o[6] = b.z, o[7] = b.w,
        o[8] = r.nlerpT[i];
    }
    put("nlerp_pairs.npy", r.nlerpT.size(), 9, v);
    v.resize(r.meanIn.size() * 5);
    for (std::size_t m = 0; m + 1 < r.meanOffsets.size(); ++m)
        for (std::uint32_t i = r.meanOffsets[m]; i < r.meanOffsets[m + 1]; ++i) {
            const Quat& q = r.meanIn[i];
            float* o = &v[5 * i];
            o[0] = float(m), o[1] = q.x, o[2] = q.y, o[3] = q.z, o[4] = q.w;
        }
    put("mean_in.npy", r.meanIn.size(), 5, v);
    if (const demo::SkinResult& k = r.skin; k.ran) {  // stage 5: the rig and every character's bone transforms
        put("skin_vertices.npy", k.vertices, 3, k.rigVertices);
        put("skin_indices.npy", k.vertices, k.influences, k.rigIndices);
        put("skin_weights.npy", k.vertices, k.influences, k.rigWeights);
        put("skin_transforms.npy", k.characters * k.bones, 7, k.transforms);
    }
}

}  // namespace

int cmdDemo(const std::vector<std::string>& argv) {
    std::vector<OptionSpec> specs = {
        {"bvh", 0, true,
         "process a BVH motion-capture file instead of the built-in crowd (virtual markers are placed on its skeleton)",
         "FILE"},
        {"performers", 0, true,
         "performers in the built-in crowd (default 32; with --bvh: copies of the take with their own noise, default "
         "1)",
         "N"},
        {"seconds", 0, true,
         "length of the built-in take in seconds at 120 Hz (default 20; with --bvh: the first S seconds, default all)",
         "S"},
        {"segments", 0, true, "segments per skeleton, 2..21 (default 21)", "N"},
        {"noise", 0, true, "marker noise, standard deviation per coordinate in mm, 0..5 (default 1)", "MM"},
        {"seed", 0, true, "random seed of the take (default 1)", "S"},
        {"out", 0, true, "report folder, replaced on each run (default quatvk-demo)", "DIR"},
        {"json", 0, false, "print summary.json instead of the table", ""},
        {"export", 0, false, "also write the take, poses and tracks as .npy files (the CLI's layouts)", ""},
        {"no-skin", 0, false, "leave out stage 5 (skinning a mesh per performer by LBS and DQS)", ""},
        {"device", 0, true, "Vulkan device: index or name substring (default: $QUATVK_DEVICE, else the best)",
         "NAME|INDEX"},
        {"help", 'h', false, "show this help", ""},
    };
    if (handleHelp(argv,
                   "quatvk demo [--bvh FILE] [--performers N] [--seconds S] [--segments N] [--noise MM] [--seed S] "
                   "[--out DIR] [--json] [--export] [--no-skin] [--device D]",
                   specs,
                   "A motion-capture session of a crowd (built in, from the seed: ~20 rigid segments per\n"
                   "performer, 4-8 markers each, noise and occlusion) processed on the GPU in batched calls:\n"
                   "  1 poses     markers -> segment poses (alignGroups, weights = visibility)\n"
                   "  2 resample  keyframe tracks at 30 Hz -> 240 Hz (sampleTracks SLERP, nlerp NLERP)\n"
                   "  3 joints    parent^-1 * child (inverse, multiply), Euler angles of three joints\n"
                   "  4 means     mean orientation per segment and over the crowd (meanGroups)\n"
                   "  5 skin      a capsule mesh per performer, every few frames, by LBS and DQS (skin)\n"
                   "  6 validate  every stage against the CPU reference and the ground truth\n"
                   "Prints one line per stage; writes DIR/report.html, the plots as .svg, summary.json.\n"
                   "Exit 1 if any stage is out of tolerance (vs the CPU or beyond the noise bound)."))
        return kOk;
    Args args(argv, specs);
    DemoOptions o = parseOptions(args);
    const fs::path out = outputFolder(o.out);
    checkReplaceable(out);
    std::optional<demo::Bvh> bvh;
    if (!o.bvh.empty()) {
        bvh = demo::readBvh(o.bvh);  // bad input: InputError naming file and line (exit 2), nothing written
        double frames = o.take.seconds > 0
                            ? std::min(double(bvh->frames), std::floor(o.take.seconds / bvh->frameTime + 1e-9) + 1)
                            : double(bvh->frames);
        if (double(o.take.performers) * frames * double(bvh->joints.size()) > 1e7)
            throw UsageError("the take would have more than 10^7 pose problems (performers x frames x joints)");
        // The 240 Hz resampling grid of stage 2 grows with the take's duration, which the header
        // sets (Frame Time: 1e9 with 3 frames is 63 years): bounded before anything is allocated.
        const double seconds = (frames - 1) * bvh->frameTime;
        const double tracks = double(o.take.performers) * double(bvh->joints.size());
        if (const double grid = demo::gridQueries(tracks, seconds); !(grid <= demo::kMaxGridQueries)) {
            char b[400];
            std::snprintf(
                b, sizeof b,
                "%s:%zu: %.0f frames of Frame Time: %.6g s make a take of %.6g s; resampled at 240 Hz its %.0f "
                "tracks (performers x joints) would need %.3g points, at most %.3g (--seconds S takes the first S "
                "seconds)",
                bvh->source.c_str(), bvh->frameTimeLine, frames, bvh->frameTime, seconds, tracks, grid,
                demo::kMaxGridQueries);
            throw InputError(b);
        }
    }
    probeOutput(out);
    auto t0 = std::chrono::steady_clock::now();
    auto since = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
    // Progress on a terminal only: the stage, the share of stages done and the elapsed time,
    // redrawn twice a second by a ticker once the run has taken more than a second.
    const bool tty = isatty(STDERR_FILENO) == 1;
    std::mutex pm;
    std::condition_variable pcv;
    std::string stageName = "generating the take";
    double stageFraction = 0;
    bool finished = false;
    auto progress = [&](std::string_view stage, double fraction) {
        std::lock_guard<std::mutex> lock(pm);
        stageName = std::string(stage);
        stageFraction = fraction;
    };
    std::thread ticker;
    if (tty)
        ticker = std::thread([&] {
            std::unique_lock<std::mutex> lock(pm);
            while (!pcv.wait_for(lock, std::chrono::milliseconds(500), [&] { return finished; }))
                if (since() > 1.0) {
                    std::fprintf(stderr, "\r\033[Kquatvk demo: %3.0f%%  %6.1f s  %s", stageFraction * 100, since(),
                                 stageName.c_str());
                    std::fflush(stderr);
                }
            std::fprintf(stderr, "\r\033[K");
            std::fflush(stderr);
        });
    struct Stop {
        std::mutex& m;
        std::condition_variable& cv;
        bool& done;
        std::thread& t;
        void stop() {
            {
                std::lock_guard<std::mutex> lock(m);
                done = true;
            }
            cv.notify_all();
            if (t.joinable()) t.join();
        }
        ~Stop() { stop(); }
    } stopTicker{pm, pcv, finished, ticker};

    ContextOptions co;
    co.device = o.device;
    Context ctx(co);
    demo::RunInfo info;
    demo::Take take;
    auto tg = std::chrono::steady_clock::now();
    if (bvh) {
        demo::BvhTakeOptions bo;
        bo.performers = o.take.performers;
        bo.seconds = o.take.seconds;
        bo.noise = o.take.noise;
        bo.seed = o.take.seed;
        take = demo::takeFromBvh(ctx, *bvh, bo);
    } else {
        take = demo::generateTake(o.take);
    }
    info.generateMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - tg).count();
    demo::PipelineOptions po;
    po.progress = progress;
    po.keepInputs = o.exportNpy;
    po.skin.enabled = o.skin;
    demo::PipelineResult r = demo::runPipeline(ctx, take, po);
    info.device = ctx.device().name;
    info.deviceType = ctx.device().type;
    info.driver = ctx.device().driver;
    info.command = "quatvk demo";
    for (const auto& a : argv) info.command += " " + a;
    info.exported = o.exportNpy;
    info.seconds = since();
    progress("writing the report", 1);
    auto files = demo::buildReport(take, r, info);
    writeOutput(out, files,
                o.exportNpy ? std::function<void(const fs::path&)>([&](const fs::path& d) { exportNpy(d, take, r); })
                            : std::function<void(const fs::path&)>());
    stopTicker.stop();  // before the table: stdout and stderr may share the terminal
    if (o.json) {
        std::fputs(files[0].contents.c_str(), stdout);
    } else {
        std::printf(
            "quatvk demo: %s: %zu performers x %zu segments x %zu frames at %.0f Hz (%.1f s), %zu marker points, noise "
            "%.2g mm\n",
            take.source.c_str(), take.performers, take.segments(), take.frames, take.rate, take.duration(),
            take.src.size(), take.noise * 1000);
        if (!take.note.empty()) std::printf("%s\n", take.note.c_str());
        std::printf(
            "device: %s (%s); GPU ms = wall time of the stage's library calls, CPU ms = the double CPU reference, comp "
            "= quaternion component\n\n",
            info.device.c_str(), info.deviceType.c_str());
        std::fputs(demo::stageTable(r).c_str(), stdout);
        std::printf("\n");
        for (const auto& s : r.rows)
            std::printf("  %-17s %s%s%s\n", s.name.c_str(), s.calls.c_str(), s.note.empty() ? "" : ": ",
                        s.note.c_str());
        std::printf(
            "\ntruth bound: stage 1 = 7 sigma / sqrt(lambda_min) of each problem's visible markers (sigma = noise + "
            "float32 "
            "rounding); later stages add their interpolation error and the bounds of their inputs\n");
        std::printf("%s in %.1f s; report: %s\n", r.ok ? "all stages ok" : "SOME STAGES FAILED", info.seconds,
                    (out / "report.html").string().c_str());
    }
    return r.ok ? kOk : kCheckFailed;
}

}  // namespace quatvk::cli
