// The quatvk command: shared plumbing of the subcommands (device choice, --check, exit codes,
// typed views of input tables). Each subcommand lives in its own cmd_*.cpp.
#pragma once

#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "args.hpp"
#include "io/output.hpp"
#include "io/table.hpp"
#include "quatvk/context.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/types.hpp"

namespace quatvk::cli {

/// Exit codes of the tool. 3 covers every failure of the environment rather than of the input:
/// the Vulkan device, memory, and output that cannot be written (full disk, closed stdout).
/// A run ended by SIGINT, SIGTERM or SIGHUP exits 128 + the signal number (130, 143, 129).
enum Exit : int { kOk = 0, kCheckFailed = 1, kBadInput = 2, kDeviceError = 3, kSystemError = 3 };

/// A --check (or validate) comparison out of tolerance: exit code 1.
class CheckFailure : public quatvk::Error {
public:
    using quatvk::Error::Error;
};

/// Options every data subcommand takes: --device, --check, --help.
std::vector<OptionSpec> withCommon(std::vector<OptionSpec> specs);

/// The compute backend chosen by --device: the GPU context, or the CPU reference for "cpu".
class Backend {
public:
    explicit Backend(const Args& args);
    bool cpu() const { return cpu_; }
    bool check() const { return check_; }
    Context& ctx();  ///< opens the device on first use
    /// Where the calls ran, for --check output: "CPU reference", "device", "host (auto policy)",
    /// or "device N calls, host M calls (auto policy)".
    std::string ranOn() const;

private:
    bool cpu_ = false, check_ = false;
    std::string device_;
    std::unique_ptr<Context> ctx_;
};

/// Collects the worst --check error of one output and throws CheckFailure when out of tolerance.
class Checker {
public:
    Checker(std::string what, double tolerance) : what_(std::move(what)), tol_(tolerance) {}
    void add(double err, std::size_t row, const std::string& source);
    /// Prints "check: WHAT max error E (tolerance T): ok" to stderr (with "; ran on: RAN" where
    /// given), or throws CheckFailure.
    void finish(const std::string& ranOn = "") const;

private:
    std::string what_;
    double tol_;
    double worst_ = 0;
    std::string where_;
    std::size_t bad_ = 0;
};

/// |q|^2 in double (no overflow or underflow for any float32 q), and whether it is a norm a
/// rotation can have: not zero, not NaN, not infinite. The one test of every quaternion input of
/// the CLI (the library scales q itself, so any nonzero finite size works; as the Python module).
inline double normSquared(const Quat& q) {
    return double(q.x) * q.x + double(q.y) * q.y + double(q.z) * q.z + double(q.w) * q.w;
}
inline bool finiteNorm(double n2) { return n2 <= std::numeric_limits<double>::max(); }  // false for NaN and inf
inline bool rotationNorm(double n2) { return n2 > 0.0 && finiteNorm(n2); }

/// Typed views of input tables; each checks what the numbers must satisfy and names the cell.
std::vector<Quat> toQuats(const Table& t, std::size_t firstCol = 0);
std::vector<Vec3> toVec3(const Table& t, std::size_t firstCol = 0);
std::vector<Mat3> toMatrices(const Table& t, bool checkRotations = true);
std::vector<float> column(const Table& t, std::size_t col);
/// The same checks and messages, with no copy where the table's values are float32 rows of the
/// type (Table::f32: a .npy chunk, in a mapped file or the read buffer): a view of them, valid
/// as long as Table::f32 is; otherwise the to*() copy, kept in `store`.
std::span<const Quat> quatsView(const Table& t, std::vector<Quat>& store);
std::span<const Vec3> vec3View(const Table& t, std::vector<Vec3>& store);
std::span<const Mat3> matricesView(const Table& t, std::vector<Mat3>& store, bool checkRotations = true);

/// The integer id in column 0 of row r (what: "group id", "track id"): an integer strictly
/// between -2^53 and 2^53, where a double holds every integer (9007199254740993 reads as ...992:
/// two groups or tracks would merge); anything else is an InputError naming the cell.
long long integerId(const Table& t, std::size_t r, const char* what);

/// A result that cannot be right is never written with exit 0: throws InputError (exit 2) naming
/// the first row of `values` (rows of `cols` floats; row i follows row i of `lead`) that holds a
/// NaN or an infinity, with its numbers and `why` (what in the input overflows float32).
void requireFinite(std::span<const float> values, std::size_t cols, const Table& lead, const std::string& what,
                   const std::string& why);

/// The same for rows whose values are all zero or subnormal (below float32's normal range,
/// 1.2e-38): a result of non-zero inputs that underflowed, left without (all) its digits.
void requireNormalRows(std::span<const float> values, std::size_t cols, const Table& lead, const std::string& what,
                       const std::string& why);

/// Prints help and returns true when --help was given.
bool handleHelp(const std::vector<std::string>& argv, const std::string& usage, const std::vector<OptionSpec>& specs,
                const std::string& description);

int cmdDemo(const std::vector<std::string>& argv);
int cmdDevices(const std::vector<std::string>& argv);
int cmdValidate(const std::vector<std::string>& argv);
int cmdConvert(const std::vector<std::string>& argv);
int cmdCompose(const std::vector<std::string>& argv);
int cmdRotate(const std::vector<std::string>& argv);
int cmdSlerp(const std::vector<std::string>& argv);
int cmdSample(const std::vector<std::string>& argv);
int cmdAlign(const std::vector<std::string>&argv), cmdMean(const std::vector<std::string>&argv);
int cmdAlignRansac(const std::vector<std::string>& argv);  ///< quatvk align --ransac
int cmdBench(const std::vector<std::string>& argv);
int cmdSkin(const std::vector<std::string>& argv);

/// Runs the tool: maps exceptions to messages and exit codes.
int run(int argc, char** argv);

}  // namespace quatvk::cli
