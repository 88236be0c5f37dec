// Shared helpers for the tests.
#pragma once

#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "quatvk/align.hpp"
#include "quatvk/context.hpp"
#include "quatvk/types.hpp"

namespace quatvk_test {

/// The shared GPU context of this test process: validation layer on, every message counted.
/// Without a usable device the test process exits with 77 (CTest: skipped, never passed).
quatvk::Context& gpu();

/// A fresh context with extra options (validation on), for chunking and staging tests.
quatvk::Context makeContext(quatvk::ContextOptions options);

/// The named test contexts: "small" (4 KiB bindings: 256 quaternions or about 340 points per
/// dispatch; 64 KiB per submit), "staged" (device buffers plus staging copies), "no import"
/// (inputs copied, never read in place). Pass one to makeContext.
struct NamedOptions {
    const char* name;
    quatvk::ContextOptions options;
};
std::vector<NamedOptions> contextMatrix();
/// The options of the context named `name` in contextMatrix().
quatvk::ContextOptions contextOptions(const std::string& name);

// ---- prelude: small helpers every test file may use ---------------------------------------------

inline constexpr double kPi = std::numbers::pi;
/// Max absolute component difference.
double maxAbsDiff(const quatvk::Quatd& a, const quatvk::Quatd& b);
double maxAbsDiff(const quatvk::Vec3d& a, const quatvk::Vec3d& b);
double maxAbsDiff(const quatvk::Mat3d& a, const quatvk::Mat3d& b);

/// Called by main() after the session: fails the run if any context saw a validation message.
int finish(int rc);

/// Uniformly distributed random unit quaternions (float), deterministic for a seed.
std::vector<quatvk::Quat> randomQuats(std::size_t n, unsigned seed);
std::vector<quatvk::Quatd> randomQuatsd(std::size_t n, unsigned seed);

/// Angle in radians of the rotation a^-1 b (0 if a and b are the same rotation, sign-invariant).
double rotationDistance(const quatvk::Quatd& a, const quatvk::Quatd& b);

/// Result of running the quatvk tool.
struct CliResult {
    int rc = -1;
    std::string out, err;
};
/// Runs `quatvk ARGS` (a shell-quoted argument string) in `dir`, stdin from `stdinText`.
CliResult runCli(const std::string& args, const std::string& stdinText = "", const std::string& dir = "");
/// runCli with extra environment assignments ("A=1 B=2") for the tool.
CliResult runCliEnv(const std::string& env, const std::string& args, const std::string& stdinText = "");
/// Runs `quatvk ARGS` in `dir` and checks the bad-input contract: exit code 2, `message` in stderr,
/// and no dir/out.csv written.
void checkRejected(const std::string& args, const std::string& message, const std::string& dir);
/// Starts quatvk with `args` in `dir` (fork + execve; everything is prepared before the fork, so
/// the child of a threaded test process only makes system calls): stdin /dev/null, stdout and
/// stderr to dir/.out and dir/.err, default dispositions for SIGINT, SIGTERM, SIGHUP and SIGBUS
/// (SIGHUP ignored with `ignoreHup`, as nohup starts a program), no core files, an empty signal
/// mask. The environment is this process's without the CLI's test hooks (QUATVK_NO_TMPFILE,
/// QUATVK_NPY_MMAP, QUATVK_TEST_*), plus `env` ("NAME=VALUE", replacing NAME). Returns the pid.
int spawnCli(const std::string& dir, const std::vector<std::string>& args, const std::vector<std::string>& env = {},
             bool ignoreHup = false);
/// The names in `dir`, sorted, without spawnCli's .out and .err.
std::vector<std::string> dirEntries(const std::string& dir);
/// A fresh empty directory under the system temp dir, for CLI tests.
std::string tempDir(const std::string& tag);
/// Writes `text` to dir/name and returns the path.
std::string writeFile(const std::string& dir, const std::string& name, const std::string& text);
std::string readFile(const std::string& path);
/// The numbers of a CSV text (commas or white space), in order.
std::vector<double> numbers(const std::string& csv);

/// The unit quaternion of the rotation by `angle` about (x, y, z) (normalised).
quatvk::Quatd axisAngle(double x, double y, double z, double angle);
inline quatvk::Quat toF(const quatvk::Quatd& q) { return {float(q.x), float(q.y), float(q.z), float(q.w)}; }

template <class T> quatvk::Quatd toD(const quatvk::QuatT<T>& q) {
    return {double(q.x), double(q.y), double(q.z), double(q.w)};
}

/// Every double and the flags of two results bitwise equal (determinism, import on/off, slicing).
bool sameBits(const quatvk::AlignResult& x, const quatvk::AlignResult& y);
bool sameBits(const quatvk::MeanResult& x, const quatvk::MeanResult& y);

}  // namespace quatvk_test
