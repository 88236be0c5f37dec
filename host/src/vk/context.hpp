// Context::Impl: the state of one Context in named parts: `dev` (the Vulkan objects and what the
// device offers), `tuning` (how calls are planned; tests set it), `counters` (counts over the
// Context's life), `pools` (kernel cache, batch objects, buffer free list) and the per-thread
// statistics of the last call. Internal: operations reach it through vk::Batch / vk::Io and
// Context::Impl::kernel.
#pragma once

#include <volk.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <unordered_map>
#include <vector>

#include "common/impl_access.hpp"
#include "quatvk/context.hpp"
#include "vk/buffer.hpp"
#include "vk/check.hpp"
#include "vk/kernel.hpp"
#include "vk/plan.hpp"

namespace quatvk {

struct Context::Impl {
    ContextOptions options;
    DeviceInfo info;

    /// The Vulkan objects of this context and what the device offers: set while the Context is
    /// made, fixed after (except `lost`).
    struct Device {
        VkInstance instance = VK_NULL_HANDLE;
        VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
        VkPhysicalDevice physical = VK_NULL_HANDLE;
        VkDevice device = VK_NULL_HANDLE;
        VolkDeviceTable vkd{};
        VkQueue queue = VK_NULL_HANDLE;
        std::uint32_t queueFamily = 0;
        /// The queue of the staging copies: a queue of the dedicated transfer family on devices that
        /// stage and have one (DeviceInfo::transferQueueFamily), else `queue` itself.
        VkQueue transferQueue = VK_NULL_HANDLE;
        std::uint32_t transferFamily = 0;
        VkPipelineCache pipelineCache = VK_NULL_HANDLE;
        VkPhysicalDeviceProperties props{};
        VkPhysicalDeviceMemoryProperties memProps{};
        std::uint32_t timestampValidBits = 0;
        bool direct = true;
        bool shaderInt64 = false;  ///< enabled where supported (64-bit stores in the fast kernels)
        /// VK_EXT_scalar_block_layout, enabled where offered (the element-wise fast kernels' u64vec4 stores)
        bool scalarBlockLayout = false;
        /// Zero-copy inputs (VK_EXT_external_memory_host): enabled on direct devices that offer the
        /// extension with importable storage (texel) buffers, unless ContextOptions::noHostImport.
        bool hostImport = false;
        VkDeviceSize importAlignment = 0;     ///< minImportedHostPointerAlignment
        VkDeviceSize maxAllocationBytes = 0;  ///< maxMemoryAllocationSize (0: unknown)
        /// Set when a call on the device returned VK_ERROR_DEVICE_LOST (see Context::usable).
        std::atomic<bool> lost{false};
    } dev;

    /// How calls are planned: defaults derived from the device while the Context is made; tests
    /// set them to reach paths a device would not take by itself.
    struct Tuning {
        vk::PlanLimits limits{};
        /// Staging copies in submits of their own on transferQueue (upload -> compute -> readback,
        /// joined by semaphores) instead of in the compute command buffer. On where transferQueue is
        /// a dedicated family's; tests set it on lavapipe (then all three submits go to `queue`).
        bool splitTransfers = false;
        /// Batches a run loop keeps in flight (vk::BatchRing): kStagingPipelineDepth on devices that
        /// stage, 1 on direct-mapped ones (there the loops wait for each batch as before).
        std::uint32_t pipelineDepth = 1;
        /// With pipelineDepth > 1, the device memory one batch may use (limits.maxBatchBytes still
        /// bounds it): a call of more is cut into batches whose copies overlap the others' compute.
        std::uint64_t pipelineBatchBytes = std::uint64_t(32) << 20;
        /// Tracks kernel: the evenly-spaced guess or the bucket index before the key search (tests
        /// clear it to compare the kernels with the plain search bit for bit).
        bool trackGuess = true;
        /// Tracks kernel: its bucket tables built by the kernel (mode 2) rather than by the host into
        /// the upload. Off on CPU devices (lavapipe), where the kernel's scattered stores cost more
        /// than the host's two-thread fill; tests set it there to check the kernel's tables.
        bool trackTablesOnDevice = true;
        /// Inputs below this size are copied, not imported (a memcpy of a few KiB is cheaper than
        /// an import); tests set it to 0.
        VkDeviceSize importMinBytes = VkDeviceSize(64) << 10;
    } tuning;
    static constexpr std::uint32_t kStagingPipelineDepth = 3;

