// Memory-type choice, a pure function of the device's memory properties (tested with fake sets).
#pragma once

#include <vulkan/vulkan_core.h>

#include <cstdint>

namespace quatvk::vk {

/// Index of the memory type allowed by `typeBits` that has all `required` flags, the most of the
/// `preferred` and the fewest of the `avoided` flags (ties: lowest index); -1 if none.
int pickMemoryType(const VkPhysicalDeviceMemoryProperties& props, std::uint32_t typeBits,
                   VkMemoryPropertyFlags required, VkMemoryPropertyFlags preferred, VkMemoryPropertyFlags avoided);

/// True where the device's buffers can live in host-visible device-local memory with no staging:
/// CPU and integrated devices (unified memory) that expose such a type. Discrete GPUs stage
/// (their host-visible device-local window is small or slow to read).
bool chooseDirectMapping(const VkPhysicalDeviceMemoryProperties& props, VkPhysicalDeviceType type);

/// Size of the largest device-local heap.
std::uint64_t largestDeviceLocalHeap(const VkPhysicalDeviceMemoryProperties& props);

}  // namespace quatvk::vk
