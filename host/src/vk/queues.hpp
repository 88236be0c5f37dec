// Queue-family choice, a pure function of the device's queue families (tested with fake lists).
#pragma once

#include <vulkan/vulkan_core.h>

#include <cstdint>
#include <span>

namespace quatvk::vk {

struct QueueFamilies {
    int compute = -1;  ///< the family of the compute queue (-1: none; the device is unusable)
    /// A dedicated transfer family (TRANSFER without GRAPHICS or COMPUTE: a copy engine), or -1:
    /// staging copies then run on the compute queue.
    int transfer = -1;
};

/// Compute: the first family with COMPUTE, preferring one with timestamps. Transfer: the first
/// family with at least one queue whose flags have TRANSFER and neither GRAPHICS nor COMPUTE
/// (families that have GRAPHICS or COMPUTE always support transfers too, but they are not the copy
/// engine; video and sparse-only families are skipped).
QueueFamilies chooseQueueFamilies(std::span<const VkQueueFamilyProperties> families);

}  // namespace quatvk::vk
