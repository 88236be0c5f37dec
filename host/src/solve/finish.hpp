// The host finish of Horn's absolute orientation and of the quaternion mean, shared by the GPU
// path (float partial sums from the device, combined in double) and the CPU reference (double
// sums of exactly centred data). Internal: not installed.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>

#include "quatvk/align.hpp"

namespace quatvk::solve {

/// Weighted sums of one alignment problem, relative to shift points (any points; the closer to
/// the centroids, the less the host's centring cancels): d_a = a - shiftA, d_b = b - shiftB.
struct HornSums {
    double w = 0;                                 ///< sum w
    double sa[3] = {0, 0, 0};                     ///< sum w d_a
    double sb[3] = {0, 0, 0};                     ///< sum w d_b
    double sab[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};  ///< sum w d_a[k] d_b[l], at 3k + l
    double saa = 0, sbb = 0;                      ///< sum w |d_a|^2, sum w |d_b|^2
    Vec3d shiftA{0, 0, 0}, shiftB{0, 0, 0};

    /// Adds a partial in the device layout (kHornPartialFloats floats, see shaders/align.comp).
    void addPartial(const float* p) {
        w += p[0];
        for (int k = 0; k < 3; ++k) sa[k] += p[1 + k], sb[k] += p[4 + k];
        for (int k = 0; k < 9; ++k) sab[k] += p[7 + k];
        saa += p[16];
        sbb += p[17];
    }
};
/// Floats per partial in the device layout (5 vec4): w, sa[3], sb[3], sab[9], saa, sbb, 2 pads.
inline constexpr std::uint32_t kHornPartialFloats = 20;
/// Grouped mode (6 vec4, sums about the group's running means, so sa = sb = 0):
/// w, distinct source points (0 to 3), saa, sbb | sab row 0, raw | row 1, pad | row 2, pad |
/// mean of a, pad | mean of b, pad. The means are relative to the group's first points (its
/// origins, see GroupOrigins); raw is sum w (|d_a|^2 + |d_b|^2) of the blocks before centring.
inline constexpr std::uint32_t kHornGroupPartialFloats = 24;

/// Where a grouped partial's means are relative to: group g's first source and target points,
/// a[offsets[g]] and b[offsets[g]] (none for an empty group). Null: the origin.
struct GroupOrigins {
    const Vec3* a = nullptr;
    const Vec3* b = nullptr;
    const std::uint32_t* offsets = nullptr;  ///< offsets[0] belongs to the first partial
    Vec3d originA(std::size_t g) const { return offsets[g + 1] > offsets[g] ? load(a[offsets[g]]) : Vec3d{0, 0, 0}; }
    Vec3d originB(std::size_t g) const { return offsets[g + 1] > offsets[g] ? load(b[offsets[g]]) : Vec3d{0, 0, 0}; }
    static Vec3d load(const Vec3& v) { return {v.x, v.y, v.z}; }
};

/// Set (internally, never returned) on a result whose float32 sums cancelled more than
/// kMaxCancellation allows: the caller solves that problem again in double.
inline constexpr std::uint32_t kAlignImprecise = 1u << 31;
/// The largest ratio of the sums' size before centring to the centred spread for which the
/// float32 sums keep the accuracy contract (kAlignRotationTol, tolerances.hpp); above it a problem
/// is reduced again (about its weighted centroid, or in double on the host).
inline constexpr double kMaxCancellation = 4.0;

/// The cancellation ratio of one problem's sums (about any shift): (saa + sbb) over the centred
/// spreads; 1 for sums about the centroid, infinite where nothing is left after centring.
inline double cancellation(const HornSums& s) {
    if (!(s.w > 0) || !(s.saa + s.sbb > 0)) return 1;
    double ca = 0, cb = 0;
    for (int k = 0; k < 3; ++k) ca += s.sa[k] * s.sa[k], cb += s.sb[k] * s.sb[k];
    const double centred = s.saa + s.sbb - (ca + cb) / s.w;
    return centred > 0 ? (s.saa + s.sbb) / centred : HUGE_VAL;
}
/// Residual pass (1 vec4): w, sum w |residual|^2, 2 pads.
inline constexpr std::uint32_t kHornResidualFloats = 4;

/// The sums of one group from its partial in the grouped layout (its means relative to originA,
/// originB); `distinct` gets the device's count of distinct source points with positive weight
/// (at most 3).
inline HornSums groupSums(const float* p, int& distinct, const Vec3d& originA = {0, 0, 0},
                          const Vec3d& originB = {0, 0, 0}) {
    HornSums s;
    s.w = p[0];
    distinct = int(p[1]);
    s.saa = p[2];
    s.sbb = p[3];
    for (int k = 0; k < 3; ++k)
        for (int l = 0; l < 3; ++l) s.sab[3 * k + l] = p[4 + 4 * k + l];
    s.shiftA = {originA.x + p[16], originA.y + p[17], originA.z + p[18]};
    s.shiftB = {originB.x + p[20], originB.y + p[21], originB.z + p[22]};
    return s;
}

/// R, t, s, rmsd, eigenvalues and flags from the sums. fewPoints: the caller found fewer than 3
/// distinct source points with positive weight. fast: try topEigenSym4 first (Jacobi where it
/// declines); else Jacobi alone (the CPU reference).
AlignResult finishAlign(const HornSums& s, bool fitScale, bool fewPoints, bool fast = false);

/// Weighted sums of one mean problem over normalised quaternions q (x, y, z, w order).
struct MeanSums {
    double w = 0;  ///< sum w
    double m[10] = {0, 0, 0, 0, 0,
                    0, 0, 0, 0, 0};  ///< sum w q_i q_j, upper triangle row by row: xx xy xz xw yy yz yw zz zw ww

