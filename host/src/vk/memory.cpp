#include "vk/memory.hpp"

#include <bit>

namespace quatvk::vk {

int pickMemoryType(const VkPhysicalDeviceMemoryProperties& props, std::uint32_t typeBits,
                   VkMemoryPropertyFlags required, VkMemoryPropertyFlags preferred, VkMemoryPropertyFlags avoided) {
    int best = -1, bestScore = 0;
    for (std::uint32_t i = 0; i < props.memoryTypeCount; ++i) {
        if (!(typeBits & (1u << i))) continue;
        VkMemoryPropertyFlags f = props.memoryTypes[i].propertyFlags;
        if ((f & required) != required) continue;
        // Preferred flags weigh more than avoided ones; each flag counts once.
        int score = 2 * std::popcount(f & preferred) - std::popcount(f & avoided) + 64;
        if (best < 0 || score > bestScore) {
            best = int(i);
            bestScore = score;
        }
    }
    return best;
}

std::uint64_t largestDeviceLocalHeap(const VkPhysicalDeviceMemoryProperties& props) {
    std::uint64_t best = 0;
    for (std::uint32_t i = 0; i < props.memoryHeapCount; ++i)
        if ((props.memoryHeaps[i].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT) && props.memoryHeaps[i].size > best)
            best = props.memoryHeaps[i].size;
    return best;
}

bool chooseDirectMapping(const VkPhysicalDeviceMemoryProperties& props, VkPhysicalDeviceType type) {
    if (type != VK_PHYSICAL_DEVICE_TYPE_CPU && type != VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU) return false;
    const VkMemoryPropertyFlags want = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT | VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT;
    return pickMemoryType(props, ~0u, want, 0, 0) >= 0;
}

}  // namespace quatvk::vk
