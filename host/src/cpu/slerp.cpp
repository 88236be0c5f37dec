// CPU reference: SLERP, NLERP and keyframe tracks, all arithmetic in double. Independent of the
// shader: the textbook weights sin((1 - t) theta) / sin theta and sin(t theta) / sin theta, with the
// angle from the chord lengths (2 atan2(|a - b|, |a + b|), accurate near 0 where acos(dot) is not)
// and a series where the angle is tiny. Semantics: quatvk/slerp.hpp.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "cpu/detail.hpp"
#include "ops/slerp_internal.hpp"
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
    requireSizeOrOne(op, "q0", q0.size(), n, "size of out");
    requireSizeOrOne(op, "q1", q1.size(), n, "size of out");
    requireSizeOrOne(op, "t", t.size(), n, "size of out");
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
    pairs("slerp", q0, q1, t, out, [](const Quatd& a, const Quatd& b, double x) { return slerpUnit(a, b, x, true); });
}

template <class T>
void nlerp(std::span<const QuatT<T>> q0, std::span<const QuatT<T>> q1, std::span<const T> t, std::span<QuatT<T>> out) {
    pairs("nlerp", q0, q1, t, out, [](const Quatd& a, const Quatd& b, double x) { return nlerpUnit(a, b, x, true); });
}

template <class T>
void sampleTracks(const KeyframeTracksT<T>& tracks, std::span<const std::uint32_t> queryOffsets,
                  std::span<const T> queryTimes, std::span<QuatT<T>> out, bool clamp) {
    quatvk::detail::checkTracks("sampleTracks", tracks, queryOffsets, queryTimes.size(), out.size());
    const std::size_t nt = tracks.tracks();
    for (std::size_t j = 0; j < nt; ++j) {
        const std::size_t k0 = tracks.keyOffsets[j], k1 = tracks.keyOffsets[j + 1];
        const double ta = double(tracks.times[k0]), tb = double(tracks.times[k1 - 1]);
        for (std::size_t g = queryOffsets[j]; g < queryOffsets[j + 1]; ++g) {
            double t = double(queryTimes[g]);
            if (std::isnan(t)) throw quatvk::detail::trackRangeError("sampleTracks", tracks, j, g, t);
            if (k1 - k0 == 1) {
                out[g] = store<T>(normalized(load(tracks.keys[k0])));
                continue;
            }
            if (clamp) t = std::clamp(t, ta, tb);
            if (!(t >= ta && t <= tb)) throw quatvk::detail::trackRangeError("sampleTracks", tracks, j, g, t);
            // The last key time <= t, but at most the second to last key.
            auto first = tracks.times.begin() + std::ptrdiff_t(k0), last = tracks.times.begin() + std::ptrdiff_t(k1 - 1);
            std::size_t i = std::size_t(std::upper_bound(first, last, static_cast<T>(t)) - tracks.times.begin()) - 1;
            const double t0 = double(tracks.times[i]), t1 = double(tracks.times[i + 1]);
            out[g] = store<T>(slerpUnit(normalized(load(tracks.keys[i])), normalized(load(tracks.keys[i + 1])),
                                        (t - t0) / (t1 - t0), true));
        }
    }
}

#define QUATVK_INSTANTIATE(T)                                                                              \
    template void slerp<T>(std::span<const QuatT<T>>, std::span<const QuatT<T>>, std::span<const T>,      \
                           std::span<QuatT<T>>);                                                           \
    template void nlerp<T>(std::span<const QuatT<T>>, std::span<const QuatT<T>>, std::span<const T>,      \
                           std::span<QuatT<T>>);                                                           \
    template void sampleTracks<T>(const KeyframeTracksT<T>&, std::span<const std::uint32_t>, std::span<const T>, \
                                  std::span<QuatT<T>>, bool);

QUATVK_INSTANTIATE(float)
QUATVK_INSTANTIATE(double)

#undef QUATVK_INSTANTIATE

}  // namespace quatvk::cpu

