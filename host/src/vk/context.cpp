// Context: instance, validation messenger, device choice, queue, pools, pipeline cache.
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#if defined(__unix__) || defined(__APPLE__)
#include <unistd.h>
#endif

#include "vk/queues.hpp"
#include "vk/vk.hpp"

namespace quatvk::vk {

const char* resultName(VkResult r) {
    // clang-format off
    switch (r) {
#define QVK_R(x) case x: return #x;
        QVK_R(VK_SUCCESS) QVK_R(VK_NOT_READY) QVK_R(VK_TIMEOUT) QVK_R(VK_INCOMPLETE)
        QVK_R(VK_ERROR_OUT_OF_HOST_MEMORY) QVK_R(VK_ERROR_OUT_OF_DEVICE_MEMORY)
        QVK_R(VK_ERROR_INITIALIZATION_FAILED) QVK_R(VK_ERROR_DEVICE_LOST) QVK_R(VK_ERROR_MEMORY_MAP_FAILED)
        QVK_R(VK_ERROR_LAYER_NOT_PRESENT) QVK_R(VK_ERROR_EXTENSION_NOT_PRESENT) QVK_R(VK_ERROR_FEATURE_NOT_PRESENT)
        QVK_R(VK_ERROR_INCOMPATIBLE_DRIVER) QVK_R(VK_ERROR_TOO_MANY_OBJECTS) QVK_R(VK_ERROR_FORMAT_NOT_SUPPORTED)
        QVK_R(VK_ERROR_FRAGMENTED_POOL) QVK_R(VK_ERROR_OUT_OF_POOL_MEMORY) QVK_R(VK_ERROR_UNKNOWN)
#undef QVK_R
        default: return "VkResult(unknown)";
    }
    // clang-format on
}

void fail(VkResult r, const char* call, const char* file, int line) {
    std::ostringstream os;
    const char* base = std::strrchr(file, '/');
    os << "Vulkan call failed: " << call << " returned " << resultName(r) << " (" << int(r) << ") at "
       << (base ? base + 1 : file) << ":" << line;
    switch (r) {
        case VK_ERROR_DEVICE_LOST: throw DeviceLostError(os.str() + "; the device was lost (driver reset or crash)", r);
        case VK_ERROR_OUT_OF_DEVICE_MEMORY:
        case VK_ERROR_OUT_OF_HOST_MEMORY: throw OutOfMemoryError(os.str() + "; try a smaller input", r);
        default: throw VulkanError(os.str(), r);
    }
}

}  // namespace quatvk::vk

