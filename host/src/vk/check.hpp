// The check macros of the Vulkan layer: every VkResult that is not VK_SUCCESS becomes the
// matching quatvk exception (VulkanError, DeviceLostError, OutOfMemoryError) naming the call and
// the source location. Internal.
#pragma once

#include <volk.h>

#include "quatvk/errors.hpp"

namespace quatvk::vk {

/// Throws the VulkanError subclass that matches `r`, naming the call and the source location.
[[noreturn]] void fail(VkResult r, const char* call, const char* file, int line);
const char* resultName(VkResult r);

#define QVK_CHECK(call)                                                                  \
    do {                                                                                 \
        VkResult qvk_r_ = (call);                                                        \
        if (qvk_r_ != VK_SUCCESS) ::quatvk::vk::fail(qvk_r_, #call, __FILE__, __LINE__); \
    } while (0)

/// QVK_CHECK for calls on a Context's device: a VK_ERROR_DEVICE_LOST also marks the Context
/// lost (Context::usable() false; later operations throw DeviceLostError at once).
#define QVK_CHECK_ON(impl, call)                                        \
    do {                                                                \
        VkResult qvk_r_ = (call);                                       \
        if (qvk_r_ != VK_SUCCESS) {                                     \
            if (qvk_r_ == VK_ERROR_DEVICE_LOST) (impl).dev.lost = true; \
            ::quatvk::vk::fail(qvk_r_, #call, __FILE__, __LINE__);      \
        }                                                               \
    } while (0)

}  // namespace quatvk::vk
