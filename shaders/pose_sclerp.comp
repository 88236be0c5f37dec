#version 450
#extension GL_GOOGLE_include_directive : require
// Screw linear interpolation of poses, a o (a^-1 o b)^t (quatvk/pose_motion.hpp: poseSclerp, and
// posePow as poseSclerp(identity, T, t)), one item per invocation, storage buffers
// (ops::runElementwise; host side host/src/ops/pose_motion.cpp). Bindings, in order:
//   0: a (7 floats an item), 1: b (7 floats), 2: t (float), 3: out (7 floats); bcast bit k: binding
//   k holds one element for every item.
// The host computes items with |t| > kSclerpDeviceMaxT again in double.
#include "common.glsl"
#include "quat.glsl"
#define QVK_POSE_MATH_ONLY 1
#include "pose.glsl"

layout(std430, binding = 0) readonly buffer A { float a[]; };
layout(std430, binding = 1) readonly buffer B { float b[]; };
layout(std430, binding = 2) readonly buffer T { float tv[]; };
layout(std430, binding = 3) writeonly buffer O { float o[]; };

// The largest magnitude bits of v (non-finite: >= 0x7f800000).
uint bits4(vec4 v) {
    uvec4 u = floatBitsToUint(v) & 0x7fffffffu;
    return max(max(u.x, u.y), max(u.z, u.w));
}
uint bits3(vec3 v) {
    uvec3 u = floatBitsToUint(v) & 0x7fffffffu;
    return max(max(u.x, u.y), u.z);
}

// d^t of the relative motion (qd unit, w >= 0; td): exp(t log d) in scipy's exponential
// coordinates. log: the rotation vector phi = theta u, v = J_l(phi)^-1 td (qvk_pose_to_exp's
// formula, the series below 0.25 rad; (theta/2) cot(theta/2) = h w / s exact at pi). exp: the
// rotation by t theta about u straight from the half angle t h (no rotation vector in between),
// the translation J_l(t phi) (t v) (qvk_pose_jl).
void powUnit(vec4 qd, vec3 td, float t, out vec4 q, out vec3 tp) {
    float s = length(qd.xyz);
    float h = qvk_atan2(s, qd.w);
    float th = 2.0 * h;
    vec3 phi = s > 0.0 ? qd.xyz * (th / s) : vec3(0.0);
    float t2 = th * th;
    float c2 = th < 0.25 ? (1.0 / 12.0) + t2 * ((1.0 / 720.0) + t2 * (1.0 / 30240.0)) : (1.0 - h * qd.w / s) / t2;
    vec3 v = td - 0.5 * cross(phi, td) + c2 * (phi * dot(phi, td) - t2 * td);
    vec2 sc = qvk_sincos(t * h);
    q = vec4(s > 0.0 ? qd.xyz * (sc.x / s) : vec3(0.0), sc.y);
    tp = qvk_pose_jl(t * phi, t * v);
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.n) return;
    uint ia = (pc.bcast & 1u) != 0u ? 0u : 7u * i, ib = (pc.bcast & 2u) != 0u ? 0u : 7u * i;
    float t = tv[(pc.bcast & 4u) != 0u ? 0u : i];
    vec4 qa = vec4(a[ia], a[ia + 1u], a[ia + 2u], a[ia + 3u]);
    vec3 ta = vec3(a[ia + 4u], a[ia + 5u], a[ia + 6u]);
    vec4 qb = vec4(b[ib], b[ib + 1u], b[ib + 2u], b[ib + 3u]);
    vec3 tb = vec3(b[ib + 4u], b[ib + 5u], b[ib + 6u]);
    uint bits = max(max(bits4(qa), bits3(ta)), max(max(bits4(qb), bits3(tb)), floatBitsToUint(t) & 0x7fffffffu));
    qa = qvk_normalize(qa);
    qb = qvk_normalize(qb);
    vec4 ca = qvk_conj(qa);
    vec4 qd = qvk_canonical(qvk_normalize(qvk_mul(ca, qb)));
    vec3 td = qvk_rotate(ca, tb - ta);
    vec4 qp;
    vec3 tp;
    powUnit(qd, td, t, qp, tp);
    vec4 q = qvk_canonical(qvk_normalize(qvk_mul(qa, qp)));
    vec3 r = ta + qvk_rotate(qa, tp);
    // non-finite input (or a zero quaternion: NaN already): all NaN
    bool bad = bits >= 0x7f800000u;
    float nan = uintBitsToFloat(0x7fc00000u);
    float res[7] = float[7](q.x, q.y, q.z, q.w, r.x, r.y, r.z);
    for (uint c = 0u; c < 7u; ++c) o[7u * i + c] = bad ? nan : res[c];
}
