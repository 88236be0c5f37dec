// quatvk devices / validate (quatvk demo lives in cmd_demo.cpp).
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <span>

#include "commands.hpp"
#include "quatvk/validate.hpp"

namespace quatvk::cli {
namespace {

std::string jsonEscape(const std::string& s) {
    std::string o;
    for (char c : s) {
        if (c == '"' || c == '\\') o += '\\', o += c;
        else if (c == '\n') o += "\\n";
        else if (static_cast<unsigned char>(c) < 0x20) {
            char b[8];
            std::snprintf(b, sizeof b, "\\u%04x", c);
            o += b;
        } else o += c;
    }
    return o;
}

}  // namespace

int cmdDevices(const std::vector<std::string>& argv) {
    std::vector<OptionSpec> specs = {{"json", 0, false, "print JSON", ""}, {"help", 'h', false, "show this help", ""}};
    if (handleHelp(argv, "quatvk devices [--json]", specs,
                   "Every Vulkan device, its type and the limits that matter, why any is unusable,\n"
                   "and the one quatvk chooses (QUATVK_DEVICE = index or name substring overrides)."))
        return kOk;
    Args args(argv, specs);
    const bool json = args.flag("json");
    std::vector<DeviceInfo> devs;
    std::string chosen;
    std::string chooseError;
    const char* env = std::getenv("QUATVK_DEVICE");
    const bool envCpu = env && std::string(env) == "cpu";
    auto strip = [](const std::string& m) { return m.rfind("quatvk: ", 0) == 0 ? m.substr(8) : m; };
    try {
        devs = Context::enumerate();
    } catch (const VulkanError& e) {
        if (!json) throw;
        chooseError = strip(e.what());  // no loader or no driver: the JSON still comes out
    }
    if (chooseError.empty()) {
        if (envCpu) {
            chosen = "cpu";  // QUATVK_DEVICE=cpu: the data commands use the CPU reference
        } else {
            try {
                Context ctx;
                chosen = ctx.device().name;
            } catch (const VulkanError& e) {
                chooseError = strip(e.what());
            }
        }
    }
    if (json) {
        std::printf("{\"devices\": [");
        for (std::size_t i = 0; i < devs.size(); ++i) {
            const auto& d = devs[i];
            std::printf(
                "%s\n  {\"index\": %u, \"name\": \"%s\", \"type\": \"%s\", \"api\": \"%s\", \"suitable\": %s, "
                "\"rejected\": \"%s\", \"maxStorageBufferRange\": %llu, \"maxComputeWorkGroupCount\": %u, "
                "\"maxComputeWorkGroupInvocations\": %u, \"subgroupSize\": %u, \"deviceLocalBytes\": %llu, "
                "\"unifiedMemory\": %s, \"computeQueueFamily\": %u, \"transferQueueFamily\": %d, \"chosen\": %s}",
                i ? "," : "", d.index, jsonEscape(d.name).c_str(), d.type.c_str(), d.driver.c_str(),
                d.suitable ? "true" : "false", jsonEscape(d.rejected).c_str(),
                (unsigned long long)d.maxStorageBufferRange, d.maxComputeWorkGroupCount,
                d.maxComputeWorkGroupInvocations, d.subgroupSize, (unsigned long long)d.deviceLocalBytes,
                d.hostVisibleDeviceMemory ? "true" : "false", d.computeQueueFamily, int(d.transferQueueFamily),
                d.name == chosen ? "true" : "false");
        }
        std::printf("\n], \"chosen\": \"%s\", \"error\": \"%s\"}\n", jsonEscape(chosen).c_str(),
                    jsonEscape(chooseError).c_str());
    } else {
        if (devs.empty()) std::printf("no Vulkan devices\n");
        for (const auto& d : devs) {
            std::printf(
                "[%u] %s%s\n    type %s, %s, max binding %llu MiB, max groups %u, max invocations %u, subgroup %u, "
                "device memory %llu MiB%s\n",
                d.index, d.name.c_str(), d.name == chosen ? "   <- chosen" : "", d.type.c_str(), d.driver.c_str(),
                (unsigned long long)(d.maxStorageBufferRange >> 20), d.maxComputeWorkGroupCount,
                d.maxComputeWorkGroupInvocations, d.subgroupSize, (unsigned long long)(d.deviceLocalBytes >> 20),
                d.hostVisibleDeviceMemory ? " (unified: no staging copies)" : " (staging copies)");
            // Where the staging copies run (docs/design/architecture.md, "Data path").
            if (d.suitable && d.hostVisibleDeviceMemory)
                std::printf("    queues: compute family %u; no staging copies\n", d.computeQueueFamily);
            else if (d.suitable && d.transferQueueFamily >= 0)
                std::printf(
                    "    queues: compute family %u; staging copies on transfer family %d, overlapped with compute\n",
                    d.computeQueueFamily, int(d.transferQueueFamily));
            else if (d.suitable)
                std::printf(
                    "    queues: compute family %u; staging copies on the compute queue (no transfer-only family)\n",
                    d.computeQueueFamily);
            if (!d.suitable) std::printf("    rejected: %s\n", d.rejected.c_str());
        }
        if (envCpu) std::printf("QUATVK_DEVICE=cpu: the data commands use the double CPU reference\n");
        if (!chooseError.empty()) std::printf("%s\n", chooseError.c_str());
    }
    return chosen.empty() ? kDeviceError : kOk;
}

int cmdValidate(const std::vector<std::string>& argv) {
    std::vector<OptionSpec> specs = {
        {"n", 'n', true, "random items per operation (edge cases are added), default 4096", "N"},
        {"seed", 0, true, "random seed, default 1", "S"},
        {"json", 0, false, "print JSON", ""},
        {"device", 0, true, "Vulkan device: index or name substring", "NAME|INDEX"},
        {"help", 'h', false, "show this help", ""},
    };
    if (handleHelp(argv, "quatvk validate [--n N] [--seed S] [--json] [--device D]", specs,
                   "Runs every GPU operation against the double CPU reference on random and edge-case\n"
                   "inputs (0 and 180 degrees, q and -q, tiny angles, gimbal lock in all 24 Euler\n"
                   "sequences) and prints op, N, max error, tolerance, verdict. Exit 1 if any fails."))
        return kOk;
    Args args(argv, specs);
    long long n = args.integer("n", 4096), seed = args.integer("seed", 1);
    if (n < 1) throw UsageError("--n must be at least 1");
    ContextOptions o;
    o.device = args.value("device", "");
    const char* env = std::getenv("QUATVK_DEVICE");
    if (o.device == "cpu" || (o.device.empty() && env && std::string(env) == "cpu"))
        throw UsageError(std::string("validate compares a Vulkan device against the CPU reference; 'cpu' ") +
                         (o.device.empty() ? "(from QUATVK_DEVICE) " : "") +
                         "is not a Vulkan device: give --device NAME|INDEX");
    // Measured on lavapipe: about 1.6 KiB of host memory per item (inputs, GPU buffers, the
    // double references of every operation) on top of ~130 MiB; checked before any work.
    constexpr long long kBytesPerItem = 2048, kBase = 256ll << 20;
    const std::uint64_t need = n > (1ll << 50) ? UINT64_MAX : std::uint64_t(n * kBytesPerItem + kBase);
    requireMemory(need, "validate --n " + std::to_string(n) + " (about 2 KiB per item)", "use a smaller --n");
    Context ctx(o);
    auto rows = validate(ctx, {std::size_t(n), std::uint64_t(seed)});
    bool ok = true;
    for (const auto& r : rows) ok = ok && r.pass;
    if (args.flag("json")) {
        std::printf("{\"device\": \"%s\", \"pass\": %s, \"ops\": [", jsonEscape(ctx.device().name).c_str(),
                    ok ? "true" : "false");
        for (std::size_t i = 0; i < rows.size(); ++i)
            std::printf(
                "%s\n  {\"op\": \"%s\", \"n\": %zu, \"maxError\": %.3e, \"tolerance\": %.3e, \"pass\": %s, \"worst\": "
                "\"%s\"}",
                i ? "," : "", jsonEscape(rows[i].op).c_str(), rows[i].n, rows[i].maxError, rows[i].tolerance,
                rows[i].pass ? "true" : "false", jsonEscape(rows[i].worst).c_str());
        std::printf("\n]}\n");
    } else {
        std::printf("device: %s\n\n%-26s %9s %11s %11s  %s\n", ctx.device().name.c_str(), "op", "N", "max error",
                    "tolerance", "verdict");
        for (const auto& r : rows)
            std::printf("%-26s %9zu %11.3e %11.3e  %s\n", r.op.c_str(), r.n, r.maxError, r.tolerance,
                        r.pass ? "ok" : "FAIL");
        for (const auto& r : rows)
            if (!r.pass) std::printf("\nFAIL %s: worst at %s\n", r.op.c_str(), r.worst.c_str());
        std::printf("\n%s\n", ok ? "all operations within tolerance" : "some operations are OUT OF TOLERANCE");
    }
    return ok ? kOk : kCheckFailed;
}

}  // namespace quatvk::cli
