// Test hook (internal, not installed): injected Vulkan failures. Swaps entries of one Context's
// own device table (Context::Impl::vkd) for wrappers that return `result` instead of calling the
// driver, so that tests can show how the library reports a lost device or exhausted device
// memory (DeviceLostError / OutOfMemoryError, Context::usable()) without a broken driver.
// One injection at a time per process; clear() restores the driver's functions.
#pragma once

#include <volk.h>

#include "quatvk/context.hpp"

namespace quatvk::vk::fault {

enum class Site {
    submit,    ///< vkQueueSubmit
    allocate,  ///< vkAllocateMemory
    wait,      ///< vkWaitForFences (the submitted work still runs; the wait reports the failure)
};

/// The next `count` calls at `site` on ctx's device (after `skip` calls that go through) return
/// `result`; count < 0: every call until clear().
void inject(Context& ctx, Site site, VkResult result, int skip = 0, int count = 1);
/// Restores the driver's functions in ctx's device table.
void clear(Context& ctx);
/// Calls that failed by injection since the last inject().
int injected();

}  // namespace quatvk::vk::fault
