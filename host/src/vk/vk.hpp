// The internal Vulkan layer, all of it (an umbrella include): check macros (check.hpp), buffers
// (buffer.hpp), kernels (kernel.hpp), the Context implementation (context.hpp), batches
// (batch.hpp), data movement (io.hpp) and the planners (plan.hpp). Only files under host/src
// (and the tests) include it.
#pragma once

#include "vk/batch.hpp"
#include "vk/buffer.hpp"
#include "vk/check.hpp"
#include "vk/context.hpp"
#include "vk/io.hpp"
#include "vk/kernel.hpp"
#include "vk/memory.hpp"
#include "vk/plan.hpp"
#include "vk/queues.hpp"
