#include "support.hpp"
#include <cstring>

#include <catch2/catch.hpp>

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>

#include "quatvk/compare.hpp"
#include "quatvk/errors.hpp"

extern "C" char** environ;

namespace quatvk_test {
namespace {

std::atomic<std::uint64_t> gMessages{0};

quatvk::ContextOptions withValidation(quatvk::ContextOptions o) {
    o.validation = true;
    o.onMessage = [](const char* severity, const char* message) {
        gMessages++;
        std::fprintf(stderr, "VALIDATION %s: %s\n", severity, message);
    };
    return o;
}

std::unique_ptr<quatvk::Context>& shared() {
    static std::unique_ptr<quatvk::Context> ctx;
    return ctx;
}

}  // namespace

quatvk::Context makeContext(quatvk::ContextOptions options) {
    // CI sets QUATVK_REQUIRE_DEVICE=1: there a missing device fails the test instead of skipping it.
    const char* require = std::getenv("QUATVK_REQUIRE_DEVICE");
    if (require && *require && std::string(require) != "0") return quatvk::Context(withValidation(std::move(options)));
    try {
        return quatvk::Context(withValidation(std::move(options)));
    } catch (const quatvk::NoDeviceError& e) {
        std::fprintf(stderr, "SKIPPED: no Vulkan device: %s\n", e.what());
        std::exit(77);
    } catch (const quatvk::NoLoaderError& e) {
        std::fprintf(stderr, "SKIPPED: no Vulkan loader: %s\n", e.what());
        std::exit(77);
    }
}

quatvk::Context& gpu() {
    auto& ctx = shared();
    if (!ctx) ctx = std::make_unique<quatvk::Context>(makeContext({}));
    return *ctx;
}

int finish(int rc) {
    shared().reset();  // destroying the device and instance can report messages too
    if (gMessages > 0) {
        std::fprintf(stderr, "FAILED: %llu Vulkan validation message(s), see above\n",
                     (unsigned long long)gMessages.load());
        return rc ? rc : 1;
    }
    return rc;
}

std::string tempDir(const std::string& tag) {
    static int counter = 0;
    auto dir = std::filesystem::temp_directory_path() /
               ("quatvk_" + tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    return dir.string();
}

std::string writeFile(const std::string& dir, const std::string& name, const std::string& text) {
    std::string path = dir + "/" + name;
    std::ofstream(path, std::ios::binary) << text;
    return path;
}

std::string readFile(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

namespace {
CliResult runIn(const std::string& env, const std::string& args, const std::string& stdinText, const std::string& dir);
}

std::vector<double> numbers(const std::string& csv) {
    std::string s = csv;
    for (char& c : s)
        if (c == ',') c = ' ';
    std::istringstream is(s);
    std::vector<double> v;
    double x;
    while (is >> x) v.push_back(x);
    return v;
}

void checkRejected(const std::string& args, const std::string& message, const std::string& dir) {
    auto r = runCli(args, "", dir);
    INFO(args << "\nstderr: " << r.err);
    CHECK(r.rc == 2);
    CHECK_THAT(r.err, Catch::Contains(message));
    CHECK_FALSE(std::filesystem::exists(dir + "/out.csv"));
}

CliResult runCli(const std::string& args, const std::string& stdinText, const std::string& dir) {
    return runIn("", args, stdinText, dir);
}

CliResult runCliEnv(const std::string& env, const std::string& args, const std::string& stdinText) {
    return runIn(env, args, stdinText, "");
}

namespace {
CliResult runIn(const std::string& env, const std::string& args, const std::string& stdinText, const std::string& dir) {
    std::string work = dir.empty() ? tempDir("cli") : dir;
    std::string in = writeFile(work, ".stdin", stdinText);
    std::string cmd = "cd '" + work + "' && " + env + " '" QUATVK_CLI_PATH "' " + args + " <'" + in + "' >'" + work +
                      "/.stdout' 2>'" + work + "/.stderr'";
    int status = std::system(cmd.c_str());
    CliResult r;
    r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = readFile(work + "/.stdout");
    r.err = readFile(work + "/.stderr");
    // The tool runs with QUATVK_VALIDATION=1 under ctest: its validation messages fail the run too.
    if (r.err.find("quatvk: validation ") != std::string::npos) {
        gMessages++;
        std::fprintf(stderr, "VALIDATION message from quatvk %s:\n%s\n", args.c_str(), r.err.c_str());
    }
    return r;
}
}  // namespace

std::vector<quatvk::Quatd> randomQuatsd(std::size_t n, unsigned seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0.0, 1.0);
    std::vector<quatvk::Quatd> out(n);
    for (auto& q : out) {
        double x = g(rng), y = g(rng), z = g(rng), w = g(rng);
        double s = 1.0 / std::sqrt(x * x + y * y + z * z + w * w);
        q = {x * s, y * s, z * s, w * s};
    }
    return out;
}

std::vector<quatvk::Quat> randomQuats(std::size_t n, unsigned seed) {
    auto d = randomQuatsd(n, seed);
    std::vector<quatvk::Quat> out(n);
    for (std::size_t i = 0; i < n; ++i) out[i] = {float(d[i].x), float(d[i].y), float(d[i].z), float(d[i].w)};
    return out;
}

quatvk::Quatd axisAngle(double x, double y, double z, double angle) {
    double s = std::sin(angle / 2) / std::sqrt(x * x + y * y + z * z);
    return {x * s, y * s, z * s, std::cos(angle / 2)};
}

std::vector<NamedOptions> contextMatrix() {
    std::vector<NamedOptions> m;
    quatvk::ContextOptions small;
    small.maxBindingBytes = 4096;
    small.maxBatchBytes = 65536;
    m.push_back({"small", small});
    quatvk::ContextOptions staged;
    staged.forceStaging = true;
    m.push_back({"staged", staged});
    quatvk::ContextOptions noImport;
    noImport.noHostImport = true;
    m.push_back({"no import", noImport});
    return m;
}

quatvk::ContextOptions contextOptions(const std::string& name) {
    for (const NamedOptions& n : contextMatrix())
        if (name == n.name) return n.options;
    throw std::invalid_argument("no test context named '" + name + "'");
}

double maxAbsDiff(const quatvk::Quatd& a, const quatvk::Quatd& b) {
    return std::max({std::fabs(a.x - b.x), std::fabs(a.y - b.y), std::fabs(a.z - b.z), std::fabs(a.w - b.w)});
}
double maxAbsDiff(const quatvk::Vec3d& a, const quatvk::Vec3d& b) {
    return std::max({std::fabs(a.x - b.x), std::fabs(a.y - b.y), std::fabs(a.z - b.z)});
}
double maxAbsDiff(const quatvk::Mat3d& a, const quatvk::Mat3d& b) {
    double d = 0;
    for (int i = 0; i < 9; ++i) d = std::max(d, std::fabs(a.m[i] - b.m[i]));
    return d;
}

double rotationDistance(const quatvk::Quatd& a, const quatvk::Quatd& b) {
    double na = std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z + a.w * a.w);
    double nb = std::sqrt(b.x * b.x + b.y * b.y + b.z * b.z + b.w * b.w);
    return quatvk::compare::rotationAngle({a.x / na, a.y / na, a.z / na, a.w / na},
                                          {b.x / nb, b.y / nb, b.z / nb, b.w / nb});
}

bool sameBits(const quatvk::AlignResult& x, const quatvk::AlignResult& y) {
    auto eq = [](double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; };
    bool same = eq(x.q.x, y.q.x) && eq(x.q.y, y.q.y) && eq(x.q.z, y.q.z) && eq(x.q.w, y.q.w) && eq(x.scale, y.scale) &&
                eq(x.rmsd, y.rmsd) && eq(x.weight, y.weight) && x.flags == y.flags &&
                eq(x.translation.x, y.translation.x) && eq(x.translation.y, y.translation.y) &&
                eq(x.translation.z, y.translation.z);
    for (int k = 0; k < 4; ++k) same = same && eq(x.eigenvalues[k], y.eigenvalues[k]);
    for (int k = 0; k < 9; ++k) same = same && eq(x.matrix.m[k], y.matrix.m[k]);
    return same;
}

bool sameBits(const quatvk::MeanResult& a, const quatvk::MeanResult& b) {
    return std::memcmp(&a.q, &b.q, sizeof a.q) == 0 &&
           std::memcmp(a.eigenvalues, b.eigenvalues, sizeof a.eigenvalues) == 0 &&
           std::memcmp(&a.weight, &b.weight, sizeof a.weight) == 0 && a.flags == b.flags;
}

int spawnCli(const std::string& dir, const std::vector<std::string>& args, const std::vector<std::string>& env,
             bool ignoreHup) {
    std::vector<std::string> vars;
    auto hook = [](const std::string& s) {
        return s.rfind("QUATVK_NO_TMPFILE=", 0) == 0 || s.rfind("QUATVK_NPY_MMAP=", 0) == 0 ||
               s.rfind("QUATVK_TEST_", 0) == 0;
    };
    for (char** e = environ; *e; ++e) {
        const std::string s = *e;
        bool replaced = hook(s);
        for (const std::string& x : env) replaced = replaced || s.rfind(x.substr(0, x.find('=') + 1), 0) == 0;
        if (!replaced) vars.push_back(s);
    }
    vars.insert(vars.end(), env.begin(), env.end());
    std::vector<char*> envp, argv{const_cast<char*>(QUATVK_CLI_PATH)};
    for (auto& e : vars) envp.push_back(e.data());
    envp.push_back(nullptr);
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    const std::string out = dir + "/.out", err = dir + "/.err";
    sigset_t none;
    sigemptyset(&none);
    struct rlimit noCore {
        0, 0
    };
    const pid_t pid = ::fork();
    if (pid < 0) throw std::runtime_error("spawnCli: fork failed");
    if (pid == 0) {
        if (::chdir(dir.c_str()) != 0) ::_exit(120);
        const int i = ::open("/dev/null", O_RDONLY);
        const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        ::dup2(i, 0);
        ::dup2(o, 1);
        ::dup2(e, 2);
        // The test runner may have blocked or ignored signals; the tool starts with defaults.
        ::sigprocmask(SIG_SETMASK, &none, nullptr);
        for (int s : {SIGINT, SIGTERM, SIGHUP, SIGBUS}) ::signal(s, SIG_DFL);
        if (ignoreHup) ::signal(SIGHUP, SIG_IGN);
        ::setrlimit(RLIMIT_CORE, &noCore);
        ::execve(QUATVK_CLI_PATH, argv.data(), envp.data());
        ::_exit(127);
    }
    return pid;
}

std::vector<std::string> dirEntries(const std::string& dir) {
    std::vector<std::string> out;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
        const std::string n = e.path().filename().string();
        if (n != ".out" && n != ".err") out.push_back(n);
    }
    std::sort(out.begin(), out.end());
    return out;
}

}  // namespace quatvk_test
