// CPU reference: quaternion algebra (normalize, conjugate, inverse, multiply, rotate, canonical).
// All arithmetic in double. A NaN or infinity in an input element gives an all-NaN output element
// (not for conjugate, a sign flip). Outputs may alias inputs of the same type (in-place use is allowed):
// each element is read completely before it is written, and broadcast inputs are read once.
#include "cpu/detail.hpp"
#include "quatvk/cpu.hpp"

namespace quatvk::cpu {

using namespace detail;

template <class T> void normalize(std::span<const QuatT<T>> q, std::span<QuatT<T>> out) {
    checkSize("cpu::normalize", "out", out.size(), q.size(), "size of q");
    for (std::size_t i = 0; i < q.size(); ++i) {
        const Quatd d = load(q[i]);
        out[i] = store<T>(finite(d) ? normalized(d) : nanQuat());
    }
}

template <class T> void conjugate(std::span<const QuatT<T>> q, std::span<QuatT<T>> out) {
    checkSize("cpu::conjugate", "out", out.size(), q.size(), "size of q");
    for (std::size_t i = 0; i < q.size(); ++i) out[i] = store<T>(conj(load(q[i])));
}

template <class T> void inverse(std::span<const QuatT<T>> q, std::span<QuatT<T>> out) {
    checkSize("cpu::inverse", "out", out.size(), q.size(), "size of q");
    for (std::size_t i = 0; i < q.size(); ++i) {
        Quatd d = load(q[i]);
        out[i] = store<T>(finite(d) ? scale(conj(d), 1.0 / norm2(d)) : nanQuat());
    }
}

template <class T> void multiply(std::span<const QuatT<T>> a, std::span<const QuatT<T>> b, std::span<QuatT<T>> out) {
    const std::size_t n = out.size();
    checkBroadcast("cpu::multiply", "a", a.size(), n, "size of out");
    checkBroadcast("cpu::multiply", "b", b.size(), n, "size of out");
    if (n == 0) return;
    const bool bcA = a.size() == 1 && n != 1, bcB = b.size() == 1 && n != 1;
    const Quatd a0 = load(a[0]), b0 = load(b[0]);  // read before any write (out may alias a or b)
    for (std::size_t i = 0; i < n; ++i) {
        Quatd qa = bcA ? a0 : load(a[i]);
        Quatd qb = bcB ? b0 : load(b[i]);
        out[i] = store<T>(finite(qa) && finite(qb) ? mul(qa, qb) : nanQuat());
    }
}

template <class T> void rotate(std::span<const QuatT<T>> q, std::span<const Vec3T<T>> p, std::span<Vec3T<T>> out) {
    const std::size_t n = p.size();
    checkBroadcast("cpu::rotate", "q", q.size(), n, "size of p");
    checkSize("cpu::rotate", "out", out.size(), n, "size of p");
    if (n == 0) return;
    const bool bc = q.size() == 1;
    const Quatd q0 = normalized(load(q[0]));
    for (std::size_t i = 0; i < n; ++i) {
        Quatd u = bc ? q0 : normalized(load(q[i]));
        const Vec3d pi = load(p[i]);
        out[i] = storeVec<T>(finite(u) && finite(pi) ? rotateUnit(u, pi) : nanVec());
    }
}

template <class T> QuatT<T> canonical(QuatT<T> q) { return canonicalT(q); }

#define QUATVK_INSTANTIATE(T)                                                                             \
    template void normalize<T>(std::span<const QuatT<T>>, std::span<QuatT<T>>);                           \
    template void conjugate<T>(std::span<const QuatT<T>>, std::span<QuatT<T>>);                           \
    template void inverse<T>(std::span<const QuatT<T>>, std::span<QuatT<T>>);                             \
    template void multiply<T>(std::span<const QuatT<T>>, std::span<const QuatT<T>>, std::span<QuatT<T>>); \
    template void rotate<T>(std::span<const QuatT<T>>, std::span<const Vec3T<T>>, std::span<Vec3T<T>>);   \
    template QuatT<T> canonical<T>(QuatT<T>);

QUATVK_INSTANTIATE(float)
QUATVK_INSTANTIATE(double)

#undef QUATVK_INSTANTIATE

}  // namespace quatvk::cpu
