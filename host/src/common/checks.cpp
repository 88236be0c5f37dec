// Argument checks shared by the GPU (ops/) and CPU (cpu/) entry points; see checks.hpp.
#include "common/checks.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>

namespace quatvk::detail {

std::string argPrefix(const char* op) {
    return std::strncmp(op, "quatvk::", 8) == 0 ? std::string(op) + ": " : std::string("quatvk::") + op + ": ";
}

void failArgument(const char* op, const std::string& what) { throw InvalidArgument(argPrefix(op) + what); }

namespace {
std::string because(const char* what) { return what ? std::string(" (") + what + ")" : std::string(); }
}  // namespace

void checkSize(const char* op, const char* arg, std::size_t got, std::size_t want, const char* what) {
    if (got != want)
        failArgument(op, std::string("`") + arg + "` has " + std::to_string(got) + " elements, expected " +
                             std::to_string(want) + because(what));
}

void checkBroadcast(const char* op, const char* arg, std::size_t got, std::size_t n, const char* what) {
    if (got != n && got != 1)
        failArgument(op, std::string("`") + arg + "` has " + std::to_string(got) +
                             " elements, expected 1 (broadcast) or " + std::to_string(n) + because(what));
}

void checkOffsets(const char* op, std::span<const std::uint32_t> offsets, std::size_t n, std::size_t groups) {
    checkSize(op, "offsets", offsets.size(), groups + 1, "groups + 1");
    if (offsets[0] != 0) failArgument(op, "offsets[0] must be 0");
    for (std::size_t g = 0; g < groups; ++g)
        if (offsets[g + 1] < offsets[g]) failArgument(op, "offsets decrease at group " + std::to_string(g));
    if (offsets[groups] != n)
        failArgument(op, "offsets end at " + std::to_string(offsets[groups]) + ", expected " + std::to_string(n) +
                             " (the number of items)");
}

template <class T>
void checkTracks(const char* op, const KeyframeTracksT<T>& tracks, std::span<const std::uint32_t> queryOffsets,
                 std::size_t queries, std::size_t outSize, Interp interp) {
    auto fail = [&](const std::string& what) { failArgument(op, what); };
    const auto& ko = tracks.keyOffsets;
    if (ko.empty()) fail("keyOffsets is empty; it needs tracks + 1 entries (one entry, 0, for no tracks)");
    if (queryOffsets.size() != ko.size())
        fail("queryOffsets has " + std::to_string(queryOffsets.size()) + " entries and keyOffsets " +
             std::to_string(ko.size()) + "; both need tracks + 1");
    if (tracks.times.size() != tracks.keys.size())
        fail("times has " + std::to_string(tracks.times.size()) + " elements and keys " +
             std::to_string(tracks.keys.size()) + "; one time per key");
    if (interp == Interp::cubicspline &&
        (tracks.inTangents.size() != tracks.keys.size() || tracks.outTangents.size() != tracks.keys.size()))
        fail("cubicspline needs one in- and one out-tangent per key: " + std::to_string(tracks.keys.size()) +
             " keys, " + std::to_string(tracks.inTangents.size()) + " in-tangents, " +
             std::to_string(tracks.outTangents.size()) + " out-tangents");
    if (outSize != queries)
        fail("out has " + std::to_string(outSize) + " elements, expected " + std::to_string(queries) +
             " (one per query time)");
    if (tracks.keys.size() > 0xffffffffull || queries > 0xffffffffull) fail("more than 2^32 - 1 keys or queries");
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
            const double tk = tracks.times[k];
            if (!std::isfinite(tk))
                fail("track " + std::to_string(j) + ": key " + std::to_string(k) + " has a non-finite time");
            if (k > ko[j] && !(tk > tracks.times[k - 1])) {
                char b[200];
                std::snprintf(b, sizeof b, "key %zu has time %.17g after %.17g (key %zu)", k, tk, tracks.times[k - 1],
                              k - 1);
                fail("track " + std::to_string(j) + ": key times must be strictly increasing, but " + b);
            }
        }
    }
}

template <class T>
TrackRangeError trackRangeError(const char* op, const KeyframeTracksT<T>& tracks, std::size_t track, std::size_t query,
                                double time, double u) {
    const std::size_t k0 = tracks.keyOffsets[track], k1 = tracks.keyOffsets[track + 1];
    char buf[400];
    if (std::isnan(time))
        std::snprintf(buf, sizeof buf, "quatvk::%s: query %zu of track %zu has a NaN time", op, query, track);
    else if (u != 0)
        std::snprintf(
            buf, sizeof buf,
            "quatvk::%s: query %zu at time %.17g lies %.6g end intervals outside the key range [%.17g, %.17g] "
            "of track %zu: Extrapolate::extend reaches %.0f (kSlerpMaxT; beyond, extrapolation keeps no accuracy)",
            op, query, time, std::fabs(u), tracks.times[k0], tracks.times[k1 - 1], track, kSlerpMaxT);
    else
        std::snprintf(buf, sizeof buf,
                      "quatvk::%s: query %zu at time %.17g is outside the key range [%.17g, %.17g] of track %zu "
                      "(Extrapolate::clamp or extend accept it)",
                      op, query, time, tracks.times[k0], tracks.times[k1 - 1], track);
    return TrackRangeError(buf, track, query, time, u);
}

#define QUATVK_INSTANTIATE(T)                                                                                         \
    template void checkTracks<T>(const char*, const KeyframeTracksT<T>&, std::span<const std::uint32_t>, std::size_t, \
                                 std::size_t, Interp);                                                                \
    template TrackRangeError trackRangeError<T>(const char*, const KeyframeTracksT<T>&, std::size_t, std::size_t,     \
                                                double, double);

QUATVK_INSTANTIATE(float)
QUATVK_INSTANTIATE(double)

#undef QUATVK_INSTANTIATE

}  // namespace quatvk::detail
