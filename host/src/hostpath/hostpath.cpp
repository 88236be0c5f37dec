// The host path of the `auto` device policy (see hostpath.hpp).
#include "hostpath/hostpath.hpp"

#include "common/parallel.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/pose.hpp"

namespace quatvk::hostpath {
namespace {

/// Slice i0..i1 of a per-item span, or the whole span where it holds one element for all items.
template <class T> std::span<T> part(std::span<T> s, std::size_t n, std::size_t i0, std::size_t i1) {
    return s.size() == n ? s.subspan(i0, i1 - i0) : s;
}

/// f(slices...) over [0, n) on the cores. Size errors are the cpu:: call's own (checked once,
/// on the whole spans, before any thread starts: the slices always agree).
template <class F> void slices(std::size_t n, F&& f) {
    detail::parallelFor(n, kParallelFrom, [&](std::size_t i0, std::size_t i1) { f(i0, i1); });
}

}  // namespace

#define QVK_HOST_UNARY(name, In, Out)                                                                                 \
    void name(std::span<const In> in, std::span<Out> out) {                                                           \
        if (out.size() != in.size() || in.size() < kParallelFrom) return cpu::name<float>(in, out);                   \
        slices(in.size(),                                                                                             \
               [&](std::size_t a, std::size_t b) { cpu::name<float>(in.subspan(a, b - a), out.subspan(a, b - a)); }); \
    }

// The unary rows of the catalog (the host reduces large angles exactly itself); the other forms below.
#define QVK_HOST_unary(name, In, Out) QVK_HOST_UNARY(name, In, Out)
#define QVK_HOST_unary_angles(name, In, Out) QVK_HOST_UNARY(name, In, Out)
#define QVK_HOST_multiply(name, In, Out)
#define QVK_HOST_rotate(name, In, Out)
#define QVK_HOST_to_euler(name, In, Out)
#define QVK_HOST_from_euler(name, In, Out)
#define QVK_ELEMENTWISE(ID, api, snake, form, In, In2, Out, ...) QVK_HOST_##form(api, In, Out)
#include "catalog/elementwise.def"
#undef QVK_HOST_unary
#undef QVK_HOST_unary_angles
#undef QVK_HOST_multiply
#undef QVK_HOST_rotate
#undef QVK_HOST_to_euler
#undef QVK_HOST_from_euler
#undef QVK_HOST_UNARY

void multiply(std::span<const Quat> a, std::span<const Quat> b, std::span<Quat> out) {
    const std::size_t n = out.size();
    const bool sizesOk = (a.size() == n || a.size() == 1) && (b.size() == n || b.size() == 1);
    if (!sizesOk || n < kParallelFrom) return cpu::multiply<float>(a, b, out);
    slices(n, [&](std::size_t i0, std::size_t i1) {
        cpu::multiply<float>(part(a, n, i0, i1), part(b, n, i0, i1), out.subspan(i0, i1 - i0));
    });
}

void rotate(std::span<const Quat> q, std::span<const Vec3> p, std::span<Vec3> out) {
    const std::size_t n = p.size();
    if (out.size() != n || !(q.size() == n || q.size() == 1) || n < kParallelFrom) return cpu::rotate<float>(q, p, out);
    slices(n, [&](std::size_t i0, std::size_t i1) {
        cpu::rotate<float>(part(q, n, i0, i1), p.subspan(i0, i1 - i0), out.subspan(i0, i1 - i0));
    });
}

void toEuler(std::span<const Quat> q, EulerSeq seq, std::span<Vec3> angles, std::span<std::uint8_t> gimbal) {
    const std::size_t n = q.size();
    if (angles.size() != n || !(gimbal.empty() || gimbal.size() == n) || n < kParallelFrom)
        return cpu::toEuler<float>(q, seq, angles, gimbal);
    cpu::toEuler<float>(q.first(0), seq, angles.first(0), {});  // a bad sequence throws here, once
    slices(n, [&](std::size_t i0, std::size_t i1) {
        cpu::toEuler<float>(q.subspan(i0, i1 - i0), seq, angles.subspan(i0, i1 - i0),
                            gimbal.empty() ? gimbal : gimbal.subspan(i0, i1 - i0));
    });
}

void fromEuler(std::span<const Vec3> angles, EulerSeq seq, std::span<Quat> out) {
    const std::size_t n = angles.size();
    if (out.size() != n || n < kParallelFrom) return cpu::fromEuler<float>(angles, seq, out);
    cpu::fromEuler<float>(angles.first(0), seq, out.first(0));
    slices(n, [&](std::size_t i0, std::size_t i1) {
        cpu::fromEuler<float>(angles.subspan(i0, i1 - i0), seq, out.subspan(i0, i1 - i0));
    });
}

}  // namespace quatvk::hostpath
