// The root object: one Vulkan instance, one device, one compute queue. Move-only; every GPU
// operation takes a Context&. Vulkan types stay out of the public headers.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace quatvk {

namespace detail {
struct ImplAccess;  // reaches Impl for the library's own code (internal)
}  // namespace detail

/// Where operations run: `device` (every call on the Vulkan device) or `automatic` (an
/// element-wise call below the crossover size of its operation on this kind of device runs on the
/// host's cores instead: the CPU reference, float32 data, double arithmetic, on contiguous slices
/// per thread; the same tolerances and the same API). Context::lastPath() tells which ran.
enum class DevicePolicy { device, automatic };

/// Where a call ran (Context::lastPath).
enum class CallPath { none, device, host };

/// What the kernels of a call saw of their inputs (Context::lastInputFlag).
enum class InputFlag {
    notReported,  ///< the operation does not check its inputs on the device (or ran no kernel)
    clean,        ///< checked: every input usable
    flagged,      ///< checked: some input unusable (see Context::lastInputFlag)
};

struct ContextOptions {
    /// Device choice: "" = the QUATVK_DEVICE environment variable if set, else the best device
    /// (discrete > integrated > virtual > CPU such as lavapipe). Otherwise an index into the
    /// device list or a case-insensitive substring of the device name. "auto" (also as
    /// QUATVK_DEVICE=auto): the best device with policy = DevicePolicy::automatic.
    std::string device;
    /// See DevicePolicy. The element-wise operations (normalize, conjugate, inverse, multiply,
    /// rotate and the conversions) follow it; SLERP, tracks, align and mean always run on the device.
    DevicePolicy policy = DevicePolicy::device;
    /// DevicePolicy::automatic: calls with fewer items than this run on the host, for every
    /// element-wise operation (0 = the built-in crossover of each operation for this kind of
    /// device; docs/design/auto_policy.md lists them and how they were measured).
    std::uint64_t autoCrossover = 0;
    /// Enable VK_LAYER_KHRONOS_validation and a debug messenger that counts its messages.
    /// Also switched on by QUATVK_VALIDATION=1. Synchronization validation follows the layer's
    /// own VK_LAYER_ENABLES variable.
    bool validation = false;
    /// Receives every validation message (severity "error", "warning", "info"). Default: stderr.
    std::function<void(const char* severity, const char* message)> onMessage;

    // ---- knobs for tests (0 / false = the device's own limits) --------------------------------
    /// Upper bound on one storage-buffer binding, in bytes (caps maxStorageBufferRange).
    std::uint64_t maxBindingBytes = 0;
    /// Upper bound on the device memory one submit may use, in bytes.
    std::uint64_t maxBatchBytes = 0;
    /// Use device-local buffers plus host staging copies even where memory is host-visible.
    bool forceStaging = false;
    /// Copy every input into device buffers even where the device could read the caller's memory
    /// in place (VK_EXT_external_memory_host on direct-mapped devices, used by default).
    bool noHostImport = false;
};

struct DeviceInfo {
    std::uint32_t index = 0;
    std::string name;
    std::string type;  ///< "discrete", "integrated", "virtual", "cpu", "other"
    std::uint32_t apiVersion = 0;
    std::string driver;
    bool suitable = false;
    std::string rejected;  ///< why it is not suitable (empty if suitable)
    std::uint64_t maxStorageBufferRange = 0;
    std::uint32_t maxComputeWorkGroupCount = 0;  ///< x dimension
    std::uint32_t maxComputeWorkGroupInvocations = 0;
    std::uint32_t subgroupSize = 0;
    std::uint64_t deviceLocalBytes = 0;    ///< size of the largest device-local heap
    bool hostVisibleDeviceMemory = false;  ///< unified memory: no staging copies needed
    double timestampPeriodNs = 0;
    std::uint32_t computeQueueFamily = 0;  ///< the family of the queue quatvk runs on
    /// A dedicated transfer queue family (TRANSFER without GRAPHICS/COMPUTE: a copy engine), or -1.
    /// On devices that stage (hostVisibleDeviceMemory false) the staging copies run on a queue of
    /// it, overlapped with the compute of other batches; otherwise on the compute queue.
    std::int32_t transferQueueFamily = -1;
};

class Context {
public:
    explicit Context(ContextOptions options = {});
    ~Context();
    Context(Context&&) noexcept;
    Context& operator=(Context&&) noexcept;
    Context(const Context&) = delete;
    Context& operator=(const Context&) = delete;

    const DeviceInfo& device() const;
    /// Whether buffers are written and read directly in mapped device memory (else staging).
    bool directMapping() const;
    /// Validation messages seen so far (only counted with validation on).
    std::uint64_t validationErrors() const;
    std::uint64_t validationWarnings() const;
    /// Device time of the last operation's dispatches, in nanoseconds (timestamp queries);
    /// 0 if the queue has no timestamp support. "Last operation": the calling thread's last
    /// operation on this Context (these figures are kept per thread; other threads' concurrent
    /// operations do not change them).
    double lastDeviceTimeNs() const;
    /// Queue submissions (batches) and compute dispatches of the calling thread's last operation:
    /// how it was cut by the device's limits and the memory budget (ContextOptions::maxBatchBytes).
    std::uint64_t lastSubmits() const;
    std::uint64_t lastDispatches() const;
    /// Where the calling thread's last operation on this Context ran: CallPath::host where the
    /// automatic policy kept it on the CPU cores, CallPath::device where it was dispatched,
    /// CallPath::none before any operation.
    CallPath lastPath() const;
    /// Whether the kernels of the calling thread's last operation on this Context saw an input
    /// they cannot use. Reported only by gpu::slerp and gpu::nlerp (and SlerpWorkspace::slerp /
    /// nlerp) of at least one pair that returned normally: InputFlag::flagged when a component of
    /// q0 or q1 is NaN or infinite, q0 or q1 is all zero (+-0), or t is NaN or infinite (t the
    /// library rejects before any kernel runs anyway), else InputFlag::clean. A tiny or huge but
    /// finite non-zero quaternion is clean. Every other operation (tracks, splines, align, mean,
    /// the element-wise ones and conversions on either path) and an empty call leave
    /// InputFlag::notReported. Meaningful after a call that returned normally (one that threw may
    /// leave an earlier call's value). It is a report, not an error: the results are computed as
    /// usual (NaN where an input is unusable).
    InputFlag lastInputFlag() const;
    /// The policy in effect (ContextOptions::policy, or automatic for device "auto").
    DevicePolicy policy() const;
    /// Operations run so far on this Context (all threads), by where they ran.
    struct PathCounts {
        std::uint64_t device = 0, host = 0;
    };
    PathCounts pathCounts() const;

    /// False once the device was lost (VK_ERROR_DEVICE_LOST from any call: a driver reset or
    /// crash): every later operation on this Context throws DeviceLostError at once; create a new
    /// Context. Other failures (OutOfMemoryError, bad arguments) leave it usable, and the next
    /// call works as usual.
    bool usable() const;

    /// Every Vulkan device with the reasons why a device is unsuitable. Throws NoLoaderError.
    static std::vector<DeviceInfo> enumerate();

    struct Impl;

private:
    friend struct detail::ImplAccess;
    std::unique_ptr<Impl> impl_;
};

}  // namespace quatvk
