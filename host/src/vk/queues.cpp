#include "vk/queues.hpp"

namespace quatvk::vk {

QueueFamilies chooseQueueFamilies(std::span<const VkQueueFamilyProperties> families) {
    QueueFamilies q;
    for (std::size_t f = 0; f < families.size(); ++f) {
        const VkQueueFamilyProperties& p = families[f];
        if (p.queueCount == 0) continue;
        if (p.queueFlags & VK_QUEUE_COMPUTE_BIT) {
            if (q.compute < 0 || (p.timestampValidBits && !families[std::size_t(q.compute)].timestampValidBits))
                q.compute = int(f);
        } else if ((p.queueFlags & VK_QUEUE_TRANSFER_BIT) && !(p.queueFlags & VK_QUEUE_GRAPHICS_BIT) &&
                   q.transfer < 0) {
            q.transfer = int(f);
        }
    }
    return q;
}

}  // namespace quatvk::vk