    /// Counts over the life of the Context (validation messages, paths taken, imports made):
    /// Context's accessors and the tests read them.
    struct Counters {
        std::atomic<std::uint64_t> errors{0}, warnings{0};
        /// Context::pathCounts (the host path counts itself: hostpath::onHost).
        std::atomic<std::uint64_t> deviceCalls{0}, hostCalls{0};
        /// The most batches one vk::BatchRing had in flight at once.
        std::atomic<std::uint64_t> maxBatchesInFlight{0};
        std::atomic<std::uint64_t> trackGuessDispatches{0};   ///< dispatches of the tracks kernel with the guess
        std::atomic<std::uint64_t> trackBucketDispatches{0};  ///< dispatches of the tracks kernel with the bucket index
        std::atomic<std::uint64_t> trackTableDispatches{0};   ///< dispatches building bucket tables (mode 2)
        /// Imports made, and attempts that fell back to the copy (misaligned pointer, driver refusal).
        std::atomic<std::uint64_t> hostImports{0}, hostImportFallbacks{0};
        /// The same for outputs written in place (Io::importOutput; the element-wise kernels).
        std::atomic<std::uint64_t> outputImports{0}, outputImportFallbacks{0};
    } counters;

    /// Statistics of one operation (Context::lastDeviceTimeNs / lastSubmits / lastDispatches). They
    /// are kept per calling thread: operations from several threads on one Context run at the same
    /// time, and each thread reads back its own last operation's figures.
    struct CallStats {
        double deviceNs = 0;
        std::uint64_t submits = 0, dispatches = 0;
        CallPath path = CallPath::none;            ///< Context::lastPath
        InputFlag input = InputFlag::notReported;  ///< Context::lastInputFlag (set by ops/slerp_pairs.cpp)
    };
    std::mutex statsMutex;
    std::unordered_map<std::thread::id, CallStats> statsByThread;
    /// This thread's statistics (an entry per thread that ever ran an operation on this Context;
    /// only that thread touches its entry; the map itself is guarded by statsMutex).
    CallStats& stats() {
        std::lock_guard lock(statsMutex);
        return statsByThread[std::this_thread::get_id()];
    }
    /// Resets this thread's last-operation figures: called as each operation starts.
    void beginCall() {
        CallStats& s = stats();
        s = CallStats{};
        s.path = CallPath::device;
        ++counters.deviceCalls;
    }

    /// The objects of a finished batch, reset, kept for the next one (creating a command pool,
    /// fence, query pool and descriptor pool per batch dominated small calls).
    struct BatchObjects {
        VkCommandPool pool = VK_NULL_HANDLE;
        VkCommandBuffer cmd = VK_NULL_HANDLE;
        VkFence fence = VK_NULL_HANDLE;
        VkQueryPool queries = VK_NULL_HANDLE;
        std::vector<VkDescriptorPool> descriptorPools;
        /// splitTransfers: upload and readback command buffers (transferFamily) and the
        /// semaphores upload -> compute, compute -> readback.
        VkCommandPool transferPool = VK_NULL_HANDLE;
        VkCommandBuffer transferCmd[2] = {VK_NULL_HANDLE, VK_NULL_HANDLE};
        VkSemaphore semaphores[2] = {VK_NULL_HANDLE, VK_NULL_HANDLE};
    };
    static constexpr std::size_t kMaxFreeBatchObjects = 8;

    /// What calls reuse: the kernel cache, finished batches' objects, the buffer free list.
    struct Pools {
        std::mutex kernelMutex;  ///< guards `kernels` (Impl::kernel() locks it itself)
        std::map<std::pair<vk::ShaderId, std::vector<std::int32_t>>, std::unique_ptr<vk::Kernel>> kernels;
        /// At most kMaxFreeBatchObjects (about one per thread that runs batches at once); guarded by Impl::mutex.
        std::vector<BatchObjects> freeBatchObjects;
        /// Buffers by memory class (Mem), guarded by Impl::mutex.
        std::vector<std::unique_ptr<vk::Buffer>> freeBuffers[3];
        VkDeviceSize freeBytes = 0;
    } pools;
    std::mutex mutex;  ///< serialises queue submissions and the free lists of `pools` (each Batch has its own pools)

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
        if (!dev.hostImport || !dev.direct || !p) return false;
        const auto at = reinterpret_cast<std::uintptr_t>(p);
        return (at & (std::uintptr_t(dev.importAlignment) - 1)) % std::max<VkDeviceSize>(offsetAlignment, 1) == 0;
    }
    /// Destroys the Vulkan objects of one BatchObjects entry.
    void destroy(BatchObjects& o);

    /// Pipeline for a shader with the given descriptor types; spec constant 0 is the workgroup
    /// size, the others follow in order (ids 1, 2, ...). Thread-safe (locks kernelMutex).
    vk::Kernel& kernel(vk::ShaderId id, const std::vector<VkDescriptorType>& bindings, std::uint32_t workgroupSize,
                       const std::vector<std::int32_t>& spec = {});
    /// The same with the shader's declared layout (vk::layoutOf).
    vk::Kernel& kernel(vk::ShaderId id, std::uint32_t workgroupSize, const std::vector<std::int32_t>& spec = {});
};

}  // namespace quatvk
