#include "commands.hpp"
#include "io/format_g9.hpp"
#include "quatvk/version.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <limits>
#include <new>
#include <span>

namespace quatvk::cli {

std::vector<OptionSpec> withCommon(std::vector<OptionSpec> specs) {
    specs.push_back(
        {"device", 0, true,
         "Vulkan device: index, name substring, 'cpu' for the double CPU reference, or\n'auto' (the best device; "
         "element-wise calls below the crossover run on the host)\n(default: $QUATVK_DEVICE, else the best device)",
         "NAME|INDEX|cpu|auto"});
    specs.push_back({"check", 0, false,
                     "also run the CPU reference and exit 1 (writing nothing) if any element is\nout of tolerance",
                     ""});
    specs.push_back({"sync", 0, false,
                     "fsync each output file and its directory before quatvk exits (survives a power\nloss; slower; "
                     "default: $QUATVK_SYNC)",
                     ""});
    specs.push_back({"help", 'h', false, "show this help", ""});
    return specs;
}

Backend::Backend(const Args& args) {
    device_ = args.value("device", "");
    if (device_.empty())
        if (const char* env = std::getenv("QUATVK_DEVICE")) device_ = env;  // --device wins over the environment
    cpu_ = device_ == "cpu";
    check_ = args.flag("check");
    if (args.flag("sync")) setSyncOutputs(true);
}

Context& Backend::ctx() {
    if (!ctx_) {
        ContextOptions o;
        o.device = device_;
        ctx_ = std::make_unique<Context>(o);
    }
    return *ctx_;
}

void Checker::add(double err, std::size_t row, const std::string& source) {
    if (std::isnan(err) || err > tol_) ++bad_;
    if (std::isnan(worst_)) return;  // a NaN is already the worst
    if (std::isnan(err) || err > worst_ || where_.empty()) {
        worst_ = err;
        where_ = source + " row " + std::to_string(row + 1);
    }
}

std::string Backend::ranOn() const {
    if (cpu_) return "CPU reference";
    if (!ctx_) return "nothing";
    const auto c = ctx_->pathCounts();
    const bool autoPolicy = ctx_->policy() == DevicePolicy::automatic;
    if (!c.host) return "device " + ctx_->device().name + (autoPolicy ? " (auto policy)" : "");
    if (!c.device) return "host (auto policy)";
    return "device " + ctx_->device().name + " " + std::to_string(c.device) + " calls, host " + std::to_string(c.host) +
           " calls (auto policy)";
}

void Checker::finish(const std::string& ranOn) const {
    char buf[256];
    std::snprintf(buf, sizeof buf, "check: %s max error %.3g (tolerance %.3g)", what_.c_str(), worst_, tol_);
    const std::string ran = ranOn.empty() ? "" : "; ran on: " + ranOn;
    if (bad_)
        throw CheckFailure(std::string(buf) + ": " + std::to_string(bad_) + " element(s) out of tolerance, worst at " +
                           where_ + ran + "; no output written");
    std::fprintf(stderr, "%s: ok%s\n", buf, ran.c_str());
}

namespace {

void requireCols(const Table& t, std::size_t need) {
    if (t.cols < need)
        throw InputError(t.source + ": expected at least " + std::to_string(need) + " columns, got " +
                         std::to_string(t.cols));
}

}  // namespace

namespace {

/// Whether some quaternion has a zero or non-finite norm (toQuats' test, as one vectorisable pass
/// with no message; the row is then found by toQuats' checked loop).
bool anyBadNorm(std::span<const Quat> q) {
    bool bad = false;
    for (const Quat& e : q) bad |= !rotationNorm(normSquared(e));
    return bad;
}

}  // namespace

std::vector<Quat> toQuats(const Table& t, std::size_t c0) {
    requireCols(t, c0 + 4);
    std::vector<Quat> q(t.rows);
    if (!t.f32.empty() && t.cols == 4 && c0 == 0) {
        // float32 in: one copy, and the norm test as a vectorised pass before any message.
        std::memcpy(q.data(), t.f32.data(), t.rows * sizeof(Quat));
        if (!anyBadNorm(q)) return q;
    }
    for (std::size_t r = 0; r < t.rows; ++r) {
        q[r] = {float(t.at(r, c0)), float(t.at(r, c0 + 1)), float(t.at(r, c0 + 2)), float(t.at(r, c0 + 3))};
        if (!rotationNorm(normSquared(q[r])))
            throw InputError(t.where(r) + ": quaternion (x,y,z,w) has zero or non-finite norm; it is not a rotation");
    }
    return q;
}

std::vector<Vec3> toVec3(const Table& t, std::size_t c0) {
    requireCols(t, c0 + 3);
    std::vector<Vec3> v(t.rows);
    if (!t.f32.empty() && t.cols == 3 && c0 == 0) {
        std::memcpy(v.data(), t.f32.data(), t.rows * sizeof(Vec3));
        return v;
    }
    for (std::size_t r = 0; r < t.rows; ++r)
        v[r] = {float(t.at(r, c0)), float(t.at(r, c0 + 1)), float(t.at(r, c0 + 2))};
    return v;
}

namespace {

/// Throws InputError naming row r when the 9 numbers a (row-major) are not a rotation.
void checkRotation(const Table& t, std::size_t r, const double* a) {
    // R^T R = I and det R = +1 within a tolerance that admits noisy data.
    double worst = 0;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            double d = 0;
            for (int k = 0; k < 3; ++k) d += a[3 * k + i] * a[3 * k + j];
            worst = std::max(worst, std::fabs(d - (i == j ? 1.0 : 0.0)));
        }
    double det =
        a[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (a[3] * a[8] - a[5] * a[6]) + a[2] * (a[3] * a[7] - a[4] * a[6]);
    auto g = [](double v) {
        char b[32];
        std::snprintf(b, sizeof b, "%.6g", v);
        return std::string(b);
    };
    if (std::fabs(det) < 1e-12)
        throw InputError(t.where(r) + ": matrix is singular (determinant " + g(det) +
                         "); a rotation has determinant +1");
    if (det < 0)
        throw InputError(t.where(r) + ": matrix has determinant " + g(det) +
                         "; a rotation has +1 (a reflection is not a rotation)");
    if (!(worst <= 0.05))
        throw InputError(t.where(r) + ": matrix is not a rotation (|R^T R - I| = " + g(worst) +
                         " > 0.05); rows are 9 numbers, row-major");
}

/// Table::f32 as n-float rows of T, in place, where the floats are there and aligned for T.
template <class T> std::span<const T> f32Rows(const Table& t, std::size_t cols) {
    static_assert(sizeof(T) % sizeof(float) == 0 && alignof(T) == alignof(float));
    if (t.f32.empty() || t.cols != cols || t.f32.size() != t.rows * cols || sizeof(T) != cols * sizeof(float) ||
        reinterpret_cast<std::uintptr_t>(t.f32.data()) % alignof(T) != 0)
        return {};
    return {reinterpret_cast<const T*>(t.f32.data()), t.rows};
}

}  // namespace

std::vector<Mat3> toMatrices(const Table& t, bool checkRotations) {
    requireCols(t, 9);
    std::vector<Mat3> m(t.rows);
    for (std::size_t r = 0; r < t.rows; ++r) {
        double a[9];
        for (int k = 0; k < 9; ++k) {
            a[k] = t.at(r, std::size_t(k));
            m[r].m[k] = float(a[k]);
        }
        if (checkRotations) checkRotation(t, r, a);
    }
    return m;
}

std::span<const Quat> quatsView(const Table& t, std::vector<Quat>& store) {
    store.clear();
    const std::span<const Quat> v = f32Rows<Quat>(t, 4);
    if (!v.empty() && !anyBadNorm(v)) return v;  // toQuats' norm test on the floats in place
    store = toQuats(t);                          // the copy, and the message naming the bad row
    return store;
}

std::span<const Vec3> vec3View(const Table& t, std::vector<Vec3>& store) {
    store.clear();
    const std::span<const Vec3> v = f32Rows<Vec3>(t, 3);
    if (!v.empty()) return v;
    store = toVec3(t);
    return store;
}

long long integerId(const Table& t, std::size_t r, const char* what) {
    const double v = t.at(r, 0);
    char b[40];
    std::snprintf(b, sizeof b, "%.17g", v);
    if (!(v == std::floor(v))) throw InputError(t.where(r, 0) + ": " + what + " " + b + " is not an integer");
    if (std::fabs(v) >= 9007199254740992.0)
        throw InputError(t.where(r, 0) + ": " + what + " " + b +
                         " is too large: ids must lie strictly between -2^53 and 2^53 (9007199254740992), where every "
                         "integer is exact; renumber them");
    return static_cast<long long>(v);
}

void requireFinite(std::span<const float> values, std::size_t cols, const Table& lead, const std::string& what,
                   const std::string& why) {
    std::uint32_t bad = 0;  // one pass over the exponent bits, then the first bad row named
    for (float v : values) bad |= std::uint32_t((std::bit_cast<std::uint32_t>(v) & 0x7f800000u) == 0x7f800000u);
    if (!bad) return;
    for (std::size_t i = 0; i < values.size(); ++i) {
        if (std::isfinite(values[i])) continue;
        const std::size_t row = i / cols;
        std::string nums;
        for (std::size_t k = 0; k < cols; ++k) {
            char buf[32];
            nums += (k ? ", " : "") + std::string(buf, formatG9(buf, values[row * cols + k]));
        }
        throw InputError(lead.where(row) + ": the " + what + " is not finite (" + nums + "): " + why);
    }
}

void requireNormalRows(std::span<const float> values, std::size_t cols, const Table& lead, const std::string& what,
                       const std::string& why) {
    for (std::size_t row = 0; row * cols < values.size(); ++row) {
        std::uint32_t exps = 0;  // a row is refused when every value's exponent bits are zero
        for (std::size_t k = 0; k < cols; ++k)
            exps |= std::bit_cast<std::uint32_t>(values[row * cols + k]) & 0x7f800000u;
        if (exps) continue;
        std::string nums;
        for (std::size_t k = 0; k < cols; ++k) {
            char buf[32];
            nums += (k ? ", " : "") + std::string(buf, formatG9(buf, values[row * cols + k]));
        }
        throw InputError(lead.where(row) + ": the " + what + " is below float32's normal range (" + nums + "): " + why);
    }
}

std::span<const Mat3> matricesView(const Table& t, std::vector<Mat3>& store, bool checkRotations) {
    store.clear();
    const std::span<const Mat3> v = f32Rows<Mat3>(t, 9);
    if (v.empty()) {
        store = toMatrices(t, checkRotations);
        return store;
    }
    if (!checkRotations) return v;
    for (std::size_t r = 0; r < v.size(); ++r) {
        double a[9];
        for (int k = 0; k < 9; ++k) a[k] = double(v[r].m[k]);  // toMatrices' values: float(a[k]) is m[k]
        checkRotation(t, r, a);
    }
    return v;
}

std::vector<float> column(const Table& t, std::size_t col) {
    requireCols(t, col + 1);
    std::vector<float> v(t.rows);
    for (std::size_t r = 0; r < t.rows; ++r) v[r] = float(t.at(r, col));
    return v;
}

bool handleHelp(const std::vector<std::string>& argv, const std::string& usage, const std::vector<OptionSpec>& specs,
                const std::string& description) {
    for (const auto& a : argv)
        if (a == "--help" || a == "-h") {
            std::cout << helpText(usage, specs) << (description.empty() ? "" : "\n" + description + "\n");
            return true;
        }
    return false;
}

namespace {

struct Command {
    const char* name;
    int (*fn)(const std::vector<std::string>&);
    const char* summary;
};

const Command kCommands[] = {
    {"demo", cmdDemo, "a motion-capture session (or a BVH take) processed on the GPU, checked, with a report"},
    {"devices", cmdDevices, "list Vulkan devices, their limits, and the one quatvk would choose"},
    {"validate", cmdValidate, "run every GPU operation against the CPU reference; exit 1 if out of tolerance"},
    {"convert", cmdConvert,
     "convert between quaternions, matrices, rotation vectors, axis-angle, Euler angles, MRPs (or poses, 4x4 "
     "matrices, exp coordinates, dual quaternions)"},
    {"compose", cmdCompose, "quaternion products a*b (b applied first)"},
    {"rotate", cmdRotate, "rotate points by quaternions (p' = q p q*) or poses (p' = R p + t)"},
    {"slerp", cmdSlerp, "spherical linear interpolation of pairs, or keyframe tracks sampled at query times"},
    {"sample", cmdSample, "keyframe tracks sampled at query times: slerp, nlerp, step, glTF cubicspline"},
    {"align", cmdAlign, "rotation, translation (and scale) from point correspondences (Horn); groups"},
    {"mean", cmdMean, "mean rotation of quaternions (Markley), per group"},
    {"skin", cmdSkin, "linear-blend or dual-quaternion skinning of vertices by bone transforms"},
    {"bench", cmdBench, "time every operation against CPU baselines in one run; JSON, SVG (docs/performance.md)"},
};

void usage(std::FILE* f) {
    std::fprintf(f,
                 "usage: quatvk <command> [options]   (quatvk <command> --help for its options;\n"
                 "       quatvk --version prints the version)\n\ncommands:\n");
    for (const auto& c : kCommands) std::fprintf(f, "  %-10s %s\n", c.name, c.summary);
    std::fprintf(
        f,
        "\nexit codes: 0 ok, 1 check or validation failure, 2 usage error or bad input, 3 Vulkan/device or\n"
        "system error (out of memory, output not writable); 128+N killed by signal N (130 SIGINT)\n"
        "files: .csv (comma or white space separated, # comments, optional header) or .npy (float32/64,\n"
        "2-D); '-' or no option = stdin/stdout as CSV. Quaternions are x,y,z,w; matrices 9 numbers row-major.\n");
}

}  // namespace

namespace {

/// The message of an exception without the library's own "quatvk: " prefix (the tool adds
/// "quatvk COMMAND: ").
std::string message(const std::exception& e) {
    std::string m = e.what();
    if (m.rfind("quatvk: ", 0) == 0) m.erase(0, 8);
    return m;
}

int dispatch(const Command& c, const std::vector<std::string>& rest) {
    try {
        return c.fn(rest);
    } catch (const CheckFailure& e) {
        std::fprintf(stderr, "quatvk %s: %s\n", c.name, message(e).c_str());
        return kCheckFailed;
    } catch (const UsageError& e) {
        std::fprintf(stderr, "quatvk %s: %s (see quatvk %s --help)\n", c.name, message(e).c_str(), c.name);
        return kBadInput;
    } catch (const InvalidArgument& e) {
        std::fprintf(stderr, "quatvk %s: %s\n", c.name, message(e).c_str());
        return kBadInput;
    } catch (const InputError& e) {
        std::fprintf(stderr, "quatvk %s: %s\n", c.name, message(e).c_str());
        return kBadInput;
    } catch (const VulkanError& e) {
        std::fprintf(stderr, "quatvk %s: %s\n", c.name, message(e).c_str());
        return kDeviceError;
    } catch (const SystemError& e) {
        std::fprintf(stderr, "quatvk %s: %s\n", c.name, message(e).c_str());
        return kSystemError;
    } catch (const std::bad_alloc&) {
        std::fprintf(stderr, "quatvk %s: out of memory (the input is too large for this machine's memory)\n", c.name);
        return kSystemError;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "quatvk %s: %s\n", c.name, message(e).c_str());
        return kBadInput;
    }
}

/// Text written to stdout (reports, help, JSON) must have arrived: a full disk or a closed
/// stdout is exit 3, never 0.
int finishStdout(const char* name, int rc) {
    std::string err;
    if (flushStdout(err)) return rc;
    std::fprintf(stderr, "quatvk%s%s: cannot write <stdout>: %s\n", *name ? " " : "", name, err.c_str());
    return kSystemError;
}

}  // namespace

int run(int argc, char** argv) {
    initProcess();
    if (argc < 2) {
        usage(stderr);
        return kBadInput;
    }
    std::string name = argv[1];
    if (name == "--help" || name == "-h" || name == "help") {
        usage(stdout);
        return finishStdout("", kOk);
    }
    if (name == "--version" || name == "version") {
        std::printf("quatvk %s\n", kVersion);
        return finishStdout("", kOk);
    }
    std::vector<std::string> rest(argv + 2, argv + argc);
    for (const auto& c : kCommands) {
        if (name != c.name) continue;
        return finishStdout(c.name, dispatch(c, rest));
    }
    std::fprintf(stderr, "quatvk: unknown command '%s'\n\n", name.c_str());
    usage(stderr);
    return kBadInput;
}

}  // namespace quatvk::cli
