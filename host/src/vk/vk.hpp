// Internal Vulkan layer: check macro, the Context implementation, buffers, kernels and the batch
// recorder that every operation uses. Only files under host/src include this header.
#pragma once

#include <volk.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include "quatvk/context.hpp"
#include "quatvk/errors.hpp"
#include "vk/memory.hpp"
#include "vk/plan.hpp"

namespace quatvk::vk {

/// Throws the VulkanError subclass that matches `r`, naming the call and the source location.
[[noreturn]] void fail(VkResult r, const char* call, const char* file, int line);
const char* resultName(VkResult r);

#define QVK_CHECK(call)                                                   \
    do {                                                                  \
        VkResult qvk_r_ = (call);                                         \
        if (qvk_r_ != VK_SUCCESS) ::quatvk::vk::fail(qvk_r_, #call, __FILE__, __LINE__); \
    } while (0)

/// QVK_CHECK for calls on a Context's device: a VK_ERROR_DEVICE_LOST also marks the Context
/// lost (Context::usable() false; later operations throw DeviceLostError at once).
#define QVK_CHECK_ON(impl, call)                                          \
    do {                                                                  \
        VkResult qvk_r_ = (call);                                         \
        if (qvk_r_ != VK_SUCCESS) {                                       \
            if (qvk_r_ == VK_ERROR_DEVICE_LOST) (impl).lost = true;       \
            ::quatvk::vk::fail(qvk_r_, #call, __FILE__, __LINE__);        \
        }                                                                 \
    } while (0)

enum class ShaderId : std::uint32_t {
#define QUATVK_SHADER(name) name,
#include "shaders/all.inc"
#undef QUATVK_SHADER
    count_
};

struct Buffer {
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkBufferView view = VK_NULL_HANDLE;  ///< optional RGBA32F texel view
    void* mapped = nullptr;
    VkDeviceSize size = 0;
    bool coherent = true;
    bool imported = false;      ///< wraps a caller's host memory (importHost): never recycled
    std::uint8_t memClass = 0;  ///< Context::Impl::Mem it was allocated as
    Context::Impl* owner = nullptr;

    Buffer() = default;
    Buffer(Buffer&& o) noexcept { *this = std::move(o); }
    Buffer& operator=(Buffer&& o) noexcept;
    ~Buffer();
};

struct Kernel {
    VkDescriptorSetLayout setLayout = VK_NULL_HANDLE;
    VkPipelineLayout layout = VK_NULL_HANDLE;
    VkPipeline pipeline = VK_NULL_HANDLE;
    std::vector<VkDescriptorType> bindings;
    std::uint32_t workgroupSize = 64;
};

/// Usage of buffers over imported host memory: read by the kernels as storage buffers and
/// through texel views.
constexpr VkBufferUsageFlags kImportUsage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT;

/// Storage-buffer binding of a byte range of a buffer.
struct Range {
    const Buffer* buffer;
    VkDeviceSize offset;
    VkDeviceSize bytes;
};

}  // namespace quatvk::vk

namespace quatvk {

struct Context::Impl {
    ContextOptions options;
    DeviceInfo info;
    VkInstance instance = VK_NULL_HANDLE;
    VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
    VkPhysicalDevice physical = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    VolkDeviceTable vkd{};
    VkQueue queue = VK_NULL_HANDLE;
    std::uint32_t queueFamily = 0;
    VkPipelineCache pipelineCache = VK_NULL_HANDLE;
    VkPhysicalDeviceProperties props{};
    VkPhysicalDeviceMemoryProperties memProps{};
    std::uint32_t timestampValidBits = 0;
    bool direct = true;
    bool shaderInt64 = false;   ///< enabled where supported (64-bit stores in the fast kernels)
    vk::PlanLimits limits{};

    /// Zero-copy inputs (VK_EXT_external_memory_host): enabled on direct devices that offer the
    /// extension with importable storage (texel) buffers, unless ContextOptions::noHostImport.
    bool hostImport = false;
    VkDeviceSize importAlignment = 0;      ///< minImportedHostPointerAlignment
    VkDeviceSize maxAllocationBytes = 0;   ///< maxMemoryAllocationSize (0: unknown)
    /// Inputs below this size are copied (a memcpy of a few KiB is cheaper than an import);
    /// tests set it to 0.
    VkDeviceSize importMinBytes = VkDeviceSize(64) << 10;
    /// Imports made, and attempts that fell back to the copy (misaligned pointer, driver refusal).
    std::atomic<std::uint64_t> hostImports{0}, hostImportFallbacks{0};
    /// The same for outputs written in place (Batch::importOutput; the element-wise kernels).
    std::atomic<std::uint64_t> outputImports{0}, outputImportFallbacks{0};

    std::mutex mutex;  ///< serialises queue submissions and the kernel cache (each Batch has its own pools)
    std::map<std::pair<vk::ShaderId, std::vector<std::int32_t>>, std::unique_ptr<vk::Kernel>> kernels;

    std::atomic<std::uint64_t> errors{0}, warnings{0};
    /// Set when a call on the device returned VK_ERROR_DEVICE_LOST (see Context::usable).
    std::atomic<bool> lost{false};

    /// Statistics of one operation (Context::lastDeviceTimeNs / lastSubmits / lastDispatches). They
    /// are kept per calling thread: operations from several threads on one Context run at the same
    /// time, and each thread reads back its own last operation's figures (a shared counter was
    /// reset and accumulated by concurrent batches: a data race, and wrong figures).
    struct CallStats {
        double deviceNs = 0;
        std::uint64_t submits = 0, dispatches = 0;
    };
    std::mutex statsMutex;
    std::unordered_map<std::thread::id, CallStats> statsByThread;
    /// This thread's statistics (an entry per thread that ever ran an operation on this Context;
    /// only that thread touches its entry; the map itself is guarded by statsMutex).
    CallStats& stats() {
        std::lock_guard lock(statsMutex);
        return statsByThread[std::this_thread::get_id()];
    }
    /// Reads and writes one field of this thread's CallStats (the member names the operations
    /// used when the figures were shared: `m.lastDeviceTimeNs += x` and so on).
    template <class T, T CallStats::*F> class ThreadStat {
    public:
        explicit ThreadStat(Impl* c) : c_(c) {}
        ThreadStat(const ThreadStat&) = delete;
        ThreadStat& operator=(const ThreadStat&) = delete;
        operator T() const { return c_->stats().*F; }
        ThreadStat& operator=(T v) { c_->stats().*F = v; return *this; }
        ThreadStat& operator+=(T v) { c_->stats().*F += v; return *this; }
        ThreadStat& operator++() { ++(c_->stats().*F); return *this; }
    private:
        Impl* c_;
    };
    ThreadStat<double, &CallStats::deviceNs> lastDeviceTimeNs{this};
    ThreadStat<std::uint64_t, &CallStats::submits> lastSubmits{this};
    ThreadStat<std::uint64_t, &CallStats::dispatches> lastDispatches{this};
    /// Resets this thread's last-operation figures: called as each operation starts.
    void beginCall() { stats() = CallStats{}; }

    Impl() = default;
    ~Impl();

    /// Memory classes: data the device reads/writes (device-local; host-visible when direct),
    /// upload staging, readback staging.
    enum class Mem { device, upload, readback };
    vk::Buffer createBuffer(VkDeviceSize bytes, Mem mem, bool texelView = false);
    /// A buffer of at least `bytes` from the free list (already mapped and paged in: fresh memory
    /// costs page faults that can exceed a kernel's run time), or a new one. Batches return their
    /// buffers with recycleBuffer when they end; the list holds at most 2 batch budgets (<= 1 GiB).
    std::unique_ptr<vk::Buffer> acquireBuffer(VkDeviceSize bytes, Mem mem, bool texelView);
    void recycleBuffer(std::unique_ptr<vk::Buffer> b);
    /// The caller's read-only host range [p, p + bytes) as a device buffer, no copy: the pages
    /// around it (p rounded down, p + bytes rounded up to importAlignment: pages are mapped
    /// whole) imported with VK_EXT_external_memory_host. `offset` receives the byte offset of p
    /// in the buffer, a multiple of `offsetAlignment` (how the caller binds it). nullptr where
    /// the import is off, the range is below importMinBytes, p is not aligned enough, or the
    /// driver refuses: the caller copies instead. The buffer must be destroyed (not recycled)
    /// before the call that lent the memory returns; Batch::import does so.
    /// `output`: the range is written by the device (counted in outputImports*, not hostImports*).
    std::unique_ptr<vk::Buffer> importHost(const void* p, VkDeviceSize bytes, VkDeviceSize offsetAlignment,
                                           VkDeviceSize& offset, bool output = false);
    /// Whether importHost can take memory at p bound at offsets aligned to `offsetAlignment`
    /// (the import is on and p's offset in its page is aligned): what planners may count as read
    /// in place. Size and driver refusals are importHost's alone (then it copies).
    bool importable(const void* p, VkDeviceSize offsetAlignment) const {
        if (!hostImport || !direct || !p) return false;
        const auto at = reinterpret_cast<std::uintptr_t>(p);
        return (at & (std::uintptr_t(importAlignment) - 1)) % std::max<VkDeviceSize>(offsetAlignment, 1) == 0;
    }
    std::vector<std::unique_ptr<vk::Buffer>> freeBuffers[3];
    VkDeviceSize freeBytes = 0;

    /// Pipeline for a shader with the given descriptor types; spec constant 0 is the workgroup
    /// size, the others follow in order (ids 1, 2, ...).
    vk::Kernel& kernel(vk::ShaderId id, const std::vector<VkDescriptorType>& bindings,
                       std::uint32_t workgroupSize, const std::vector<std::int32_t>& spec = {});
};

}  // namespace quatvk

namespace quatvk::vk {

/// One command buffer, one submit, one wait. Uploads go straight into mapped memory on
/// direct-mapping devices, else into staging buffers copied on the device; downloads likewise.
/// Barriers: host/transfer writes -> compute before the first dispatch; compute -> compute
/// where the caller asks (`barrier()`); compute -> transfer/host before downloads.
class Batch {
public:
    explicit Batch(Context::Impl& ctx);
    ~Batch();
    Batch(const Batch&) = delete;
    Batch& operator=(const Batch&) = delete;

    /// Device buffer holding a copy of `bytes` of host data (staged if needed).
    Buffer& upload(const void* data, VkDeviceSize bytes, bool texelView = false);
    /// The caller's host range [data, data + bytes), unchanged until finish(), as a device buffer
    /// with no copy (Context::Impl::importHost; direct devices only), kept until the batch ends.
    /// nullptr where it cannot be imported (the caller uploads instead); `offset` receives the
    /// byte offset of data in the buffer, a multiple of offsetAlignment.
    const Buffer* import(const void* data, VkDeviceSize bytes, VkDeviceSize offsetAlignment, VkDeviceSize& offset);
    /// The caller's output range [data, data + bytes) as a device buffer the kernels write in
    /// place (as import(); the memory is host-coherent, so the results are there after finish()).
    /// nullptr where it cannot be imported: the caller uses output() instead.
    const Buffer* importOutput(void* data, VkDeviceSize bytes, VkDeviceSize offsetAlignment, VkDeviceSize& offset);
    /// Device buffer for results; read back into `dst` when the batch finishes.
    Buffer& output(VkDeviceSize bytes, void* dst);
    /// Device buffer that never leaves the device (scratch).
    Buffer& scratch(VkDeviceSize bytes);

    /// An RGBA32F storage-texel-buffer view of bytes [offset, offset + bytes) of a buffer created
    /// with texelView = true (offset aligned to minTexelBufferOffsetAlignment, bytes a multiple of
    /// 16 or VK_WHOLE_SIZE). Owned by the batch.
    VkBufferView texelView(const Buffer& b, VkDeviceSize offset, VkDeviceSize bytes);

    /// Binds `ranges` to the kernel's storage-buffer bindings and `texels` to its texel-buffer
    /// bindings, each in binding order, pushes constants, dispatches groupsX workgroups.
    void dispatch(Kernel& k, std::span<const Range> ranges, const void* push, std::uint32_t pushBytes,
                  std::uint32_t groupsX, std::span<const VkBufferView> texels = {});
    VkCommandBuffer commandBuffer() const { return cmd_; }  ///< for tests that record raw commands
    /// compute write -> compute read, for dependent dispatches.
    void barrier();
    /// Submits, waits, copies results to their host destinations. Adds device time to ctx.
    void finish();

private:
    Context::Impl& ctx_;
    VkCommandPool pool_ = VK_NULL_HANDLE;
    VkCommandBuffer cmd_ = VK_NULL_HANDLE;
    VkFence fence_ = VK_NULL_HANDLE;
    VkQueryPool queries_ = VK_NULL_HANDLE;
    std::vector<VkDescriptorPool> pools_;
    std::vector<VkBufferView> views_;
    std::uint32_t setsLeft_ = 0;
    std::vector<std::unique_ptr<Buffer>> buffers_;
    struct Readback { Buffer* device; Buffer* staging; void* dst; VkDeviceSize bytes; };
    std::vector<Readback> readbacks_;
    struct Copy { Buffer* staging; Buffer* device; VkDeviceSize bytes; };
    std::vector<Copy> copies_;
    bool recordingDispatches_ = false;
    bool finished_ = false;

    VkDescriptorSet allocateSet(Kernel& k);
    void beginDispatches();
};

}  // namespace quatvk::vk
