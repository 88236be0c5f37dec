// GPU rotation splines (shaders/slerp_tracks.comp with INTERP 4): the segment cubics written for the
// tracks kernel (ops/tracks.cpp), the queries beyond float32 evaluated on the host
// (ops/track_range.cpp). Semantics: quatvk/tracks.hpp.
#include <algorithm>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/checks.hpp"
#include "common/parallel.hpp"
#include "ops/slerp_internal.hpp"
#include "ops/tracks.hpp"
#include "quatvk/tracks.hpp"

namespace quatvk::ops {

void sampleSplinesWith(Context::Impl& ctx, SlerpPath path, const RotationSplines& s,
                       std::span<const std::uint32_t> qoff, std::span<const double> qt, std::span<Quat> out,
                       std::span<Vec3> rates, std::span<Vec3> accel, Extrapolate extrapolate, gpu::SlerpWorkspace* ws) {
    const std::size_t nt = s.tracks(), nk = s.keys.size();
    if (s.keyOffsets.empty() || s.times.size() != nk || s.coeffs.size() != 3 * (nk - nt))
        throw InvalidArgument(
            "quatvk::sampleRotationSplines: the RotationSplines are not as fitRotationSplines makes them");
    // Keys as float32, not zero-filled first (every element is written).
    std::unique_ptr<Quat[]> keys(new Quat[nk]);
    for (std::size_t k = 0; k < nk; ++k)
        keys[k] = {float(s.keys[k].x), float(s.keys[k].y), float(s.keys[k].z), float(s.keys[k].w)};
    // Per key (the segment starting there), 6 texels: the cubic about tau = 0 (c3, c2, c1) and about
    // tau = dt (e2, e1, R: r(dt + s) = ((c3 s + e2) s + e1) s + R), so that the device evaluates
    // the expansion about the nearer end (smaller terms, less float32 cancellation). The last key
    // of a track starts no segment: zeros. Written chunk by chunk straight into the device's
    // buffers (no host array of 96 bytes per key).
    std::vector<char> host;  // tracks sampled on the host (hostSplineTracks, after the checks below)
    // Two threads on large chunks (each key's texels are written by one: the bytes do not depend on it).
    const SplineWriter writeCoeffs = [&s, &host](std::size_t kc0, std::size_t kc1, float* dst) {
        detail::parallelFor(kc1 - kc0, std::size_t(1) << 16, [&](std::size_t i0, std::size_t i1) {
            const std::size_t k0 = kc0 + i0, k1 = kc0 + i1;
            std::size_t j = std::size_t(std::upper_bound(s.keyOffsets.begin(), s.keyOffsets.end(), std::uint32_t(k0)) -
                                        s.keyOffsets.begin()) -
                            1;
            for (std::size_t k = k0; k < k1; ++k) {
                while (k >= s.keyOffsets[j + 1]) ++j;
                float* d = dst + 24 * (k - kc0);
                if (k + 1 >= s.keyOffsets[j + 1] || (!host.empty() && host[j])) {  // no segment, or on the host
                    std::fill(d, d + 24, 0.0f);
                    continue;
                }
                Vec3d all[6];
                splineSegment(s, j, k, all);
                for (int i = 0; i < 6; ++i) {
                    d[4 * i] = float(all[i].x);
                    d[4 * i + 1] = float(all[i].y);
                    d[4 * i + 2] = float(all[i].z);
                    d[4 * i + 3] = 0.0f;
                }
            }
        });
    };
    const KeyframeTracks view{s.keyOffsets, s.times, std::span<const Quat>(keys.get(), nk)};
    detail::checkTracks("sampleRotationSplines", view, qoff, qt.size(), out.size());
    for (std::size_t j = 0; j < nt; ++j)
        if (s.keyOffsets[j + 1] - s.keyOffsets[j] < 2)
            throw InvalidArgument("quatvk::sampleRotationSplines: track " + std::to_string(j) + " has one key");
    if ((!rates.empty() && rates.size() != qt.size()) || (!accel.empty() && accel.size() != qt.size()))
        throw InvalidArgument(
            "quatvk::sampleRotationSplines: rates and accelerations, where given, need one element per query");
    host = hostSplineTracks(s, !rates.empty() || !accel.empty());
    // Queries the host evaluates in double (after the device's run, which samples them at stand-in
    // times or as it can): every query of a track beyond the device's range, and with extend every
    // query outside its track's key range (the end cubic, continued, grows like u^3: float32 cannot
    // follow it). Refused before any work: what the CPU reference refuses (extend's reach included).
    std::vector<std::size_t> hostQueries;
    for (std::size_t j = 0; j < nt; ++j) {
        const bool all = !host.empty() && host[j];
        if (!all && extrapolate != Extrapolate::extend) continue;
        const double ta = s.times[s.keyOffsets[j]], tb = s.times[s.keyOffsets[j + 1] - 1];
        for (std::size_t g = qoff[j]; g < qoff[j + 1]; ++g) {
            const bool outside = !(qt[g] >= ta && qt[g] <= tb);
            if (all || outside) detail::checkSplineQuery("sampleRotationSplines", s, j, g, qt[g], extrapolate);
            if (all || outside) hostQueries.push_back(g);
        }
    }
    runTracks(ctx, path, view, qoff, qt, out, {Interp::slerp, extrapolate}, ws, &writeCoeffs, rates, accel, &host);
    std::size_t j = 0;
    for (std::size_t g : hostQueries) {
        while (qoff[j + 1] <= g) ++j;
        sampleSplineOnHost(s, j, g, qt[g], extrapolate, out[g], rates.empty() ? nullptr : &rates[g],
                           accel.empty() ? nullptr : &accel[g]);
    }
}

}  // namespace quatvk::ops

namespace quatvk::gpu {

void sampleRotationSplines(Context& ctx, const RotationSplines& splines, std::span<const std::uint32_t> queryOffsets,
                           std::span<const double> queryTimes, std::span<Quat> out, std::span<Vec3> rates,
                           std::span<Vec3> accelerations, Extrapolate extrapolate) {
    ops::sampleSplinesWith(ctx, ops::SlerpPath::automatic, splines, queryOffsets, queryTimes, out, rates, accelerations,
                           extrapolate);
}

}  // namespace quatvk::gpu
