// slerp.glsl: SLERP and NLERP on the GPU (included by slerp*.comp). Layout x, y, z, w as in quat.glsl.
//
// Conventions (the same as the CPU reference, host/src/cpu/slerp.cpp):
//  - Inputs are normalised first (q / |q|); a zero quaternion gives NaNs.
//  - Shortest arc: if dot(q0, q1) < 0 interpolate towards -q1. dot = 0 (exactly 180 degrees apart
//    as rotations; the arc is not unique): q1 is used as given. -0.0 counts as 0.
//  - t outside [0, 1] extrapolates along the same great arc.
//
// Fast path (t in [0, 1]): a trig-free polynomial in the style of Eberly ("A Fast and Accurate
// Algorithm for Computing SLERP", 2011), applied to the HALF angle. With theta the angle between
// the unit 4-vectors a and b (cos theta = d = dot(a, b) in [0, 1] after the sign flip) and
// phi = theta / 2 (c = cos phi = sqrt((1 + d) / 2) in [0.7071, 1]):
//     slerp = s0 a + s1 b,  s0 = sin((1 - t) theta) / sin theta,  s1 = sin(t theta) / sin theta
//     sin(tau phi) / sin(phi) = f(tau, c)  and  sin theta = 2 sin(phi) c, so
//     s0 = f(2 - 2t, c) / (2c),  s1 = f(2t, c) / (2c),   tau in [0, 2].
// f is expanded in u = c - 1 in [-0.293, 0] as Eberly's nested product
//     f = tau (1 + u (A1 tau^2 - B1) (1 + u (A2 tau^2 - B2) (1 + u (A3 tau^2 - B3) (1 + u (A4 tau^2 - B4)))))
// The Taylor series has A_i = 1 / (i (2i + 1)), B_i = i / (2i + 1). The constants below were refitted
// (minimax, Lawson-weighted Gauss-Newton over a 241 x 241 grid of tau in [0, 2] and phi in
// [0, pi/4], error weighted by 1 / (2c) so that it is the error of s0 and s1) under the constraints
// B1 = 4 A1 - 1 and B2 = 4 A2, which make f(0, c) = 0 and f(2, c) = 2c exactly (so t = 0 and t = 1
// need no special case). See tools/fit_slerp_poly.cpp. Approximation error of s0, s1 in exact
// arithmetic: 5.0e-8 (checked on a 1001 x 1001 grid); float32 evaluation adds about 1e-7.
// Degree 4 in u; the unrefitted Taylor form needs degree 7 for the same accuracy.
#ifndef QUATVK_SLERP_GLSL
#define QUATVK_SLERP_GLSL

#include "quat.glsl"

const float QVK_SLERP_A1 = 0.3333333116065505;
const float QVK_SLERP_B1 = 4.0 * QVK_SLERP_A1 - 1.0;  // exact in float
const float QVK_SLERP_A2 = 0.10005356886916232;
const float QVK_SLERP_B2 = 4.0 * QVK_SLERP_A2;        // exact in float
const float QVK_SLERP_A3 = 0.046436648115570869;
const float QVK_SLERP_B3 = 0.41727175217704043;
const float QVK_SLERP_A4 = 0.036738379323465645;
const float QVK_SLERP_B4 = 0.60165206886507516;

// (s0, s1) for unit a, b with d = dot(a, b) in [0, 1] and t in [0, 1].
vec2 qvk_slerp_weights_poly(float d, float t) {
    float r = inversesqrt(2.0 + 2.0 * d);  // 1 / (2 cos phi)
    float u = (1.0 + d) * r - 1.0;         // cos phi - 1
    vec2 tau = vec2(2.0 - 2.0 * t, 2.0 * t);
    vec2 t2 = tau * tau;
    vec2 acc = 1.0 + u * (QVK_SLERP_A4 * t2 - QVK_SLERP_B4);
    acc = 1.0 + (u * (QVK_SLERP_A3 * t2 - QVK_SLERP_B3)) * acc;
    acc = 1.0 + (u * (QVK_SLERP_A2 * t2 - QVK_SLERP_B2)) * acc;
    vec2 tr = tau * r;
    return tr + tr * ((u * (QVK_SLERP_A1 * t2 - QVK_SLERP_B1)) * acc);
}

// (s0, s1) for unit a, b with dot(a, b) >= 0 and any finite t: the angle from the chord lengths
// (accurate near 0), our own sin, a series where theta * max(1, |t|, |1 - t|) < 1e-3.
vec2 qvk_slerp_weights_general(vec4 a, vec4 b, float t) {
    float theta = 2.0 * qvk_atan2(length(a - b), length(a + b));
    float t0 = 1.0 - t;
    float m = max(1.0, max(abs(t), abs(t0)));
    if (theta * m < 1e-3) {
        float th2 = theta * theta * (1.0 / 6.0);
        return vec2(t0 + t0 * ((1.0 - t0 * t0) * th2), t + t * ((1.0 - t * t) * th2));
    }
    float inv = 1.0 / qvk_sincos(theta).x;
    return vec2(qvk_sincos(t0 * theta).x, qvk_sincos(t * theta).x) * inv;
}

// Normalisation and the shortest-arc sign: q0 * ra and q1 * rb are the unit inputs to interpolate
// (rb < 0 where dot(q0, q1) < 0); returns d = cos theta in [0, 1].
float qvk_slerp_prepare(vec4 q0, vec4 q1, out float ra, out float rb) {
    ra = inversesqrt(dot(q0, q0));
    rb = inversesqrt(dot(q1, q1));
    float d = dot(q0, q1) * (ra * rb);
    rb = d < 0.0 ? -rb : rb;
    return min(abs(d), 1.0);
}