    void addPartial(const float* p) {
        w += p[0];
        for (int k = 0; k < 10; ++k) m[k] += p[1 + k];
    }
};
/// Floats per partial: w, m[10], one pad.
inline constexpr std::uint32_t kMeanPartialFloats = 12;

/// The mean from the sums; count = number of quaternions (0 flags kAlignFewPoints). fast: as in
/// finishAlign.
MeanResult finishMean(const MeanSums& s, std::size_t count, bool fast = false);

/// finishAlign(groupSums(p), fitScale, distinct < 3, true) for `count` partials in the grouped
/// layout at `partials`, into out[0 .. count): four groups at a time in vector lanes
/// (host/src/solve/finish_batch.cpp); the rare groups that leave the fast path (flags, ties, no
/// convergence) go through finishAlign itself.
/// isa: -1 the best build for this CPU, 0 the baseline build, 1 the AVX2 build (where the CPU has
/// it; tests run both).
/// origins: where the means are relative to (null: the origin). A group whose partial shows more
/// cancellation than kMaxCancellation gets kAlignImprecise (its other fields as computed).
void finishAlignGroups(const float* partials, std::size_t count, bool fitScale, AlignResult* out, int isa = -1,
                       const GroupOrigins* origins = nullptr);
/// finishMean of `count` partials (kMeanPartialFloats each) at `partials`, group g of them with
/// offsets[g + 1] - offsets[g] quaternions, into out[0 .. count): four at a time in vector lanes
/// (finish_batch.cpp), the rare ones that leave the fast path (flags, ties) through finishMean.
/// isa as finishAlignGroups.
void finishMeanGroups(const float* partials, const std::uint32_t* offsets, std::size_t count, MeanResult* out,
                      int isa = -1);
/// Whether finishAlignGroups has an AVX2 build for this CPU.
bool finishAlignGroupsHasAvx2();

/// Whether the source points with positive weight (all, if w is null) include 3 distinct ones.
/// Scans only until it finds them (three reads for typical data).
template <class T> bool threeDistinct(const Vec3T<T>* p, const T* w, std::size_t n) {
    const Vec3T<T>* first = nullptr;
    const Vec3T<T>* second = nullptr;
    auto same = [](const Vec3T<T>* a, const Vec3T<T>* b) { return a->x == b->x && a->y == b->y && a->z == b->z; };
    for (std::size_t i = 0; i < n; ++i) {
        if (w && !(w[i] > T(0))) continue;
        const Vec3T<T>* c = p + i;
        if (!first) first = c;
        else if (same(c, first)) continue;
        else if (!second) second = c;
        else if (!same(c, second)) return true;
    }
    return false;
}

}  // namespace quatvk::solve
