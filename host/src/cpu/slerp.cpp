// CPU reference: SLERP and NLERP (keyframe tracks: cpu/tracks.cpp), all arithmetic in double. Independent of the
// shader: the textbook weights sin((1 - t) theta) / sin theta and sin(t theta) / sin theta, with the
// angle from the chord lengths (2 atan2(|a - b|, |a + b|), accurate near 0 where acos(dot) is not)
// and a series where the angle is tiny. Semantics: quatvk/slerp.hpp.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "common/checks.hpp"
#include "cpu/detail.hpp"
#include "quatvk/slerp.hpp"

namespace quatvk::cpu {

using namespace detail;

namespace {

Quatd add(const Quatd& a, const Quatd& b) { return {a.x + b.x, a.y + b.y, a.z + b.z, a.w + b.w}; }
Quatd sub(const Quatd& a, const Quatd& b) { return {a.x - b.x, a.y - b.y, a.z - b.z, a.w - b.w}; }

/// Unit a, b; shortest: towards -b where dot(a, b) < 0.
Quatd slerpUnit(const Quatd& a, Quatd b, double t, bool shortest) {
    if (shortest && dot(a, b) < 0) b = scale(b, -1.0);
    double theta = 2.0 * std::atan2(norm(sub(a, b)), norm(add(a, b)));
    double t0 = 1.0 - t;
    double m = std::max({1.0, std::fabs(t), std::fabs(t0)});
    double s0, s1;
    if (theta * m < 1e-4) {
        // sin(x theta) / sin theta = x (1 + (1 - x^2) theta^2 / 6 + (7 - 10 x^2 + 3 x^4) theta^4 / 360 + ...)
        double th2 = theta * theta;
        auto w = [th2](double x) {
            double x2 = x * x;
            return x * (1.0 + (1.0 - x2) * th2 / 6.0 + (7.0 - 10.0 * x2 + 3.0 * x2 * x2) * th2 * th2 / 360.0);
        };
        s0 = w(t0);
        s1 = w(t);
    } else {
        double s = std::sin(theta);
        s0 = std::sin(t0 * theta) / s;
        s1 = std::sin(t * theta) / s;
    }
    return add(scale(a, s0), scale(b, s1));
}

Quatd nlerpUnit(const Quatd& a, Quatd b, double t, bool shortest) {
    if (shortest && dot(a, b) < 0) b = scale(b, -1.0);
    return normalized(add(scale(a, 1.0 - t), scale(b, t)));
}

template <class T, class F>
void pairs(const char* op, std::span<const QuatT<T>> q0, std::span<const QuatT<T>> q1, std::span<const T> t,
           std::span<QuatT<T>> out, F&& f) {
    const std::size_t n = out.size();
    checkBroadcast(op, "q0", q0.size(), n, "size of out");
    checkBroadcast(op, "q1", q1.size(), n, "size of out");
    checkBroadcast(op, "t", t.size(), n, "size of out");
    if (n == 0) return;
    quatvk::detail::checkSlerpTimes<T>(op, t);
    // Broadcast inputs are read once, before any write (out may alias q0 or q1).
    const Quatd a0 = normalized(load(q0[0])), b0 = normalized(load(q1[0]));
    const double t00 = double(t[0]);
    const bool bcA = q0.size() == 1 && n != 1, bcB = q1.size() == 1 && n != 1, bcT = t.size() == 1 && n != 1;
    for (std::size_t i = 0; i < n; ++i) {
        Quatd a = bcA ? a0 : normalized(load(q0[i]));
        Quatd b = bcB ? b0 : normalized(load(q1[i]));
        out[i] = store<T>(f(a, b, bcT ? t00 : double(t[i])));
    }
}

}  // namespace

Quatd slerpOne(const Quatd& q0, const Quatd& q1, double t, bool shortest) {
    return slerpUnit(normalized(q0), normalized(q1), t, shortest);
}

Quatd nlerpOne(const Quatd& q0, const Quatd& q1, double t, bool shortest) {
    return nlerpUnit(normalized(q0), normalized(q1), t, shortest);
}

template <class T>
void slerp(std::span<const QuatT<T>> q0, std::span<const QuatT<T>> q1, std::span<const T> t, std::span<QuatT<T>> out) {
    pairs("cpu::slerp", q0, q1, t, out,
          [](const Quatd& a, const Quatd& b, double x) { return slerpUnit(a, b, x, true); });
}

template <class T>
void nlerp(std::span<const QuatT<T>> q0, std::span<const QuatT<T>> q1, std::span<const T> t, std::span<QuatT<T>> out) {
    pairs("cpu::nlerp", q0, q1, t, out,
          [](const Quatd& a, const Quatd& b, double x) { return nlerpUnit(a, b, x, true); });
}

#define QUATVK_INSTANTIATE(T)                                                                        \
    template void slerp<T>(std::span<const QuatT<T>>, std::span<const QuatT<T>>, std::span<const T>, \
                           std::span<QuatT<T>>);                                                     \
    template void nlerp<T>(std::span<const QuatT<T>>, std::span<const QuatT<T>>, std::span<const T>, \
                           std::span<QuatT<T>>);

QUATVK_INSTANTIATE(float)
QUATVK_INSTANTIATE(double)

#undef QUATVK_INSTANTIATE

}  // namespace quatvk::cpu

namespace quatvk::compare {

namespace {

double maxDiff(const Quat& got, const Quatd& ref) {
    // NaN anywhere counts as out of tolerance (std::max would drop it).
    using cpu::detail::maxNan;
    return maxNan(maxNan(std::fabs(double(got.x) - ref.x), std::fabs(double(got.y) - ref.y)),
                  maxNan(std::fabs(double(got.z) - ref.z), std::fabs(double(got.w) - ref.w)));
}

}  // namespace

double slerp(const Quat& got, const Quatd& q0, const Quatd& q1, double t) {
    double e = maxDiff(got, cpu::slerpOne(q0, q1, t));
    Quatd a = cpu::detail::normalized(q0), b = cpu::detail::normalized(q1);
    double d = cpu::detail::dot(a, b);
    if (std::fabs(d) < kSlerpArcEps && !std::isnan(e)) {
        // The arc is decided by rounding: the result of the other arc counts as well.
        Quatd other = cpu::slerpOne(q0, d < 0 ? q1 : cpu::detail::scale(q1, -1.0), t, false);
        e = cpu::detail::minNan(e, maxDiff(got, other));
    }
    return e;
}

double nlerp(const Quat& got, const Quatd& q0, const Quatd& q1, double t) {
    double e = maxDiff(got, cpu::nlerpOne(q0, q1, t));
    Quatd a = cpu::detail::normalized(q0), b = cpu::detail::normalized(q1);
    double d = cpu::detail::dot(a, b);
    if (std::fabs(d) < kSlerpArcEps && !std::isnan(e)) {
        Quatd other = cpu::nlerpOne(q0, d < 0 ? q1 : cpu::detail::scale(q1, -1.0), t, false);
        e = cpu::detail::minNan(e, maxDiff(got, other));
    }
    return e;
}

}  // namespace quatvk::compare
