// Data movement of one batch: the caller's memory imported or copied, inputs and outputs in
// buffers reused across batches and calls (Slots), staging copies on devices without direct
// mapping, readback, flush and invalidate, and the sizing rules of texel views. The operations
// under host/src/ops/ move data only through this class (they never call Vulkan). Internal.
#pragma once

#include <volk.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "quatvk/context.hpp"
#include "vk/plan.hpp"

namespace quatvk::vk {

struct Buffer;

/// Bytes one whole-buffer RGBA32F texel view may cover (maxTexelBufferElements * 16). The only
/// place that reads maxTexelBufferElements.
std::uint64_t texelViewBytes(const Context::Impl& ctx);

/// How a kernel binds its per-item streams, for the planners' limits.
enum class Binding {
    storage,    ///< storage buffers only: maxStorageBufferRange
    texel,      ///< texel views and storage buffers of the same bytes: both limits
    texelOnly,  ///< texel views only, reaching up to 16 bytes past the data: maxTexelBufferElements alone
};

/// The planner limits of the Context for streams bound as `binding`.
PlanLimits limits(const Context::Impl& ctx, Binding binding);

/// Device buffers kept from batch to batch and call to call (used on direct-mapped devices only;
/// with staging, each batch gets its own from the Context's free list). Reusing memory matters on
/// lavapipe, where the first touch of fresh memory (a page fault per 4 KiB in a virtual machine)
/// costs more than the kernel. An input slot remembers what it holds (source pointer and size,
/// within one call), so that a second pass over the same data in the same call copies nothing.
/// Holds the Context::Impl, which a move of the Context does not change. Destroy before the
/// Context; one thread at a time.
class Slots {
public:
    explicit Slots(Context::Impl& owner) : owner_(&owner) {}
    ~Slots();  ///< the buffers go back to the Context's free list
    Slots(const Slots&) = delete;
    Slots& operator=(const Slots&) = delete;

    Context::Impl& owner() const { return *owner_; }
    /// Marks every slot's contents stale: call as each operation starts (the caller's memory
    /// may have changed since the last call).
    void beginCall() { ++call_; }
    /// Device memory held, in bytes.
    std::size_t bytes() const;

private:
    friend class Io;
    struct Slot {
        std::unique_ptr<Buffer> buffer;
        const void* src = nullptr;  ///< contents: [src, src + bytes) as of call `call`
        std::uint64_t bytes = 0, call = 0;
        bool used = false;  ///< taken in the current batch
    };
    Context::Impl* owner_;
    std::vector<Slot> slots_;
    std::uint64_t call_ = 1;
};

/// The data movement of one vk::Batch (each Batch owns one: Batch::io()). Direct-mapped device:
/// inputs are written into mapped memory (the Slots' buffers where given, else fresh ones from
/// the free list), outputs read from it after the wait. Otherwise: device-local buffers with
/// upload and readback staging buffers, copied on the device. Buffers taken here live until the
/// batch ends (imports are destroyed then; the rest go back to the free list or stay in the
/// Slots).
class Io {
public:
    Io(Context::Impl& ctx, Slots* slots);
    ~Io();
    Io(const Io&) = delete;
    Io& operator=(const Io&) = delete;

    /// A device buffer holding a copy of host bytes [src, src + bytes). texel: the buffer gets a
    /// whole-buffer texel view and room for a view over the last, partial texel. stable: src is
    /// the caller's input, unchanged during the call, so that a slot that already holds these
    /// bytes (an earlier batch or pass of this call) is used with no copy; otherwise host scratch
    /// whose address may come back with other contents.
    Buffer& in(const void* src, VkDeviceSize bytes, bool texel, bool stable = false);

    /// A device buffer of `bytes` input bytes that write(p) produces in place: p points at the
    /// mapped memory the device reads (a slot, a fresh buffer or, with staging, the upload buffer),
    /// so that no host copy of a generated input is made and copied. write fills all `bytes`.
    Buffer& in(VkDeviceSize bytes, bool texel, const std::function<void(void*)>& write);

    /// A stream of the caller's input (unchanged until the batch finishes), bound at `offset` plus
    /// offsets aligned to `align`: the caller's own pages where the device can import them (no
    /// copy), else a copy as in(src, bytes, texel, true) at offset 0.
    struct Input {
        const Buffer* buffer;
        VkDeviceSize offset;
    };
    Input caller(const void* src, VkDeviceSize bytes, bool texel, VkDeviceSize align);

    /// The caller's range imported with no copy (Context::Impl::importHost), or nullptr where it
    /// cannot be (then copy it); `offset`: the byte offset of src in the buffer.
    const Buffer* import(const void* src, VkDeviceSize bytes, VkDeviceSize align, VkDeviceSize& offset);
    /// The caller's output range [dst, dst + bytes) imported for the kernels to write in place (the
    /// memory is host-coherent, so the results are there after the wait), or nullptr where it
    /// cannot be (then use out()).
    const Buffer* importOutput(void* dst, VkDeviceSize bytes, VkDeviceSize align, VkDeviceSize& offset);

    /// A device buffer for results, copied to `dst` when the batch finishes; dst == nullptr: kept
    /// on the host side instead, readable with result() after the batch finished.
    Buffer& out(VkDeviceSize bytes, void* dst = nullptr);
    /// The host copy of an out(bytes, nullptr) buffer after the batch finished (valid until the
    /// batch is destroyed).
    const void* result(const Buffer& out) const;

    /// A device buffer that never leaves the device.
    Buffer& scratch(VkDeviceSize bytes);

    // Called by the Batch: staging copies and the first barrier's inputs (before the first
    // dispatch), readback copies (after the last), host copies (after the wait).
    bool recordUploads(VkCommandBuffer cmd);  ///< whether there were any
    bool recordReadbacks(VkCommandBuffer cmd);
    void readBack();

private:
    Buffer& take(std::unique_ptr<Buffer> b);
    Slots::Slot& slot(VkDeviceSize bytes, bool texel);

    Context::Impl& ctx_;
    Slots* slots_;  ///< nullptr: fresh buffers (also on devices with staging)
    std::vector<std::unique_ptr<Buffer>> owned_;
    struct Copy {
        Buffer* staging;
        Buffer* device;
        VkDeviceSize bytes;
    };
    std::vector<Copy> uploads_;
    struct Readback {
        Buffer* device;
        Buffer* staging;  ///< nullptr: read the device buffer itself (direct mapping)
        void* dst;        ///< nullptr: kept for result()
        VkDeviceSize bytes;
    };
    std::vector<Readback> readbacks_;
    bool sealed_ = false;  ///< the first dispatch was recorded: no more inputs
};

}  // namespace quatvk::vk
