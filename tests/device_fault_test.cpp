// Device faults: no driver (a manifest naming a missing library) -> NoDeviceError and
// CLI exit 3 with the install advice, `--device cpu` still works; VK_ERROR_DEVICE_LOST and
// VK_ERROR_OUT_OF_DEVICE_MEMORY injected at submit, allocation and fence wait (host/src/vk/fault.hpp
// swaps the Context's own device-table entries) surface as DeviceLostError / OutOfMemoryError
// within a second; a lost Context says so (usable() false, later calls throw at once), a usable
// one gives correct results on the next call.
#include <catch2/catch.hpp>

#include <chrono>
#include <cstdlib>
#include <functional>
#include <string>
#include <vector>

#include "quatvk/align.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/slerp.hpp"
#include "support.hpp"
#include "vk/fault.hpp"

using namespace quatvk;
namespace fault = quatvk::vk::fault;

namespace {

/// A manifest that names a driver library which does not exist.
std::string missingDriverManifest() {
    std::string dir = quatvk_test::tempDir("nodriver");
    return quatvk_test::writeFile(
        dir, "missing_icd.json",
        "{\"file_format_version\": \"1.0.0\", \"ICD\": {\"library_path\": \"/nonexistent/libvulkan_missing.so\", "
        "\"api_version\": \"1.3.0\"}}\n");
}

/// Sets an environment variable for the scope, restoring the old value after.
struct EnvVar {
    std::string name, old;
    bool had;
    EnvVar(const char* n, const std::string& v) : name(n) {
        const char* o = std::getenv(n);
        had = o != nullptr;
        if (had) old = o;
        setenv(n, v.c_str(), 1);
    }
    ~EnvVar() {
        if (had) setenv(name.c_str(), old.c_str(), 1);
        else unsetenv(name.c_str());
    }
};

/// toMatrix of a fixed set on ctx, checked against the CPU reference: true when all within tolerance.
bool correctToMatrix(Context& ctx) {
    auto q = quatvk_test::randomQuats(5000, 8);
    std::vector<Mat3> m(q.size()), c(q.size());
    gpu::toMatrix(ctx, q, m);
    cpu::toMatrix<float>(q, c);
    for (std::size_t i = 0; i < q.size(); ++i)
        for (int k = 0; k < 9; ++k)
            if (!(std::fabs(m[i].m[k] - c[i].m[k]) <= 2e-6f)) return false;
    return true;
}

struct Call {
    const char* name;
    std::function<void(Context&)> run;
};

std::vector<Call> calls() {
    static const auto q = quatvk_test::randomQuats(20000, 5), q1 = quatvk_test::randomQuats(20000, 6);
    static const std::vector<float> t(20000, 0.25f);
    return {
        {"toMatrix",
         [](Context& c) {
             std::vector<Mat3> m(q.size());
             gpu::toMatrix(c, q, m);
         }},
        {"slerp",
         [](Context& c) {
             std::vector<Quat> o(q.size());
             gpu::slerp(c, q, q1, t, o);
         }},
        {"mean", [](Context& c) { (void)gpu::mean(c, q); }},
    };
}

}  // namespace

TEST_CASE("device faults: no driver gives NoDeviceError, the CLI exits 3 with advice, --device cpu works",
          "[gpu][faults]") {
    const std::string manifest = missingDriverManifest();
    {
        // Validation off here: the loader itself reports the missing library through the messenger.
        EnvVar a("VK_DRIVER_FILES", manifest), b("VK_ICD_FILENAMES", manifest), v("QUATVK_VALIDATION", "0");
        bool threw = false;
        try {
            Context ctx;
        } catch (const NoDeviceError& e) {
            threw = true;
            CHECK(std::string(e.what()).find("mesa-vulkan-drivers") != std::string::npos);
        } catch (const NoLoaderError&) {
            threw = true;
        }
        CHECK(threw);
        CHECK_THROWS_AS(Context::enumerate(), VulkanError);
    }
    const std::string env = "QUATVK_VALIDATION=0 VK_DRIVER_FILES=" + manifest + " VK_ICD_FILENAMES=" + manifest;
    auto r = quatvk_test::runCliEnv(env, "convert --from quat --to matrix", "0,0,0,1\n");
    CHECK(r.rc == 3);
    CHECK(r.err.find("mesa-vulkan-drivers") != std::string::npos);
    CHECK(r.out.empty());
    auto c = quatvk_test::runCliEnv(env, "convert --from quat --to matrix --device cpu", "0,0,0,1\n");
    CHECK(c.rc == 0);
    CHECK(quatvk_test::numbers(c.out) == std::vector<double>{1, 0, 0, 0, 1, 0, 0, 0, 1});
    // The real driver is still there for this process afterwards.
    Context ok = quatvk_test::makeContext({});
    CHECK(correctToMatrix(ok));
}

