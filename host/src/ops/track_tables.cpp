// The tracks kernel's host-side tables (ops/track_tables.hpp).
#include "ops/track_tables.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "common/checks.hpp"
#include "common/parallel.hpp"
#include "ops/slerp_common.hpp"

namespace quatvk::ops {

using vk::TrackChunk;

bool evenlySpaced(const double* t, std::size_t n) {
    if (n < 3) return false;
    const double span = t[n - 1] - t[0];
    if (!(span > 0)) return false;
    const double scale = double(n - 1) / span;
    for (std::size_t k = 1; k + 1 < n; ++k)
        if (!(std::fabs((t[k] - t[0]) * scale - double(k)) <= 1.0)) return false;
    return true;
}

float bucketScale(float last, std::size_t n, std::uint32_t& nb) {
    nb = 0;
    if (n < 3 || n > (1u << 22)) return 0.0f;
    if (!(last > 1e-30f) || !std::isfinite(last)) return 0.0f;
    // s = 2^e with last * s in (n, 2n]: nb in (n, 2n + 1].
    int e = 0;
    std::frexp(double(n) / double(last), &e);  // n / last = m * 2^e, m in [0.5, 1)
    const float s = float(std::ldexp(1.0, e));
    if (!(s > 0.0f) || !std::isfinite(s) || !std::isnormal(s)) return 0.0f;
    nb = bucketOf(last, last, s) + 1;
    return s;
}

float bucketTable(const float* hiOf, std::size_t hiStride, std::size_t n, std::vector<std::uint32_t>& dst) {
    if (n < 3) return 0.0f;
    const float last = hiOf[(n - 1) * hiStride];
    std::uint32_t nb = 0;
    const float s = bucketScale(last, n, nb);
    if (s == 0.0f) return 0.0f;
    const std::size_t at = dst.size();
    dst.resize(at + nb + 1);
    std::uint32_t b = 0;  // buckets [0, b) have their start
    for (std::size_t k = 0; k < n; ++k) {
        const std::uint32_t bk = bucketOf(hiOf[k * hiStride], last, s);
        while (b <= bk) dst[at + b++] = std::uint32_t(k);
    }
    while (b <= nb) dst[at + b++] = std::uint32_t(n);
    return s;
}

std::vector<std::uint32_t> withBucketTables(const KeyframeTracks& tracks, const TrackChunk& c, const PreparedChunk& p) {
    std::vector<std::uint32_t> all(p.trackWords, 0);
    std::copy(p.trackData.begin(), p.trackData.end(), all.begin());
    std::vector<float> hi;
    for (std::size_t i = 0; i < c.j1 - c.j0; ++i) {
        if (!(p.trackData[4 * i + 1] & kBucketKeys)) continue;
        const std::uint32_t k0 = tracks.keyOffsets[c.j0 + i], k1 = tracks.keyOffsets[c.j0 + i + 1];
        hi.resize(k1 - k0);
        for (std::uint32_t k = k0; k < k1; ++k) hi[k - k0] = float(tracks.times[k] - tracks.times[k0]);
        std::vector<std::uint32_t> table;
        bucketTable(hi.data(), 1, hi.size(), table);
        std::copy(table.begin(), table.end(), all.begin() + p.trackData[4 * i + 2]);
    }
    return all;
}

void writeKeyTimes(const KeyframeTracks& tracks, const TrackChunk& c, float* dst, std::size_t floats, HostTracks host) {
    const std::uint32_t kb = tracks.keyOffsets[c.j0];
    for (std::size_t j = c.j0; j < c.j1; ++j) {
        const std::uint32_t k0 = tracks.keyOffsets[j], k1 = tracks.keyOffsets[j + 1];
        const double base = tracks.times[k0];
        const bool stand = onHost(host, j);
        for (std::uint32_t k = k0; k < k1; ++k)
            splitTime(stand ? double(k - k0) : tracks.times[k] - base, dst + 2 * (k - kb));
    }
    const std::size_t used = 2 * std::size_t(tracks.keyOffsets[c.j1] - kb);
    std::fill(dst + used, dst + floats, 0.0f);
}

void writeQueryTimes(const KeyframeTracks& tracks, const PreparedChunk& p, std::span<const double> qt,
                     const TrackChunk& c, float* dst, bool endKeys, HostTracks host) {
    const std::size_t nt = c.j1 - c.j0;
    detail::parallelFor(nt, c.g1 - c.g0 >= (std::size_t(1) << 16) ? 2 : nt + 1, [&](std::size_t i0, std::size_t i1) {
        for (std::size_t i = i0; i < i1; ++i) {
            const std::size_t k0 = tracks.keyOffsets[c.j0 + i], k1 = tracks.keyOffsets[c.j0 + i + 1];
            const double base = tracks.times[k0], last = tracks.times[k1 - 1];
            const bool mapInf = endKeys || k1 - k0 == 1;
            const double* src = qt.data() + c.g0;
            const bool stand = onHost(host, c.j0 + i);
            for (std::size_t g = p.qoff[i]; g < p.qoff[i + 1]; ++g) {
                double t = stand ? base : src[g];
                if (mapInf && std::isinf(t)) t = t > 0 ? last + 1.0 : base - 1.0;
                splitTime(t - base, dst + 2 * g);
            }
        }
    });
    const std::size_t used = 2 * (c.g1 - c.g0);
    std::fill(dst + used, dst + p.queryTimeFloats, 0.0f);
}

void writeBucketTables(const KeyframeTracks& tracks, const TrackChunk& c, const PreparedChunk& p, std::uint32_t* dst) {
    const std::size_t nt = c.j1 - c.j0, nk = p.koff[nt];
    detail::parallelFor(nt, nk >= (std::size_t(1) << 16) ? 2 : nt + 1, [&](std::size_t i0, std::size_t i1) {
        for (std::size_t i = i0; i < i1; ++i) {
            const std::uint32_t count = p.trackData[4 * i + 1];
            if (!(count & kBucketKeys)) continue;
            const std::uint32_t n = count & (kBucketKeys - 1), k0 = tracks.keyOffsets[c.j0 + i];
            const double* t = tracks.times.data() + k0;
            const float last = float(t[n - 1] - t[0]);
            float s;
            std::memcpy(&s, &p.trackData[4 * i + 3], 4);
            std::uint32_t* table = dst + p.trackData[4 * i + 2];
            const std::uint32_t nb = bucketOf(last, last, s) + 1;
            std::uint32_t b = 0;  // buckets [0, b) have their start
            for (std::uint32_t k = 0; k < n; ++k)
                for (const std::uint32_t bk = bucketOf(float(t[k] - t[0]), last, s); b <= bk;) table[b++] = k;
            while (b <= nb) table[b++] = n;
        }
    });
}

PreparedChunk prepareChunk(const KeyframeTracks& tracks, std::span<const std::uint32_t> qoff, const TrackChunk& c,
                           std::uint64_t keyBytes, bool trackGuess, HostTracks host) {
    PreparedChunk p;
    const std::size_t nt = c.j1 - c.j0, nq = c.g1 - c.g0;
    const std::uint32_t kb = tracks.keyOffsets[c.j0];
    p.koff.resize(nt + 1);
    p.qoff.resize(nt + 1);
    p.trackData.resize(4 * nt);
    for (std::size_t i = 0; i <= nt; ++i) {
        p.koff[i] = tracks.keyOffsets[c.j0 + i] - kb;
        p.qoff[i] = std::uint32_t(std::clamp<std::size_t>(qoff[c.j0 + i], c.g0, c.g1) - c.g0);
    }
    const std::size_t nk = p.koff[nt];
    p.keyTimeFloats = (nk + 1) / 2 * 4;
    p.queryTimeFloats = (nq + 3) / 4 * 8;
    std::size_t words = 4 * nt;  // the track table, then the bucket tables (the device builds them)
    for (std::size_t i = 0; i < nt; ++i) {
        const std::uint32_t k0 = tracks.keyOffsets[c.j0 + i], k1 = tracks.keyOffsets[c.j0 + i + 1];
        const std::size_t queries = p.qoff[i + 1] - p.qoff[i];
        if (k1 - k0 >= kBucketKeys)  // the flags share the count's word (chunks hold far fewer keys)
            throw Error("quatvk internal: track " + std::to_string(c.j0 + i) + " has 2^30 keys or more in one chunk");
        std::uint32_t* info = &p.trackData[4 * i];
        info[0] = k0 - kb;
        const bool guess = trackGuess && !onHost(host, c.j0 + i);  // stand-in times: the full search
        const bool even = guess && evenlySpaced(tracks.times.data() + k0, k1 - k0);
        float scale = 0.0f;
        info[2] = 0;
        if (guess && queries > 0 && k1 - k0 >= 3) {
            // The last key's rebased high float, as the kernel reads it (writeKeyTimes).
            std::uint32_t nb = 0;
            scale = bucketScale(float(tracks.times[k1 - 1] - tracks.times[k0]), k1 - k0, nb);
            if (scale > 0.0f) {
                info[2] = std::uint32_t(words);
                words += nb + 1;
            }
        }
        info[1] = (k1 - k0) | (even ? kEvenKeys : 0u) | (scale > 0.0f ? kBucketKeys : 0u);
        std::memcpy(&info[3], &scale, 4);
        if (even) p.evenQueries += queries;
    }
    p.trackWords = (words + 3) / 4 * 4;  // whole 16-byte units
    const std::size_t groups = (nq + kPerGroup - 1) / kPerGroup;
    p.groupTracks.resize(groups + 1);
    std::size_t j = 0;
    for (std::size_t w = 0; w < groups; ++w) {
        const std::size_t g = w * kPerGroup;
        while (p.qoff[j + 1] <= g) ++j;
        p.groupTracks[w] = std::uint32_t(j);
    }
    p.groupTracks[groups] = std::uint32_t(nt - 1);
    p.bytes = nk * keyBytes + p.keyTimeFloats * 4 + p.queryTimeFloats * 4 + nq * 16 +
              (p.trackWords + 2 * nt + 1 + groups + 1) * 4 + 64;
    return p;
}

}  // namespace quatvk::ops
