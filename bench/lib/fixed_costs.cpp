// The fixed-cost records of `quatvk bench`: Vulkan start, Context creation, an empty dispatch,
// first dispatches, many small calls against one, and whole `quatvk convert` processes.
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <stdexcept>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include "lib/cases.hpp"
#include "lib/runner.hpp"
#include "quatvk/ops.hpp"

extern "C" char** environ;

namespace quatvk::bench {
namespace {

/// Runs argv with env; wall seconds, or throws with the exit status.
double runProcess(const std::vector<std::string>& argv, const std::vector<std::string>& env) {
    std::vector<char*> a, e;
    for (auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
    a.push_back(nullptr);
    for (auto& s : env) e.push_back(const_cast<char*>(s.c_str()));
    e.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
    pid_t pid;
    const double t0 = now();
    int rc = posix_spawn(&pid, argv[0].c_str(), &fa, nullptr, a.data(), e.data());
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) throw std::runtime_error("cannot start " + argv[0] + ": " + std::strerror(rc));
    int status = 0;
    waitpid(pid, &status, 0);
    const double t = now() - t0;
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
        throw std::runtime_error("start-up record: `" + argv[0] + " " + argv[1] + " ...` failed (status " +
                                 std::to_string(status) + ")");
    return t;
}

}  // namespace

void fixedCostsBefore(Runner& R, double tEnum, double tCtx) {
    Context& ctx = R.ctx;
    const Options& opt = R.opt;
    R.fixed("vulkan_enumerate", std::nullopt, tEnum);
    R.fixed("context_create", std::nullopt, tCtx);
    // An empty dispatch's submit-to-wait, approximated by the smallest call of the cheapest
    // kernel: conjugate of one quaternion (quatvk has no public empty dispatch).
    std::vector<Quat> q1 = quats(1, 2), o1(1);
    gpu::conjugate(ctx, q1, o1);
    std::vector<double> w, d;
    for (int i = 0; i < (opt.quick ? 50 : 200); ++i) {
        double dd = 0;
        w.push_back(R.timeReps([&] { gpu::conjugate(ctx, q1, o1); }, 1, &dd));
        d.push_back(dd);
    }
    R.fixed("empty_dispatch", 1.0, median(w), median(d));
}

void fixedCostsAfter(Runner& R, const ContextOptions& co, const std::vector<std::string>& ops) {
    Context& ctx = R.ctx;
    // First dispatch of each kernel on a fresh Context (pipeline creation / shader compile).
    std::vector<double> again;
    for (const auto& op : ops) {
        double c0 = now();
        Context fresh(co);
        again.push_back(now() - c0);
        Case c = makeCase(op, fresh, isGroupOp(op) ? 1000 : 1024);
        const auto& f = c.gpuE2e ? c.gpuE2e : c.gpu;
        const double t1 = now();
        f();
        const double first = now() - t1;
        R.fixed("first_dispatch_" + op, c.items, first, fresh.lastDeviceTimeNs() * 1e-9);
    }
    R.fixed("context_create_again", std::nullopt, median(again));
    // 1,000 calls of 1,000 items against one call of 10^6 (to_matrix).
    const std::size_t N = 1000000;
    std::vector<Quat> q = quats(N, 3);
    std::vector<Mat3> m(N);
    std::span<const Quat> qs(q);
    std::span<Mat3> ms(m);
    gpu::toMatrix(ctx, qs, ms);
    std::vector<double> many, one;
    for (int p = 0; p < 3; ++p) {
        double a = now();
        for (std::size_t k = 0; k < 1000; ++k)
            gpu::toMatrix(ctx, qs.subspan(k * 1000, 1000), ms.subspan(k * 1000, 1000));
        many.push_back(now() - a);
        a = now();
        gpu::toMatrix(ctx, qs, ms);
        one.push_back(now() - a);
    }
    R.fixed("to_matrix_1000_calls_of_1000", double(N), median(many), std::nullopt, "gpu", true);
    R.fixed("to_matrix_1_call_of_1000000", double(N), median(one), std::nullopt, "gpu", true);
}

void startupCosts(Runner& R) {
    const Options& opt = R.opt;
    // A small `quatvk convert` process (1,000 quaternions, CSV to CSV) with an empty driver
    // cache ($XDG_CACHE_HOME, Mesa and NVIDIA caches pointed there) and a warm one.
    namespace fs = std::filesystem;
    char tmpl[] = "/tmp/quatvk-bench-XXXXXX";
    if (!mkdtemp(tmpl)) throw std::runtime_error("cannot make a temporary folder");
    const fs::path dir = tmpl;
    {
        std::ofstream f(dir / "in.csv");
        for (const Quat& e : quats(1000, 4)) f << e.x << ',' << e.y << ',' << e.z << ',' << e.w << '\n';
    }
    std::vector<std::string> base;
    for (char** e = environ; *e; ++e) {
        std::string s = *e;
        if (s.rfind("XDG_CACHE_HOME=", 0) == 0 || s.rfind("MESA_SHADER_CACHE", 0) == 0 ||
            s.rfind("MESA_GLSL_CACHE", 0) == 0 || s.rfind("__GL_SHADER_DISK_CACHE", 0) == 0)
            continue;
        base.push_back(s);
    }
    auto envFor = [&](const fs::path& cache) {
        auto e = base;
        e.push_back("XDG_CACHE_HOME=" + cache.string());
        e.push_back("__GL_SHADER_DISK_CACHE_PATH=" + (cache / "nvidia").string());
        return e;
    };
    auto argv = [&](bool cpu) {
        std::vector<std::string> a = {opt.cliExe, "convert",
                                      "--from",   "quat",
                                      "--to",     "matrix",
                                      "-i",       (dir / "in.csv").string(),
                                      "-o",       (dir / "out.csv").string()};
        if (cpu) a.insert(a.end(), {"--device", "cpu"});
        else if (!opt.device.empty()) a.insert(a.end(), {"--device", opt.device});
        return a;
    };
    std::vector<double> cold, warm, cpu;
    const int reps = opt.quick ? 1 : 3;
    for (int r = 0; r < reps; ++r) {
        fs::path c = dir / ("cache" + std::to_string(r));
        fs::create_directories(c / "nvidia");
        cold.push_back(runProcess(argv(false), envFor(c)));
        warm.push_back(runProcess(argv(false), envFor(c)));
        cpu.push_back(runProcess(argv(true), envFor(c)));
    }
    R.fixed("cli_convert_cold_cache", 1000.0, median(cold));
    R.fixed("cli_convert_warm_cache", 1000.0, median(warm));
    R.fixed("cli_convert_no_vulkan", 1000.0, median(cpu), std::nullopt, "cpu_ref");
    if (!opt.quick) {
        // File to file, as bench/convert_file.sh (which also times numpy + scipy): 2,000,000
        // quaternions -> rotation matrices, .npy -> .npy and CSV -> CSV, process start to exit,
        // warm driver cache; the default device (gpu) and --device cpu (cpu_ref), interleaved.
        constexpr std::size_t kRows = 2000000;
        const std::vector<Quat> q = quats(kRows, 12);
        {  // the inputs, written here: the CLI's table writer is not linked into this library
            std::string h = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + std::to_string(kRows) + ", 4), }";
            while ((10 + h.size() + 1) % 64 != 0) h += ' ';
            h += '\n';
            std::ofstream f(dir / "q.npy", std::ios::binary);
            const unsigned char pre[8] = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0};
            const unsigned char len[2] = {static_cast<unsigned char>(h.size() & 0xff),
                                          static_cast<unsigned char>(h.size() >> 8)};
            f.write(reinterpret_cast<const char*>(pre), 8);
            f.write(reinterpret_cast<const char*>(len), 2);
            f.write(h.data(), std::streamsize(h.size()));
            f.write(reinterpret_cast<const char*>(q.data()), std::streamsize(q.size() * sizeof(Quat)));
            std::string csv;
            csv.reserve(kRows * 48);
            char line[128];
            for (const Quat& e : q) {
                const int k = std::snprintf(line, sizeof line, "%.9g,%.9g,%.9g,%.9g\n", e.x, e.y, e.z, e.w);
                csv.append(line, std::size_t(k));
            }
            std::ofstream c(dir / "q.csv", std::ios::binary);
            c.write(csv.data(), std::streamsize(csv.size()));
            f.close();
            c.close();
            if (!f || !c) throw std::runtime_error("cannot write the convert_file inputs in " + dir.string());
        }
        auto fileArgv = [&](const char* ext, bool onCpu) {
            const std::string in = (dir / (std::string("q.") + ext)).string(),
                              out = (dir / (std::string("m.") + ext)).string();
            std::vector<std::string> a = {opt.cliExe, "convert", "--from", "quat", "--to",
                                          "matrix",   "-i",      in,       "-o",   out};
            if (onCpu) a.insert(a.end(), {"--device", "cpu"});
            else if (!opt.device.empty()) a.insert(a.end(), {"--device", opt.device});
            return a;
        };
        const auto env = envFor(dir / "cache0");  // warm by now
        runProcess(fileArgv("npy", false), env);  // warm-up: page cache
        std::map<std::string, std::vector<double>> t;
        for (int r = 0; r < 3; ++r)
            for (const char* ext : {"npy", "csv"})
                for (bool onCpu : {false, true})
                    t[std::string(ext) + (onCpu ? "1" : "0")].push_back(runProcess(fileArgv(ext, onCpu), env));
        for (const char* ext : {"npy", "csv"})
            for (bool onCpu : {false, true})
                R.fixed(std::string("convert_file_") + ext, double(kRows),
                        median(t[std::string(ext) + (onCpu ? "1" : "0")]), std::nullopt, onCpu ? "cpu_ref" : "gpu",
                        true);
    }
    std::error_code ec;
    fs::remove_all(dir, ec);
}

}  // namespace quatvk::bench
