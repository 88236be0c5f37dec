// Injected Vulkan failures for tests (see fault.hpp).
#include "vk/fault.hpp"

#include <atomic>
#include <mutex>

#include "vk/vk.hpp"

namespace quatvk::vk::fault {
namespace {

struct State {
    std::mutex mutex;
    Context::Impl* ctx = nullptr;
    Site site = Site::submit;
    VkResult result = VK_SUCCESS;
    int skip = 0, count = 0;
    PFN_vkQueueSubmit submit = nullptr;
    PFN_vkAllocateMemory allocate = nullptr;
    PFN_vkWaitForFences wait = nullptr;
};
State& state() {
    static State s;
    return s;
}
std::atomic<int> g_injected{0};

/// Whether this call fails (and with what).
bool take(Site site, VkResult& r) {
    State& s = state();
    std::lock_guard lock(s.mutex);
    if (s.site != site || s.count == 0) return false;
    if (s.skip > 0) {
        --s.skip;
        return false;
    }
    if (s.count > 0) --s.count;
    r = s.result;
    ++g_injected;
    return true;
}

VKAPI_ATTR VkResult VKAPI_CALL submitHook(VkQueue q, uint32_t n, const VkSubmitInfo* si, VkFence f) {
    VkResult r;
    if (take(Site::submit, r)) return r;
    return state().submit(q, n, si, f);
}
VKAPI_ATTR VkResult VKAPI_CALL allocateHook(VkDevice d, const VkMemoryAllocateInfo* ai, const VkAllocationCallbacks* cb,
                                            VkDeviceMemory* m) {
    VkResult r;
    if (take(Site::allocate, r)) return r;
    return state().allocate(d, ai, cb, m);
}
VKAPI_ATTR VkResult VKAPI_CALL waitHook(VkDevice d, uint32_t n, const VkFence* f, VkBool32 all, uint64_t timeout) {
    VkResult r;
    if (take(Site::wait, r)) return r;
    return state().wait(d, n, f, all, timeout);
}

}  // namespace

void inject(Context& ctx, Site site, VkResult result, int skip, int count) {
    clear(ctx);
    State& s = state();
    Context::Impl& m = detail::implOf(ctx);
    std::lock_guard lock(s.mutex);
    s.ctx = &m;
    s.site = site;
    s.result = result;
    s.skip = skip;
    s.count = count;
    g_injected = 0;
    s.submit = m.dev.vkd.vkQueueSubmit;
    s.allocate = m.dev.vkd.vkAllocateMemory;
    s.wait = m.dev.vkd.vkWaitForFences;
    m.dev.vkd.vkQueueSubmit = submitHook;
    m.dev.vkd.vkAllocateMemory = allocateHook;
    m.dev.vkd.vkWaitForFences = waitHook;
}

void clear(Context& ctx) {
    State& s = state();
    std::lock_guard lock(s.mutex);
    if (s.ctx != &detail::implOf(ctx)) return;
    detail::implOf(ctx).dev.vkd.vkQueueSubmit = s.submit;
    detail::implOf(ctx).dev.vkd.vkAllocateMemory = s.allocate;
    detail::implOf(ctx).dev.vkd.vkWaitForFences = s.wait;
    s.ctx = nullptr;
    s.count = 0;
}

int injected() { return g_injected; }

}  // namespace quatvk::vk::fault