namespace quatvk::detail {

template <class T>
void checkTracks(const char* op, const KeyframeTracksT<T>& tracks, std::span<const std::uint32_t> queryOffsets,
                 std::size_t queries, std::size_t outSize) {
    const std::string p = std::string("quatvk::") + op + ": ";
    auto fail = [&](const std::string& what) { throw InvalidArgument(p + what); };
    const auto& ko = tracks.keyOffsets;
    if (ko.empty()) fail("keyOffsets is empty; it needs tracks + 1 entries (one entry, 0, for no tracks)");
    if (queryOffsets.size() != ko.size())
        fail("queryOffsets has " + std::to_string(queryOffsets.size()) + " entries and keyOffsets " +
             std::to_string(ko.size()) + "; both need tracks + 1");
    if (tracks.times.size() != tracks.keys.size())
        fail("times has " + std::to_string(tracks.times.size()) + " elements and keys " +
             std::to_string(tracks.keys.size()) + "; one time per key");
    if (outSize != queries)
        fail("out has " + std::to_string(outSize) + " elements, expected " + std::to_string(queries) +
             " (one per query time)");
    if (tracks.keys.size() > 0xffffffffull || queries > 0xffffffffull)
        fail("more than 2^32 - 1 keys or queries");
    if (ko.front() != 0 || ko.back() != tracks.keys.size())
        fail("keyOffsets must start at 0 and end at the number of keys (" + std::to_string(tracks.keys.size()) +
             "), got " + std::to_string(ko.front()) + " and " + std::to_string(ko.back()));
    if (queryOffsets.front() != 0 || queryOffsets.back() != queries)
        fail("queryOffsets must start at 0 and end at the number of queries (" + std::to_string(queries) + "), got " +
             std::to_string(queryOffsets.front()) + " and " + std::to_string(queryOffsets.back()));
    const std::size_t nt = ko.size() - 1;
    for (std::size_t j = 0; j < nt; ++j) {
        if (queryOffsets[j + 1] < queryOffsets[j])
            fail("queryOffsets decreases at track " + std::to_string(j) + " (" + std::to_string(queryOffsets[j]) +
                 " then " + std::to_string(queryOffsets[j + 1]) + ")");
        if (ko[j + 1] < ko[j])
            fail("keyOffsets decreases at track " + std::to_string(j) + " (" + std::to_string(ko[j]) + " then " +
                 std::to_string(ko[j + 1]) + ")");
        if (ko[j + 1] == ko[j]) fail("track " + std::to_string(j) + " has no keys (every track needs at least one)");
        for (std::size_t k = ko[j]; k < ko[j + 1]; ++k) {
            const double tk = double(tracks.times[k]);
            if (!std::isfinite(tk))
                fail("track " + std::to_string(j) + ": key " + std::to_string(k) + " has a non-finite time");
            if (k > ko[j] && !(tk > double(tracks.times[k - 1])))
                fail("track " + std::to_string(j) + ": key times must be strictly increasing, but key " +
                     std::to_string(k) + " has time " + std::to_string(tk) + " after " +
                     std::to_string(double(tracks.times[k - 1])) + " (key " + std::to_string(k - 1) + ")");
        }
    }
}

template <class T>
TrackRangeError trackRangeError(const char* op, const KeyframeTracksT<T>& tracks, std::size_t track, std::size_t query,
                                double time) {
    const std::size_t k0 = tracks.keyOffsets[track], k1 = tracks.keyOffsets[track + 1];
    char buf[320];
    if (std::isnan(time))
        std::snprintf(buf, sizeof buf, "quatvk::%s: query %zu of track %zu has a NaN time", op, query, track);
    else
        std::snprintf(buf, sizeof buf,
                      "quatvk::%s: query %zu at time %.9g is outside the key range [%.9g, %.9g] of track %zu "
                      "(clamp = true clamps it)",
                      op, query, time, double(tracks.times[k0]), double(tracks.times[k1 - 1]), track);
    return TrackRangeError(buf, track, query, time);
}

#define QUATVK_INSTANTIATE(T)                                                                                   \
    template void checkTracks<T>(const char*, const KeyframeTracksT<T>&, std::span<const std::uint32_t>,       \
                                 std::size_t, std::size_t);                                                     \
    template TrackRangeError trackRangeError<T>(const char*, const KeyframeTracksT<T>&, std::size_t, std::size_t, \
                                                double);

QUATVK_INSTANTIATE(float)
QUATVK_INSTANTIATE(double)

#undef QUATVK_INSTANTIATE

}  // namespace quatvk::detail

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
