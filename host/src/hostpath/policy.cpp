// The automatic device policy (see policy.hpp and docs/design/auto_policy.md).
#include "hostpath/policy.hpp"

#include "vk/vk.hpp"

namespace quatvk::hostpath {

std::uint64_t builtinCrossover(Op op, std::string_view type) {
    if (type == "cpu") {
        // A CPU device (lavapipe, llvmpipe) runs the kernels on the same cores as the host path.
        // Measured per call, paired (docs/design/auto_policy.md: 2-core VM, Mesa 22.3 lavapipe, sizes
        // 1 .. 2^22): the first size from which the device won at every larger size, between the
        // two measured sizes around it; never where the host won at the largest size too. The
        // values are the cpuCrossover column of catalog/elementwise.def.
        return op < Op::count_ ? catalog::entry(op).cpuCrossover : catalog::kNever;
    }
    // Other devices: not measured on real hardware yet. A dispatch costs tens of microseconds and
    // the host path moves tens of millions of items a second, so below 2^16 items the host is
    // taken to win (an estimate; ContextOptions::autoCrossover overrides it).
    return std::uint64_t(1) << 16;
}

bool onHost(Context::Impl& ctx, Op op, std::size_t n) {
    if (ctx.options.policy != DevicePolicy::automatic || n == 0) return false;  // (the device path records itself)
    const std::uint64_t from =
        ctx.options.autoCrossover ? ctx.options.autoCrossover : builtinCrossover(op, ctx.info.type);
    if (n >= from) return false;
    if (ctx.dev.lost)  // as on the device path: a lost Context refuses every operation
        throw DeviceLostError(
            "quatvk: the Vulkan device of this Context was lost earlier (Context::usable() is false); "
            "create a new Context",
            VK_ERROR_DEVICE_LOST);
    ctx.beginCall();
    --ctx.counters.deviceCalls;
    ++ctx.counters.hostCalls;
    ctx.stats().path = CallPath::host;
    return true;
}

}  // namespace quatvk::hostpath
