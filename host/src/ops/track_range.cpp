// The GPU track samplers' range check on the host, before the upload, and the host evaluation of
// what the device's float32 arithmetic cannot represent (ops/tracks.cpp and ops/splines.cpp call these):
//  - a track whose key times do not fit the device's double-float times (a key spacing below
//    kDeviceMinSpacing, a span above kDeviceMaxSpan), a cubicspline track whose Hermite terms
//    overflow float32, or a rotation-spline track whose segment cubics do not fit float32, is
//    sampled in double on the host (the CPU reference) and rounded to float32;
//  - a rotation spline's query outside its track's key range with Extrapolate::extend is evaluated
//    on the host in double too: the end segment's cubic grows like u^3, which float32 cannot follow
//    (4.6e-5 rad off at 8 end intervals).
// The device still runs every track (the host-evaluated ones at harmless stand-in times) and the
// host overwrites those results: one kernel, no second layout.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "common/checks.hpp"
#include "common/parallel.hpp"
#include "ops/slerp_internal.hpp"
#include "quatvk/tracks.hpp"

namespace quatvk::ops {

namespace {

/// The largest Hermite term (a key component, or an interval length times a tangent component)
/// the device's cubicspline sum takes: four terms with weights of at most 1 stay below float32's
/// 3.4e38.
constexpr double kDeviceMaxTerm = 1e37;

bool timesOnDevice(std::span<const double> t, std::size_t k0, std::size_t k1) {
    if (k1 - k0 < 2) return true;
    if (!(t[k1 - 1] - t[k0] <= kDeviceMaxSpan)) return false;
    for (std::size_t k = k0; k + 1 < k1; ++k)
        if (!(t[k + 1] - t[k] >= kDeviceMinSpacing)) return false;
    return true;
}

double maxAbs(const Quat& q) {
    return std::max(std::max(std::fabs(double(q.x)), std::fabs(double(q.y))),
                    std::max(std::fabs(double(q.z)), std::fabs(double(q.w))));
}

/// Tracks [0, nt) where bad(j): empty where none is (two threads from 2^16 keys).
template <class F> std::vector<char> flagTracks(std::size_t nt, std::size_t keys, F bad) {
    std::vector<char> host(nt, 0);
    detail::parallelFor(nt, keys >= (std::size_t(1) << 16) ? 2 : nt + 1, [&](std::size_t j0, std::size_t j1) {
        for (std::size_t j = j0; j < j1; ++j) host[j] = bad(j) ? 1 : 0;
    });
    if (std::find(host.begin(), host.end(), 1) == host.end()) host.clear();
    return host;
}

}  // namespace

std::vector<char> hostTracks(const KeyframeTracks& tracks, Interp interp) {
    return flagTracks(tracks.tracks(), tracks.keys.size(), [&](std::size_t j) {
        const std::size_t k0 = tracks.keyOffsets[j], k1 = tracks.keyOffsets[j + 1];
        bool ok = timesOnDevice(tracks.times, k0, k1);
        if (ok && interp == Interp::cubicspline && k1 - k0 >= 2)
            for (std::size_t k = k0; ok && k + 1 < k1; ++k) {
                const double d = tracks.times[k + 1] - tracks.times[k];
                ok = maxAbs(tracks.keys[k]) <= kDeviceMaxTerm && maxAbs(tracks.keys[k + 1]) <= kDeviceMaxTerm &&
                     d * maxAbs(tracks.outTangents[k]) <= kDeviceMaxTerm &&
                     d * maxAbs(tracks.inTangents[k + 1]) <= kDeviceMaxTerm;
            }
        return !ok;
    });
}

void sampleTracksOnHost(const KeyframeTracks& tracks, std::span<const std::uint32_t> qoff, std::span<const double> qt,
                        std::span<Quat> out, TrackOptions opt, const std::vector<char>& host) {
    for (std::size_t j = 0; j < host.size(); ++j) {
        if (!host[j] || qoff[j + 1] == qoff[j]) continue;
        const std::size_t k0 = tracks.keyOffsets[j], nk = tracks.keyOffsets[j + 1] - k0;
        const std::size_t g0 = qoff[j], nq = qoff[j + 1] - g0;
        const std::uint32_t ko[2] = {0, std::uint32_t(nk)}, qo[2] = {0, std::uint32_t(nq)};
        KeyframeTracks one{ko, tracks.times.subspan(k0, nk), tracks.keys.subspan(k0, nk)};
        if (opt.interp == Interp::cubicspline) {
            one.inTangents = tracks.inTangents.subspan(k0, nk);
            one.outTangents = tracks.outTangents.subspan(k0, nk);
        }
        try {
            cpu::sampleTracks<float>(one, qo, qt.subspan(g0, nq), out.subspan(g0, nq), opt);
        } catch (const TrackRangeError& e) {  // named as in the whole call
            throw detail::trackRangeError("sampleTracks", tracks, j, g0 + e.query, e.time, e.fraction);
        }
    }
}

void splineSegment(const RotationSplines& s, std::size_t j, std::size_t k, Vec3d all[6]) {
    const Vec3d* c = &s.coeffs[3 * (k - j)];
    const double h = s.times[k + 1] - s.times[k];
    auto at = [&](auto f) {
        return Vec3d{f(c[0].x, c[1].x, c[2].x), f(c[0].y, c[1].y, c[2].y), f(c[0].z, c[1].z, c[2].z)};
    };
    all[0] = c[0];
    all[1] = c[1];
    all[2] = c[2];
    all[3] = at([&](double a, double b, double) { return 3 * a * h + b; });
    all[4] = at([&](double a, double b, double d1) { return (3 * a * h + 2 * b) * h + d1; });
    all[5] = at([&](double a, double b, double d1) { return ((a * h + b) * h + d1) * h; });
}

std::vector<char> hostSplineTracks(const RotationSplines& s, bool withRates) {
    // The powers of the segment time multiplying each of the 6 device vectors (c3, c2, c1, e2, e1, R).
    const int power[6] = {3, 2, 1, 2, 1, 0};
    return flagTracks(s.tracks(), s.keys.size(), [&](std::size_t j) {
        const std::size_t k0 = s.keyOffsets[j], k1 = s.keyOffsets[j + 1];
        bool ok = timesOnDevice(s.times, k0, k1);
        for (std::size_t k = k0; ok && k + 1 < k1; ++k) {
            Vec3d all[6];
            splineSegment(s, j, k, all);
            const double h = s.times[k + 1] - s.times[k], hp[4] = {1, h, h * h, h * h * h};
            for (int i = 0; i < 6 && ok; ++i)
                for (double v : {all[i].x, all[i].y, all[i].z}) {
                    const double a = std::fabs(v), term = a * hp[power[i]];
                    // Finite in float32 with room for the kernel's products; where float32 keeps
                    // less than its 24 bits (below 2^-100, a flushed subnormal at worst) the term
                    // must not matter (1e-9 rad).
                    ok = ok && a <= kDeviceMaxTerm && term <= kDeviceMaxTerm &&
                         (a >= 0x1p-100 || term <= 1e-9 || a == 0);
                }
            if (ok && withRates) {  // the rate's and acceleration's terms (rad/s, rad/s^2) and the rate squared
                double r1 = 0, r2 = 0;
                for (int c = 0; c < 3; ++c) {
                    const double c3 = std::fabs((&all[0].x)[c]), c2 = std::fabs((&all[1].x)[c]),
                                 c1 = std::fabs((&all[2].x)[c]);
                    r1 = std::max(r1, c1 + 2 * c2 * h + 3 * c3 * h * h);
                    r2 = std::max(r2, 2 * c2 + 6 * c3 * h);
                }
                ok = r1 * r1 <= 1e36 && r2 <= 1e36;
            }
        }
        return !ok;
    });
}

void sampleSplineOnHost(const RotationSplines& s, std::size_t j, std::size_t g, double t, Extrapolate ex, Quat& q,
                        Vec3* rate, Vec3* acc) {
    Quatd qd;
    Vec3d rd{0, 0, 0}, ad{0, 0, 0};
    detail::sampleSplineAt(s, j, t, ex, qd, rate ? &rd : nullptr, acc ? &ad : nullptr);
    q = {float(qd.x), float(qd.y), float(qd.z), float(qd.w)};
    if (rate) *rate = {float(rd.x), float(rd.y), float(rd.z)};
    if (acc) *acc = {float(ad.x), float(ad.y), float(ad.z)};
    bool finite = std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z) && std::isfinite(q.w);
    for (const Vec3* v : {rate, acc})
        if (v) finite = finite && std::isfinite(v->x) && std::isfinite(v->y) && std::isfinite(v->z);
    if (!finite) {
        const std::size_t k0 = s.keyOffsets[j], k1 = s.keyOffsets[j + 1];
        char b[400];
        std::snprintf(b, sizeof b,
                      "quatvk::sampleRotationSplines: query %zu at time %.17g of track %zu (keys [%.17g, %.17g]): the "
                      "sample, its rate or acceleration does not fit float32 (3.4e38); cpu::sampleRotationSplines "
                      "gives it in double",
                      g, t, j, s.times[k0], s.times[k1 - 1]);
        throw InvalidArgument(b);
    }
}

}  // namespace quatvk::ops
