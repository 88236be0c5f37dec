// The automatic device policy (see policy.hpp and docs/auto_policy.md).
#include "hostpath/policy.hpp"

#include <limits>

#include "vk/vk.hpp"

namespace quatvk::hostpath {

std::uint64_t builtinCrossover(Op op, std::string_view type) {
    constexpr std::uint64_t kNever = std::numeric_limits<std::uint64_t>::max();
    if (type == "cpu") {
        // A CPU device (lavapipe, llvmpipe) runs the kernels on the same cores as the host path:
        // measured per call, paired (docs/auto_policy.md), the host path is as fast or faster at
        // every size for these operations.
        (void)op;
        return kNever;
    }
    // Other devices: not measured on real hardware yet; a dispatch costs tens of microseconds
    // and the host path moves ~100 M items/s, so below this many items the host is assumed to win.
    return std::uint64_t(1) << 16;
}

bool onHost(Context::Impl& ctx, Op op, std::size_t n) {
    if (ctx.options.policy != DevicePolicy::automatic || n == 0) return false;  // (the device path records itself)
    const std::uint64_t from = ctx.options.autoCrossover ? ctx.options.autoCrossover : builtinCrossover(op, ctx.info.type);
    if (n >= from) return false;
    if (ctx.lost)  // as on the device path: a lost Context refuses every operation
        throw DeviceLostError("quatvk: the Vulkan device of this Context was lost earlier (Context::usable() is false); "
                              "create a new Context", VK_ERROR_DEVICE_LOST);
    ctx.beginCall();
    --ctx.deviceCalls;
    ++ctx.hostCalls;
    ctx.stats().path = CallPath::host;
    return true;
}

}  // namespace quatvk::hostpath
