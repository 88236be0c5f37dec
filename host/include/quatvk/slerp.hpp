// Spherical linear interpolation (SLERP), normalised linear interpolation (NLERP) and keyframe
// tracks (declared in quatvk/tracks.hpp): the GPU path (quatvk::gpu, float32, Context first) and the double
// CPU reference (quatvk::cpu, float or double spans, double arithmetic) with the same signatures.
//
// Semantics (both paths):
//  - Non-unit inputs are NORMALISED first: slerp(q0, q1, t) interpolates q0/|q0| and q1/|q1|, and
//    the result is a unit quaternion. A zero (or non-finite) quaternion gives NaNs.
//  - Shortest arc: if dot(q0, q1) < 0 the interpolation goes towards -q1, so the result at t = 1
//    is -q1/|q1| (the same rotation as q1). At dot(q0, q1) = 0 exactly (the two rotations are 180
//    degrees apart and the arc is not unique) q1 is used as given, never -q1; a dot of -0.0 counts
//    as 0. Within float rounding of 180 degrees (|dot| below about 1e-7) the GPU, which computes
//    the dot product in float32, may take the other arc; compare::slerp accepts either there.
//  - t = 0 gives q0/|q0| and t = 1 the sign-adjusted q1/|q1|, within the accuracy bound below
//    (in practice a few float ulp), not bit for bit: the inputs are normalised in float32.
//  - t outside [0, 1] extrapolates along the same great arc (constant angular speed); t must be
//    finite with |t| <= kSlerpMaxT, else InvalidArgument naming the index (both paths).
//    On the GPU with a t per item the kernel checks t (the host reads t only where it reports
//    one out of range), so when that error is thrown `out` may already hold results.
//  - Quaternion components of any finite float32 size are fine (scaled before squaring).
//  - NLERP: normalize((1 - t) a + t b) of the normalised inputs with the same shortest-arc rule.
//    Cheaper than SLERP but NOT constant speed (equal steps in t give unequal angles, except
//    that t = 0.5 is the midpoint by symmetry); it equals SLERP at t = 0, 0.5 and 1.
//  - Shapes: out.size() = N; q0, q1 and t each have N elements or one (broadcast): N pairs with N
//    times, one pair with N times, one time for N pairs.
//
// Accuracy of the GPU path against the double reference, every component, unit inputs:
//    t in [0, 1]:      <= kSlerpTol = 1e-6 (measured max 3.7e-7 on lavapipe over 4M random pairs
//                      and the edge cases, near 0 and 180 degrees included); the polynomial's own
//                      approximation error is 5.0e-8, the rest is float32 rounding.
//    t outside [0, 1]: <= kSlerpTol * max(1, |t|, |1 - t|) (extrapolation amplifies rounding).
//    NLERP: <= kSlerpTol.
// The GPU path is Eberly's trig-free polynomial SLERP on the half angle (shaders/slerp.glsl, degree 4,
// coefficients refitted by tools/fit_slerp_poly.cpp); extrapolation uses accurate own atan2 / sin
// (lavapipe's built-in acos and atan are not accurate enough).
//
// Keyframe tracks (scipy's Slerp semantics and glTF's samplers, batched, double times):
// quatvk/tracks.hpp, included here.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "quatvk/context.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/tolerances.hpp"
#include "quatvk/tracks.hpp"
#include "quatvk/types.hpp"

namespace quatvk {

namespace detail {
struct ImplAccess;  // reaches Impl for the library's own code (internal)
}  // namespace detail

// kSlerpTol (the accuracy bound above) and kSlerpArcEps (the |dot| below which either arc is
// accepted) are in quatvk/tolerances.hpp, included here.
/// slerp / nlerp take times t with |t| <= kSlerpMaxT (2^16): a NaN, infinite or larger t is an
/// InvalidArgument naming its index, on the GPU and the CPU alike (extrapolation beyond that many
/// arc lengths has no float32 accuracy left: the bound is kSlerpTol * |t|).
inline constexpr double kSlerpMaxT = 65536.0;

}  // namespace quatvk

namespace quatvk::cpu {

template <class T>
void slerp(std::span<const QuatT<T>> q0, std::span<const QuatT<T>> q1, std::span<const T> t, std::span<QuatT<T>> out);
template <class T>
void nlerp(std::span<const QuatT<T>> q0, std::span<const QuatT<T>> q1, std::span<const T> t, std::span<QuatT<T>> out);
/// One SLERP / NLERP in double (the reference of the batched functions). shortest = false
/// interpolates towards q1 as given, the long way round where dot(q0, q1) < 0.
Quatd slerpOne(const Quatd& q0, const Quatd& q1, double t, bool shortest = true);
Quatd nlerpOne(const Quatd& q0, const Quatd& q1, double t, bool shortest = true);

}  // namespace quatvk::cpu

namespace quatvk::gpu {

void slerp(Context& ctx, std::span<const Quat> q0, std::span<const Quat> q1, std::span<const float> t,
           std::span<Quat> out);
void nlerp(Context& ctx, std::span<const Quat> q0, std::span<const Quat> q1, std::span<const float> t,
           std::span<Quat> out);

/// The same operations with device buffers kept from call to call, for repeated work (every frame
/// of an animation, benchmarks). The free functions above allocate fresh buffers per call; on
/// direct-mapped devices such as lavapipe the first touch of fresh memory (page faults) costs
/// more than the kernel itself, and a workspace avoids it after its first call. It holds at most
/// one submit's worth of device memory (the device's per-batch budget) and grows as needed. On
/// devices that need staging copies it behaves like the free functions. It holds the Context's
/// implementation, so moving the Context (construction or assignment) keeps it working; destroy
/// it before the Context that last holds that implementation. Not thread-safe (one workspace per
/// thread).
class SlerpWorkspace {
public:
    explicit SlerpWorkspace(Context& ctx);
    ~SlerpWorkspace();
    SlerpWorkspace(SlerpWorkspace&&) noexcept;
    SlerpWorkspace& operator=(SlerpWorkspace&&) noexcept;
    SlerpWorkspace(const SlerpWorkspace&) = delete;
    SlerpWorkspace& operator=(const SlerpWorkspace&) = delete;

    void slerp(std::span<const Quat> q0, std::span<const Quat> q1, std::span<const float> t, std::span<Quat> out);
    void nlerp(std::span<const Quat> q0, std::span<const Quat> q1, std::span<const float> t, std::span<Quat> out);
    void sampleTracks(const KeyframeTracks& tracks, std::span<const std::uint32_t> queryOffsets,
                      std::span<const double> queryTimes, std::span<Quat> out, TrackOptions options = {});
    void sampleTracks(const KeyframeTracks& tracks, std::span<const std::uint32_t> queryOffsets,
                      std::span<const double> queryTimes, std::span<Quat> out, bool clamp);
    /// Device memory held, in bytes.
    std::size_t bytes() const;

    struct Impl;

private:
    friend struct detail::ImplAccess;
    std::unique_ptr<Impl> impl_;
};

}  // namespace quatvk::gpu

namespace quatvk::compare {

/// Max component difference of a float SLERP (NLERP) result from the double reference of the
/// same inputs. Where the shortest arc is ambiguous (|dot| of the normalised inputs below
/// kSlerpArcEps), the nearer of the two arcs' results counts.
double slerp(const Quat& got, const Quatd& q0, const Quatd& q1, double t);
double nlerp(const Quat& got, const Quatd& q0, const Quatd& q1, double t);

}  // namespace quatvk::compare
