// The automatic device policy (ContextOptions::policy): which element-wise calls stay on the
// host. Internal.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "catalog/catalog.hpp"
#include "quatvk/context.hpp"

namespace quatvk::hostpath {

/// The element-wise operations (one per row of catalog/elementwise.def).
using Op = catalog::Op;

/// Items from which `op` runs on a device of `type` (DeviceInfo::type) under the automatic policy;
/// below it the host path runs. docs/design/auto_policy.md says where each value comes from.
std::uint64_t builtinCrossover(Op op, std::string_view type);

/// Whether a call of n items of `op` runs on the host under the Context's policy; if so, starts
/// the call's statistics with CallPath::host (the device path records CallPath::device itself).
bool onHost(Context::Impl& ctx, Op op, std::size_t n);

}  // namespace quatvk::hostpath