// SLERP of q0 / |q0| and q1 / |q1| for t in [0, 1] (the polynomial only).
vec4 qvk_slerp01(vec4 q0, vec4 q1, float t) {
    q0 = qvk_rescale(q0);
    q1 = qvk_rescale(q1);
    float ra, rb;
    float d = qvk_slerp_prepare(q0, q1, ra, rb);
    vec2 s = qvk_slerp_weights_poly(d, t);
    return q0 * (s.x * ra) + q1 * (s.y * rb);
}

// SLERP of q0 / |q0| and q1 / |q1| for any t (shortest arc, see the conventions above).
// extrapolate = false promises t in [0, 1]. lavapipe runs both sides of every branch (masked), so
// kernels make `extrapolate` a specialization constant, true only where some t is outside [0, 1].
vec4 qvk_slerp(vec4 q0, vec4 q1, float t, bool extrapolate) {
    q0 = qvk_rescale(q0);  // components of any finite size (see qvk_rescale in quat.glsl)
    q1 = qvk_rescale(q1);
    float ra, rb;
    float d = qvk_slerp_prepare(q0, q1, ra, rb);
    vec2 s = qvk_slerp_weights_poly(d, clamp(t, 0.0, 1.0));
    if (extrapolate) {
        vec2 g = qvk_slerp_weights_general(q0 * ra, q1 * rb, t);
        s = (t >= 0.0 && t <= 1.0) ? s : g;  // NaN t: g (NaN)
    }
    return q0 * (s.x * ra) + q1 * (s.y * rb);
}

// NLERP: normalize((1 - t) a + t b) of the normalised inputs, shortest arc. Cheaper than SLERP
// but not constant speed.
vec4 qvk_nlerp(vec4 q0, vec4 q1, float t) {
    q0 = qvk_rescale(q0);
    q1 = qvk_rescale(q1);
    float ra = inversesqrt(dot(q0, q0)), rb = inversesqrt(dot(q1, q1));
    if (dot(q0, q1) < 0.0) rb = -rb;
    vec4 m = q0 * ((1.0 - t) * ra) + q1 * (t * rb);
    return m * inversesqrt(dot(m, m));
}

// ---- unusable inputs (the pairs kernel's flag, Context::lastInputFlag) ---------------------------
// Nonzero when a pair cannot be interpolated: a component of q0 or q1 is NaN or infinite, q0 or q1
// is all zero (every component +0 or -0), or t is NaN or infinite. Tested on the bits only, so no
// floating-point optimisation can fold it away and no rounding is involved: with a = the bits of x
// without the sign (floatBitsToUint(x) & 0x7fffffff), x is NaN or infinite iff its exponent field
// is all ones ((bits & 0x7f800000) == 0x7f800000, the test of shaders/convert.comp) iff
// a >= 0x7f800000, and x is +-0 iff a == 0. The largest a of a quaternion decides both.
// (Indicative, lavapipe on a busy 2-core machine: this form, folded over the 4 pairs of an
// invocation, left the SLERP kernel's device time unchanged; a per-pair any(equal(...)) form of
// the same test made it about 45 % slower.)
// It is a superset of (here: equal to) what the Python binding's host checks reject
// (python/src/module.cpp checkQuats, checkFinite):
//  - checkQuats rejects q when n2 = sum of double(q_i)^2 is non-finite or zero. A finite float
//    is below 2^128, its square in double below 2^256 and the sum of four below 2^258: finite. So
//    n2 is non-finite exactly when some q_i is NaN or infinite (its exponent bits all ones): flagged.
//    n2 is a sum of non-negative terms, so it is zero exactly when every double(q_i)^2 is zero;
//    the smallest non-zero float, 2^-149, squares to 2^-298, above the smallest double (2^-1074),
//    so the square is zero only for q_i = +-0: all four +-0 is flagged.
//  - checkFinite rejects t when it is NaN or infinite: its exponent bits all ones, flagged.
// The loads cannot turn a rejected value into an accepted one: NaN and infinity stay NaN and
// infinity, +-0 stays +-0 (a device that flushed subnormal inputs to zero would flag a quaternion
// of subnormals, which the host accepts: a false alarm, after which the host checks run and pass).
// The test is split so that a kernel folds it over several pairs with three operations a pair:
// qvk_slerp_magnitudes gives (the largest, the smallest) of a pair's per-quaternion magnitude
// maxima and t's magnitude bits; fold them with max / min; qvk_slerp_unusable decides at the end.
uvec2 qvk_slerp_magnitudes(vec4 q0, vec4 q1, float t) {
    uvec4 a0 = floatBitsToUint(q0) & 0x7fffffffu, a1 = floatBitsToUint(q1) & 0x7fffffffu;
    uint m0 = max(max(a0.x, a0.y), max(a0.z, a0.w)), m1 = max(max(a1.x, a1.y), max(a1.z, a1.w));
    return uvec2(max(max(m0, m1), floatBitsToUint(t) & 0x7fffffffu), min(m0, m1));
}
// hi: the largest magnitude bits seen (NaN or infinity: >= 0x7f800000); lo: the smallest
// quaternion maximum seen (an all-zero quaternion: 0). Start a fold at uvec2(0, 0xffffffff).
bool qvk_slerp_unusable(uvec2 m) { return m.x >= 0x7f800000u || m.y == 0u; }

#endif