TEST_CASE("device faults: out of device memory at allocation -> OutOfMemoryError, the Context stays usable",
          "[gpu][faults]") {
    int injected = 0;
    for (const Call& call : calls()) {
        INFO(call.name);
        // A fresh Context (no recycled buffers to hide the allocation), no host import (its
        // failures fall back to a copy silently).
        ContextOptions o;
        o.noHostImport = true;
        Context ctx = quatvk_test::makeContext(o);
        fault::inject(ctx, fault::Site::allocate, VK_ERROR_OUT_OF_DEVICE_MEMORY, 0, -1);
        const auto t0 = std::chrono::steady_clock::now();
        CHECK_THROWS_AS(call.run(ctx), OutOfMemoryError);
        CHECK(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < 1.0);
        injected += fault::injected();
        fault::clear(ctx);
        CHECK(ctx.usable());
        CHECK(correctToMatrix(ctx));
        CHECK_NOTHROW(call.run(ctx));
    }
    CHECK(injected >= 3);
    std::printf("device faults: %d injected VK_ERROR_OUT_OF_DEVICE_MEMORY at vkAllocateMemory\n", injected);
}

TEST_CASE("device faults: out of device memory at submit and at fence wait -> OutOfMemoryError, usable afterwards",
          "[gpu][faults]") {
    int injected = 0;
    for (fault::Site site : {fault::Site::submit, fault::Site::wait})
        for (const Call& call : calls()) {
            INFO(call.name << " site " << int(site));
            Context ctx = quatvk_test::makeContext({});
            fault::inject(ctx, site, VK_ERROR_OUT_OF_DEVICE_MEMORY);
            const auto t0 = std::chrono::steady_clock::now();
            CHECK_THROWS_AS(call.run(ctx), OutOfMemoryError);
            CHECK(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < 1.0);
            injected += fault::injected();
            fault::clear(ctx);
            CHECK(ctx.usable());
            CHECK(correctToMatrix(ctx));
        }
    CHECK(injected == 6);
    std::printf("device faults: %d injected VK_ERROR_OUT_OF_DEVICE_MEMORY at vkQueueSubmit / vkWaitForFences\n",
                injected);
}

TEST_CASE(
    "device faults: device lost at submit, allocation or fence wait -> DeviceLostError, the Context is then unusable",
    "[gpu][faults]") {
    int injected = 0;
    for (fault::Site site : {fault::Site::submit, fault::Site::allocate, fault::Site::wait})
        for (const Call& call : calls()) {
            INFO(call.name << " site " << int(site));
            ContextOptions o;
            o.noHostImport = true;
            Context ctx = quatvk_test::makeContext(o);
            fault::inject(ctx, site, VK_ERROR_DEVICE_LOST, 0, site == fault::Site::allocate ? -1 : 1);
            const auto t0 = std::chrono::steady_clock::now();
            CHECK_THROWS_AS(call.run(ctx), DeviceLostError);
            CHECK(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < 1.0);
            injected += fault::injected();
            fault::clear(ctx);
            CHECK_FALSE(ctx.usable());
            // Every later operation fails at once, naming the cause; nothing hangs.
            const auto t1 = std::chrono::steady_clock::now();
            CHECK_THROWS_WITH(call.run(ctx), Catch::Contains("lost earlier"));
            std::vector<Quat> one{{0, 0, 0, 1}};
            std::vector<Mat3> m(1);
            CHECK_THROWS_AS(gpu::toMatrix(ctx, one, m), DeviceLostError);
            CHECK(std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count() < 1.0);
        }
    CHECK(injected >= 9);
    std::printf(
        "device faults: %d injected VK_ERROR_DEVICE_LOST at vkQueueSubmit / vkAllocateMemory / vkWaitForFences\n",
        injected);
    // A new Context works.
    Context fresh = quatvk_test::makeContext({});
    CHECK(fresh.usable());
    CHECK(correctToMatrix(fresh));
}
