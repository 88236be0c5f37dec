// The data movement of a batch (see io.hpp).
#include "vk/io.hpp"

#include <algorithm>
#include <cstring>

#include "vk/vk.hpp"

namespace quatvk::vk {
namespace {

VkDeviceSize ceil16(VkDeviceSize v) { return (v + 15) / 16 * 16; }

void flush(Context::Impl& c, const Buffer& b) {
    if (b.coherent) return;
    VkMappedMemoryRange r{VK_STRUCTURE_TYPE_MAPPED_MEMORY_RANGE, nullptr, b.memory, 0, VK_WHOLE_SIZE};
    QVK_CHECK_ON(c, c.dev.vkd.vkFlushMappedMemoryRanges(c.dev.device, 1, &r));
}

void invalidate(Context::Impl& c, const Buffer& b) {
    if (b.coherent) return;
    VkMappedMemoryRange r{VK_STRUCTURE_TYPE_MAPPED_MEMORY_RANGE, nullptr, b.memory, 0, VK_WHOLE_SIZE};
    QVK_CHECK_ON(c, c.dev.vkd.vkInvalidateMappedMemoryRanges(c.dev.device, 1, &r));
}

}  // namespace

std::uint64_t texelViewBytes(const Context::Impl& ctx) {
    return std::uint64_t(ctx.dev.props.limits.maxTexelBufferElements) * 16;
}

PlanLimits limits(const Context::Impl& ctx, Binding binding) {
    PlanLimits L = ctx.tuning.limits;
    const std::uint64_t texel = texelViewBytes(ctx);
    switch (binding) {
        case Binding::storage: break;
        case Binding::texel: L.maxBindingBytes = std::min(L.maxBindingBytes, texel); break;
        case Binding::texelOnly:
            // Views reach 16 bytes past the data (the last, partial texel): keep that within the limit.
            L.maxBindingBytes = texel - 16;
            if (ctx.options.maxBindingBytes)
                L.maxBindingBytes = std::min<std::uint64_t>(L.maxBindingBytes, ctx.options.maxBindingBytes);
            break;
    }
    return L;
}

Slots::~Slots() {
    for (auto& s : slots_) owner_->recycleBuffer(std::move(s.buffer));  // paged in already: the next call reuses them
}

std::size_t Slots::bytes() const {
    std::size_t n = 0;
    for (const auto& s : slots_) n += s.buffer ? std::size_t(s.buffer->size) : 0;
    return n;
}

Io::Io(Context::Impl& ctx, Slots* slots) : ctx_(ctx), slots_(ctx.dev.direct ? slots : nullptr) {
    if (slots_)
        for (auto& s : slots_->slots_) s.used = false;
}

Io::~Io() {
    for (auto& b : owned_) ctx_.recycleBuffer(std::move(b));  // imports are destroyed
}

Buffer& Io::take(std::unique_ptr<Buffer> b) {
    owned_.push_back(std::move(b));
    return *owned_.back();
}

Slots::Slot& Io::slot(VkDeviceSize bytes, bool texel) {
    auto& all = slots_->slots_;
    // A free slot of at least `bytes` (the smallest that fits), else the largest free one grown,
    // else a new one.
    Slots::Slot* best = nullptr;
    for (auto& s : all)
        if (!s.used && s.buffer && s.buffer->size >= bytes && (!texel || s.buffer->view) &&
            (!best || s.buffer->size < best->buffer->size))
            best = &s;
    if (!best) {
        for (auto& s : all)
            if (!s.used && (!best || (s.buffer ? s.buffer->size : 0) > (best->buffer ? best->buffer->size : 0)))
                best = &s;
        if (!best) best = &all.emplace_back();
        ctx_.recycleBuffer(std::move(best->buffer));  // back to the Context's free list
        // Round up (1/8 spare) so that slowly growing calls do not reallocate every time.
        VkDeviceSize want = std::max<VkDeviceSize>(bytes + bytes / 8, 256);
        want = (want + 255) / 256 * 256;
        if (texel)  // the buffer's whole texel view stays within maxTexelBufferElements (inputs are planned so)
            want = std::max<VkDeviceSize>(bytes, std::min<VkDeviceSize>(want, texelViewBytes(ctx_)));
        best->buffer = ctx_.acquireBuffer(want, Context::Impl::Mem::device, texel);
    }
    best->used = true;
    best->src = nullptr;
    return *best;
}

Buffer& Io::in(const void* src, VkDeviceSize bytes, bool texel, bool stable) {
    if (sealed_) throw Error("quatvk internal: an input after the first dispatch of a batch");
    // The same bytes already in a slot (an earlier batch or pass of this call): nothing to copy.
    if (slots_ && stable)
        for (auto& s : slots_->slots_)
            if (!s.used && s.buffer && s.call == slots_->call_ && s.src == src && s.bytes == bytes &&
                (!texel || s.buffer->view)) {
                s.used = true;
                return *s.buffer;
            }
    Buffer& dev = in(bytes, texel, [&](void* p) { std::memcpy(p, src, bytes); });
    if (slots_ && stable)  // remember what the slot now holds, for the next pass of this call
        for (auto& s : slots_->slots_)
            if (s.buffer.get() == &dev) s.src = src;
    return dev;
}

Buffer& Io::in(VkDeviceSize bytes, bool texel, const std::function<void(void*)>& write) {
    if (sealed_) throw Error("quatvk internal: an input after the first dispatch of a batch");
    Buffer* dev = nullptr;
    Buffer* target = nullptr;
    if (slots_) {
        // Texel data: room for a view over the last, partial texel as well.
        Slots::Slot& s = slot(texel ? ceil16(bytes) : bytes, texel);
        s.src = nullptr;  // generated (or a caller's copy: in(src, ...) records src after)
        s.bytes = bytes;
        s.call = slots_->call_;
        dev = target = s.buffer.get();
    } else {
        dev = target = &take(ctx_.acquireBuffer(texel ? ceil16(bytes) : bytes, Context::Impl::Mem::device, texel));
        if (!ctx_.dev.direct) {
            target = &take(ctx_.acquireBuffer(bytes, Context::Impl::Mem::upload, false));
            uploads_.push_back({target, dev, bytes});
        }
    }
    if (bytes) write(target->mapped);
    flush(ctx_, *target);
    return *dev;
}

const Buffer* Io::import(const void* src, VkDeviceSize bytes, VkDeviceSize align, VkDeviceSize& offset) {
    if (sealed_) throw Error("quatvk internal: an import after the first dispatch of a batch");
    auto b = ctx_.importHost(src, bytes, align, offset);
    if (!b) return nullptr;
    return &take(std::move(b));
}

const Buffer* Io::importOutput(void* dst, VkDeviceSize bytes, VkDeviceSize align, VkDeviceSize& offset) {
    if (sealed_) throw Error("quatvk internal: an import after the first dispatch of a batch");
    auto b = ctx_.importHost(dst, bytes, align, offset, true);
    if (!b) return nullptr;
    return &take(std::move(b));
}

Io::Input Io::caller(const void* src, VkDeviceSize bytes, bool texel, VkDeviceSize align) {
    VkDeviceSize offset = 0;
    if (ctx_.dev.direct)
        if (const Buffer* b = import(src, bytes, align, offset)) return {b, offset};
    return {&in(src, bytes, texel, true), 0};
}

Buffer& Io::out(VkDeviceSize bytes, void* dst) {
    Buffer* dev;
    Buffer* staging = nullptr;
    if (slots_) {
        dev = slot(bytes, false).buffer.get();
    } else {
        dev = &take(ctx_.acquireBuffer(bytes, Context::Impl::Mem::device, false));
        if (!ctx_.dev.direct) staging = &take(ctx_.acquireBuffer(bytes, Context::Impl::Mem::readback, false));
    }
    readbacks_.push_back({dev, staging, dst, bytes});
    return *dev;
}

const void* Io::result(const Buffer& out) const {
    for (const Readback& r : readbacks_)
        if (r.device == &out) return (r.staging ? r.staging : r.device)->mapped;
    throw Error("quatvk internal: result() of a buffer that is not an output of this batch");
}

Buffer& Io::scratch(VkDeviceSize bytes) { return take(ctx_.acquireBuffer(bytes, Context::Impl::Mem::device, false)); }

bool Io::recordUploads(VkCommandBuffer cmd) {
    sealed_ = true;
    for (const Copy& c : uploads_) {
        VkBufferCopy region{0, 0, c.bytes ? c.bytes : 16};
        ctx_.dev.vkd.vkCmdCopyBuffer(cmd, c.staging->buffer, c.device->buffer, 1, &region);
    }
    return !uploads_.empty();
}

bool Io::recordReadbacks(VkCommandBuffer cmd) {
    bool any = false;
    for (const Readback& r : readbacks_)
        if (r.staging) {
            VkBufferCopy region{0, 0, r.bytes ? r.bytes : 16};
            ctx_.dev.vkd.vkCmdCopyBuffer(cmd, r.device->buffer, r.staging->buffer, 1, &region);
            any = true;
        }
    return any;
}

void Io::readBack() {
    for (const Readback& r : readbacks_) {
        const Buffer* src = r.staging ? r.staging : r.device;
        invalidate(ctx_, *src);
        if (r.dst && r.bytes) std::memcpy(r.dst, src->mapped, r.bytes);
    }
}

}  // namespace quatvk::vk
