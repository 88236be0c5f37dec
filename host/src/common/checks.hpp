// Argument checks of every entry point, GPU (ops/) and CPU reference (cpu/) alike, with one
// message style: InvalidArgument "quatvk::OP: `ARG` has N elements, expected M (WHAT)", naming
// the operation, the argument and, for element checks, the index of the bad element. OP is the
// public name without the "quatvk::" prefix ("normalize", "cpu::align"); a name that already has
// it is used as given. Internal: not installed.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "quatvk/errors.hpp"
#include "quatvk/slerp.hpp"
#include "quatvk/tracks.hpp"

namespace quatvk::detail {

/// "quatvk::OP: " for messages (op with or without the quatvk:: prefix).
std::string argPrefix(const char* op);
/// Throws InvalidArgument(argPrefix(op) + what).
[[noreturn]] void failArgument(const char* op, const std::string& what);

/// `arg` must have exactly `want` elements; `what` (optional) says what sets the size ("size of q").
void checkSize(const char* op, const char* arg, std::size_t got, std::size_t want, const char* what = nullptr);
/// For a broadcasting argument: 1 or n elements.
void checkBroadcast(const char* op, const char* arg, std::size_t got, std::size_t n, const char* what = nullptr);

/// CSR group offsets: groups + 1 entries, offsets[0] = 0, non-decreasing (names the group where
/// they decrease), offsets[groups] = n (the number of items).
void checkOffsets(const char* op, std::span<const std::uint32_t> offsets, std::size_t n, std::size_t groups);

/// slerp / nlerp times (both paths): throws InvalidArgument naming the first t that is not
/// finite or has |t| > kSlerpMaxT.
template <class T> void checkSlerpTimes(const char* op, std::span<const T> t) {
    for (std::size_t i = 0; i < t.size(); ++i)
        if (!(t[i] >= T(-kSlerpMaxT) && t[i] <= T(kSlerpMaxT)))
            failArgument(op, "t[" + std::to_string(i) + "] = " + std::to_string(double(t[i])) +
                                 " is not a finite time within +-" + std::to_string(long(kSlerpMaxT)) +
                                 " (kSlerpMaxT: extrapolation beyond it has no float32 accuracy left)");
}

/// Structural checks of sampleTracks (both paths): offsets sizes, first and last values, order;
/// every track has a key; key times finite and strictly increasing; out size; tangents present
/// (cubicspline). Throws InvalidArgument naming the track and key.
template <class T>
void checkTracks(const char* op, const KeyframeTracksT<T>& tracks, std::span<const std::uint32_t> queryOffsets,
                 std::size_t queries, std::size_t outSize, Interp interp = Interp::slerp);

/// The TrackRangeError of query `query` (time `time`) of track `track`; u != 0: Extrapolate::extend
/// past |u| = kSlerpMaxT.
template <class T>
TrackRangeError trackRangeError(const char* op, const KeyframeTracksT<T>& tracks, std::size_t track, std::size_t query,
                                double time, double u = 0);

/// Extrapolate::extend's reach (both paths): the fraction u of the end interval that query time t
/// extrapolates on the track of keys [k0, k1) (at least two), 0 inside the key range; the query is
/// refused where |u| > kSlerpMaxT (the test is !(|u| <= kSlerpMaxT): infinite u too).
inline double extendFraction(std::span<const double> times, std::size_t k0, std::size_t k1, double t) {
    if (t < times[k0]) return (t - times[k0]) / (times[k0 + 1] - times[k0]);
    if (t > times[k1 - 1]) return (t - times[k1 - 2]) / (times[k1 - 1] - times[k1 - 2]);
    return 0;
}
inline bool beyondExtend(double u) { return !(std::fabs(u) <= kSlerpMaxT); }

}  // namespace quatvk::detail