namespace quatvk {
namespace {

const char* kInstallHint =
    "To run on the CPU with Mesa's software Vulkan driver (lavapipe), install it: "
    "sudo apt-get install mesa-vulkan-drivers libvulkan1";

void initLoader() {
    static std::once_flag once;
    static VkResult result = VK_SUCCESS;
    std::call_once(once, [] { result = volkInitialize(); });
    if (result != VK_SUCCESS)
        throw NoLoaderError(std::string("quatvk: no Vulkan loader (libvulkan.so.1) could be opened. ") + kInstallHint,
                            result);
}

std::string typeName(VkPhysicalDeviceType t) {
    switch (t) {
        case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete";
        case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated";
        case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual";
        case VK_PHYSICAL_DEVICE_TYPE_CPU: return "cpu";
        default: return "other";
    }
}

int typeRank(VkPhysicalDeviceType t) {
    switch (t) {
        case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 4;
        case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 3;
        case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
        case VK_PHYSICAL_DEVICE_TYPE_CPU: return 1;
        default: return 0;
    }
}

VKAPI_ATTR VkBool32 VKAPI_CALL onDebugMessage(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                              VkDebugUtilsMessageTypeFlagsEXT,
                                              const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
    auto* impl = static_cast<Context::Impl*>(user);
    const char* sev = "info";
    if (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT) {
        sev = "error";
        impl->counters.errors++;
    } else if (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
        sev = "warning";
        impl->counters.warnings++;
    }
    const char* msg = data && data->pMessage ? data->pMessage : "";
    if (impl->options.onMessage) impl->options.onMessage(sev, msg);
    else std::fprintf(stderr, "quatvk: validation %s: %s\n", sev, msg);
    return VK_FALSE;
}

struct Candidate {
    VkPhysicalDevice dev;
    DeviceInfo info;
    std::uint32_t family;
};

std::vector<Candidate> describeDevices(VkInstance instance) {
    std::uint32_t count = 0;
    QVK_CHECK(vkEnumeratePhysicalDevices(instance, &count, nullptr));
    std::vector<VkPhysicalDevice> devs(count);
    QVK_CHECK(vkEnumeratePhysicalDevices(instance, &count, devs.data()));
    std::vector<Candidate> out;
    for (std::uint32_t i = 0; i < count; ++i) {
        VkPhysicalDeviceSubgroupProperties sub{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
        VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, &sub};
        VkPhysicalDeviceProperties& p = p2.properties;
        vkGetPhysicalDeviceProperties(devs[i], &p);
        if (p.apiVersion >= VK_API_VERSION_1_1) vkGetPhysicalDeviceProperties2(devs[i], &p2);
        VkPhysicalDeviceMemoryProperties mem;
        vkGetPhysicalDeviceMemoryProperties(devs[i], &mem);
        Candidate c{devs[i], {}, 0};
        DeviceInfo& d = c.info;
        d.index = i;
        d.name = p.deviceName;
        d.type = typeName(p.deviceType);
        d.apiVersion = p.apiVersion;
        d.maxStorageBufferRange = p.limits.maxStorageBufferRange;
        d.maxComputeWorkGroupCount = p.limits.maxComputeWorkGroupCount[0];
        d.maxComputeWorkGroupInvocations = p.limits.maxComputeWorkGroupInvocations;
        d.subgroupSize = sub.subgroupSize;
        d.deviceLocalBytes = vk::largestDeviceLocalHeap(mem);
        d.hostVisibleDeviceMemory = vk::chooseDirectMapping(mem, p.deviceType);
        d.timestampPeriodNs = p.limits.timestampPeriod;
        std::ostringstream drv;
        drv << VK_API_VERSION_MAJOR(p.apiVersion) << "." << VK_API_VERSION_MINOR(p.apiVersion) << "."
            << VK_API_VERSION_PATCH(p.apiVersion);
        d.driver = "Vulkan " + drv.str();

        std::uint32_t nf = 0;
        vkGetPhysicalDeviceQueueFamilyProperties(devs[i], &nf, nullptr);
        std::vector<VkQueueFamilyProperties> fams(nf);
        vkGetPhysicalDeviceQueueFamilyProperties(devs[i], &nf, fams.data());
        const vk::QueueFamilies qf = vk::chooseQueueFamilies(fams);
        const int family = qf.compute;
        d.computeQueueFamily = family < 0 ? 0 : std::uint32_t(family);
        d.transferQueueFamily = qf.transfer;
        if (p.apiVersion < VK_API_VERSION_1_1) d.rejected = "needs Vulkan 1.1, device offers " + drv.str();
        else if (family < 0) d.rejected = "no compute queue";
        // No shader uses subgroup operations (reductions combine per-invocation partials on the
        // host in a fixed order), so devices without subgroup arithmetic are fine.
        d.suitable = d.rejected.empty();
        c.family = family < 0 ? 0 : std::uint32_t(family);
        out.push_back(std::move(c));
    }
    return out;
}

std::string lower(std::string s) {
    for (char& ch : s) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    return s;
}

bool layerAvailable(const char* name) {
    std::uint32_t n = 0;
    vkEnumerateInstanceLayerProperties(&n, nullptr);
    std::vector<VkLayerProperties> layers(n);
    vkEnumerateInstanceLayerProperties(&n, layers.data());
    for (auto& l : layers)
        if (std::strcmp(l.layerName, name) == 0) return true;
    return false;
}

bool hasDeviceExtension(VkPhysicalDevice dev, const char* name) {
    std::uint32_t n = 0;
    if (vkEnumerateDeviceExtensionProperties(dev, nullptr, &n, nullptr) != VK_SUCCESS) return false;
    std::vector<VkExtensionProperties> exts(n);
    if (vkEnumerateDeviceExtensionProperties(dev, nullptr, &n, exts.data()) != VK_SUCCESS) return false;
    for (auto& e : exts)
        if (std::strcmp(e.extensionName, name) == 0) return true;
    return false;
}

/// The host's page size (the unit in which memory is mapped).
VkDeviceSize hostPageSize() {
#if defined(__unix__) || defined(__APPLE__)
    long p = sysconf(_SC_PAGESIZE);
    return p > 0 ? VkDeviceSize(p) : 4096;
#else
    return 4096;
#endif
}

bool envTrue(const char* name) {
    const char* v = std::getenv(name);
    return v && *v && std::strcmp(v, "0") != 0;
}

VkInstance createInstance(bool validation, VkDebugUtilsMessengerCreateInfoEXT* messengerInfo) {
    VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
    app.pApplicationName = "quatvk";
    app.pEngineName = "quatvk";
    app.apiVersion = VK_API_VERSION_1_1;
    VkInstanceCreateInfo ci{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
    ci.pApplicationInfo = &app;
    const char* layer = "VK_LAYER_KHRONOS_validation";
    const char* exts[] = {VK_EXT_DEBUG_UTILS_EXTENSION_NAME, VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME};
    if (validation) {
        if (!layerAvailable(layer))
            throw VulkanError(
                "quatvk: validation requested but VK_LAYER_KHRONOS_validation is not installed "
                "(sudo apt-get install vulkan-validationlayers)",
                VK_ERROR_LAYER_NOT_PRESENT);
        ci.enabledLayerCount = 1;
        ci.ppEnabledLayerNames = &layer;
        ci.enabledExtensionCount = 1;
        ci.ppEnabledExtensionNames = exts;
        ci.pNext = messengerInfo;  // also catches messages of vkCreateInstance / vkDestroyInstance
    }
    // Synchronization validation on request (QUATVK_SYNC_VALIDATION=1); the layer's own
    // VK_LAYER_ENABLES variable works as well where the layer reads it.
    static const VkValidationFeatureEnableEXT syncval = VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT;
    VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
    if (validation && envTrue("QUATVK_SYNC_VALIDATION")) {
        features.enabledValidationFeatureCount = 1;
        features.pEnabledValidationFeatures = &syncval;
        features.pNext = ci.pNext;
        ci.pNext = &features;
        ci.enabledExtensionCount = 2;
    }
    VkInstance instance = VK_NULL_HANDLE;
    VkResult r = vkCreateInstance(&ci, nullptr, &instance);
    if (r == VK_ERROR_INCOMPATIBLE_DRIVER)
        throw NoDeviceError(std::string("quatvk: no Vulkan driver is installed (vkCreateInstance: "
                                        "VK_ERROR_INCOMPATIBLE_DRIVER). ") +
                                kInstallHint,
                            r);
    QVK_CHECK(r);
    volkLoadInstanceOnly(instance);
    return instance;
}

}  // namespace

void Context::Impl::destroy(BatchObjects& o) {
    for (auto p : o.descriptorPools) dev.vkd.vkDestroyDescriptorPool(dev.device, p, nullptr);
    if (o.queries) dev.vkd.vkDestroyQueryPool(dev.device, o.queries, nullptr);
    if (o.fence) dev.vkd.vkDestroyFence(dev.device, o.fence, nullptr);
    for (auto sem : o.semaphores)
        if (sem) dev.vkd.vkDestroySemaphore(dev.device, sem, nullptr);
    if (o.pool) dev.vkd.vkDestroyCommandPool(dev.device, o.pool, nullptr);  // frees the command buffer
    if (o.transferPool) dev.vkd.vkDestroyCommandPool(dev.device, o.transferPool, nullptr);
    o = {};
}

Context::Impl::~Impl() {
    if (dev.device) {
        dev.vkd.vkDeviceWaitIdle(dev.device);
        for (auto& o : pools.freeBatchObjects) destroy(o);
        pools.freeBatchObjects.clear();
        for (auto& pool : pools.freeBuffers) pool.clear();
        for (auto& [key, k] : pools.kernels) {
            dev.vkd.vkDestroyPipeline(dev.device, k->pipeline, nullptr);
            dev.vkd.vkDestroyPipelineLayout(dev.device, k->layout, nullptr);
            dev.vkd.vkDestroyDescriptorSetLayout(dev.device, k->setLayout, nullptr);
        }
        pools.kernels.clear();
        if (dev.pipelineCache) dev.vkd.vkDestroyPipelineCache(dev.device, dev.pipelineCache, nullptr);
        dev.vkd.vkDestroyDevice(dev.device, nullptr);
    }
    if (dev.messenger) vkDestroyDebugUtilsMessengerEXT(dev.instance, dev.messenger, nullptr);
    if (dev.instance) vkDestroyInstance(dev.instance, nullptr);
}

std::vector<DeviceInfo> Context::enumerate() {
    initLoader();
    VkInstance instance = createInstance(false, nullptr);
    std::vector<DeviceInfo> out;
    try {
        for (auto& c : describeDevices(instance)) out.push_back(c.info);
    } catch (...) {
        vkDestroyInstance(instance, nullptr);
        throw;
    }
    vkDestroyInstance(instance, nullptr);
    return out;
}

Context::Context(ContextOptions options) : impl_(std::make_unique<Impl>()) {
    Impl& m = *impl_;
    m.options = std::move(options);
    if (envTrue("QUATVK_VALIDATION")) m.options.validation = true;
    // "auto": the best device (or QUATVK_DEVICE's) with the automatic policy.
    if (m.options.device.empty())
        if (const char* env = std::getenv("QUATVK_DEVICE"); env && std::string(env) == "auto")
            m.options.device = "auto";
    if (m.options.device == "auto") {
        m.options.device.clear();
        m.options.policy = DevicePolicy::automatic;
    }
    initLoader();

    VkDebugUtilsMessengerCreateInfoEXT mi{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
    mi.messageSeverity =
        VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT;
    mi.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                     VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    mi.pfnUserCallback = onDebugMessage;
    mi.pUserData = &m;
    m.dev.instance = createInstance(m.options.validation, &mi);
    if (m.options.validation) QVK_CHECK(vkCreateDebugUtilsMessengerEXT(m.dev.instance, &mi, nullptr, &m.dev.messenger));

    auto cands = describeDevices(m.dev.instance);
    std::string want = m.options.device;
    if (want.empty())
        if (const char* env = std::getenv("QUATVK_DEVICE"); env && std::string(env) != "auto") want = env;

    auto listing = [&] {
        std::ostringstream os;
        for (auto& c : cands)
            os << "\n  [" << c.info.index << "] " << c.info.name << " (" << c.info.type << ")"
               << (c.info.suitable ? "" : ": rejected, " + c.info.rejected);
        return os.str();
    };
    const Candidate* chosen = nullptr;
    if (!want.empty()) {
        bool numeric =
            std::all_of(want.begin(), want.end(), [](char ch) { return std::isdigit(static_cast<unsigned char>(ch)); });
        for (auto& c : cands) {
            bool match = numeric ? std::to_string(c.info.index) == want
                                 : lower(c.info.name).find(lower(want)) != std::string::npos;
            if (!match) continue;
            if (!c.info.suitable)
                throw NoDeviceError("quatvk: device '" + want + "' is not usable: " + c.info.rejected + listing(), 0);
            chosen = &c;
            break;
        }
        if (!chosen)
            throw NoDeviceError("quatvk: no Vulkan device matches '" + want + "' (index or name substring). Devices:" +
                                    (cands.empty() ? std::string(" none") : listing()),
                                0);
    } else {
        for (auto& c : cands)
            if (c.info.suitable) {
                VkPhysicalDeviceProperties pc, pb;
                vkGetPhysicalDeviceProperties(c.dev, &pc);
                if (chosen) vkGetPhysicalDeviceProperties(chosen->dev, &pb);
                if (!chosen || typeRank(pc.deviceType) > typeRank(pb.deviceType)) chosen = &c;
            }
        if (!chosen)
            throw NoDeviceError("quatvk: no usable Vulkan device." +
                                    (cands.empty() ? std::string(" The loader found none.") : " Devices:" + listing()) +
                                    "\n" + kInstallHint,
                                0);
    }
    m.dev.physical = chosen->dev;
    m.info = chosen->info;
    m.dev.queueFamily = chosen->family;
    vkGetPhysicalDeviceProperties(m.dev.physical, &m.dev.props);
    vkGetPhysicalDeviceMemoryProperties(m.dev.physical, &m.dev.memProps);
    {
        std::uint32_t nf = 0;
        vkGetPhysicalDeviceQueueFamilyProperties(m.dev.physical, &nf, nullptr);
        std::vector<VkQueueFamilyProperties> fams(nf);
        vkGetPhysicalDeviceQueueFamilyProperties(m.dev.physical, &nf, fams.data());
        m.dev.timestampValidBits = fams[m.dev.queueFamily].timestampValidBits;
    }

    float priority = 1.0f;
    VkDeviceQueueCreateInfo qi[2]{{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO},
                                  {VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO}};
    qi[0].queueFamilyIndex = m.dev.queueFamily;
    qi[0].queueCount = 1;
    qi[0].pQueuePriorities = &priority;
    VkPhysicalDeviceFeatures have{}, enable{};
    vkGetPhysicalDeviceFeatures(m.dev.physical, &have);
    enable.shaderInt64 = have.shaderInt64;  // the 64-bit stores of the fast kernels; no shader uses float64
    m.dev.shaderInt64 = have.shaderInt64;
    m.dev.direct = m.info.hostVisibleDeviceMemory && !m.options.forceStaging;
    m.tuning.trackTablesOnDevice = m.info.type != "cpu";
    // Zero-copy inputs on direct devices: VK_EXT_external_memory_host, where storage (texel)
    // buffers over host allocations are importable.
    std::vector<const char*> exts;
    // Scalar block layout: the element-wise fast kernels write 4 records at a time as u64vec4
    // at 16-byte offsets (shaders/io.glsl); devices without it run the plain kernels.
    VkPhysicalDeviceScalarBlockLayoutFeaturesEXT scalar{
        VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SCALAR_BLOCK_LAYOUT_FEATURES_EXT};
    if (hasDeviceExtension(m.dev.physical, VK_EXT_SCALAR_BLOCK_LAYOUT_EXTENSION_NAME)) {
        VkPhysicalDeviceFeatures2 f2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2, &scalar};
        vkGetPhysicalDeviceFeatures2(m.dev.physical, &f2);
        if (scalar.scalarBlockLayout) {
            exts.push_back(VK_EXT_SCALAR_BLOCK_LAYOUT_EXTENSION_NAME);
            m.dev.scalarBlockLayout = true;
        }
    }
    if (m.dev.direct && !m.options.noHostImport &&
        hasDeviceExtension(m.dev.physical, VK_EXT_EXTERNAL_MEMORY_HOST_EXTENSION_NAME)) {
        VkPhysicalDeviceExternalBufferInfo ebi{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_EXTERNAL_BUFFER_INFO};
        ebi.usage = vk::kImportUsage;
        ebi.handleType = VK_EXTERNAL_MEMORY_HANDLE_TYPE_HOST_ALLOCATION_BIT_EXT;
        VkExternalBufferProperties ebp{VK_STRUCTURE_TYPE_EXTERNAL_BUFFER_PROPERTIES};
        vkGetPhysicalDeviceExternalBufferProperties(m.dev.physical, &ebi, &ebp);
        const VkExternalMemoryProperties& em = ebp.externalMemoryProperties;
        VkPhysicalDeviceExternalMemoryHostPropertiesEXT hp{
            VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_EXTERNAL_MEMORY_HOST_PROPERTIES_EXT};
        VkPhysicalDeviceProperties2 hp2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, &hp};
        vkGetPhysicalDeviceProperties2(m.dev.physical, &hp2);
        const VkDeviceSize a = hp.minImportedHostPointerAlignment;
        // importHost rounds a range out to this alignment: the rounded range is mapped memory only
        // where the alignment is at most the page size (pages are mapped whole).
        if ((em.externalMemoryFeatures & VK_EXTERNAL_MEMORY_FEATURE_IMPORTABLE_BIT) &&
            (em.compatibleHandleTypes & VK_EXTERNAL_MEMORY_HANDLE_TYPE_HOST_ALLOCATION_BIT_EXT) && a &&
            (a & (a - 1)) == 0 && a <= hostPageSize()) {
            exts.push_back(VK_EXT_EXTERNAL_MEMORY_HOST_EXTENSION_NAME);
            m.dev.hostImport = true;
            m.dev.importAlignment = a;
        }
    }
    // Devices that stage: a queue on the dedicated transfer family, where there is one, for the
    // staging copies (docs/design/architecture.md, "Data path"). Untested on lavapipe (one family).
    const bool dedicatedTransfer = !m.dev.direct && m.info.transferQueueFamily >= 0;
    if (dedicatedTransfer) {
        qi[1].queueFamilyIndex = std::uint32_t(m.info.transferQueueFamily);
        qi[1].queueCount = 1;
        qi[1].pQueuePriorities = &priority;
    }
    VkDeviceCreateInfo di{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
    di.queueCreateInfoCount = dedicatedTransfer ? 2 : 1;
    di.pQueueCreateInfos = qi;
    di.pEnabledFeatures = &enable;
    if (m.dev.scalarBlockLayout)
        di.pNext = &scalar;  // scalar.scalarBlockLayout = VK_TRUE (queried above), nothing chained
    di.enabledExtensionCount = std::uint32_t(exts.size());
    di.ppEnabledExtensionNames = exts.empty() ? nullptr : exts.data();
    QVK_CHECK(vkCreateDevice(m.dev.physical, &di, nullptr, &m.dev.device));
    volkLoadDeviceTable(&m.dev.vkd, m.dev.device);
    m.dev.vkd.vkGetDeviceQueue(m.dev.device, m.dev.queueFamily, 0, &m.dev.queue);
    m.dev.transferQueue = m.dev.queue;
    m.dev.transferFamily = m.dev.queueFamily;
    if (dedicatedTransfer) {
        m.dev.transferFamily = std::uint32_t(m.info.transferQueueFamily);
        m.dev.vkd.vkGetDeviceQueue(m.dev.device, m.dev.transferFamily, 0, &m.dev.transferQueue);
        m.tuning.splitTransfers = true;
    }
    if (!m.dev.direct) m.tuning.pipelineDepth = Context::Impl::kStagingPipelineDepth;

    VkPipelineCacheCreateInfo ci{VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO};
    QVK_CHECK(m.dev.vkd.vkCreatePipelineCache(m.dev.device, &ci, nullptr, &m.dev.pipelineCache));

    const VkPhysicalDeviceLimits& L = m.dev.props.limits;
    m.tuning.limits.maxBindingBytes = L.maxStorageBufferRange;
    if (m.options.maxBindingBytes)
        m.tuning.limits.maxBindingBytes =
            std::min<std::uint64_t>(m.tuning.limits.maxBindingBytes, m.options.maxBindingBytes);
    m.tuning.limits.maxGroupsX = L.maxComputeWorkGroupCount[0];
    m.tuning.limits.offsetAlignment =
        std::max<std::uint64_t>(L.minStorageBufferOffsetAlignment, L.minTexelBufferOffsetAlignment);
    // One submit uses at most a quarter of the device-local heap, 1 GiB, and one allocation.
    std::uint64_t heap = m.info.deviceLocalBytes ? m.info.deviceLocalBytes : (1ull << 30);
    VkPhysicalDeviceMaintenance3Properties m3{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MAINTENANCE_3_PROPERTIES};
    VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, &m3};
    vkGetPhysicalDeviceProperties2(m.dev.physical, &p2);
    std::uint64_t budget = std::min<std::uint64_t>(heap / 4, 1ull << 30);
    if (m3.maxMemoryAllocationSize) budget = std::min<std::uint64_t>(budget, m3.maxMemoryAllocationSize);
    m.dev.maxAllocationBytes = m3.maxMemoryAllocationSize;
    if (m.options.maxBatchBytes) budget = std::min<std::uint64_t>(budget, m.options.maxBatchBytes);
    m.tuning.limits.maxBatchBytes = budget;
}

Context::~Context() = default;
Context::Context(Context&&) noexcept = default;
Context& Context::operator=(Context&&) noexcept = default;

const DeviceInfo& Context::device() const { return impl_->info; }
bool Context::directMapping() const { return impl_->dev.direct; }
bool Context::usable() const { return !impl_->dev.lost; }
std::uint64_t Context::validationErrors() const { return impl_->counters.errors; }
std::uint64_t Context::validationWarnings() const { return impl_->counters.warnings; }
double Context::lastDeviceTimeNs() const { return impl_->stats().deviceNs; }
std::uint64_t Context::lastSubmits() const { return impl_->stats().submits; }
std::uint64_t Context::lastDispatches() const { return impl_->stats().dispatches; }
CallPath Context::lastPath() const { return impl_->stats().path; }
InputFlag Context::lastInputFlag() const { return impl_->stats().input; }
DevicePolicy Context::policy() const { return impl_->options.policy; }
Context::PathCounts Context::pathCounts() const {
    return {impl_->counters.deviceCalls.load(), impl_->counters.hostCalls.load()};
}

}  // namespace quatvk
