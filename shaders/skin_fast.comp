#version 450
#extension GL_GOOGLE_include_directive : require
// Skinning, the fast data path (quatvk/skin.hpp; host side: host/src/ops/skin.cpp; skin.comp is the
// plain variant, for devices without shaderInt64 or scalar block layout, and has the maths in
// words). Each invocation skins 4 consecutive vertices of one character, so that every stream
// fills whole 16-byte texels: 4 vertices = 3 texels, their 4 K bone indices and 4 K weights = K
// texels each; the 4 results are written as one 48-byte record (io.glsl). All inputs are read
// through RGBA32F texel views (lavapipe lowers storage-buffer loads to per-lane loops; texel loads
// are vectorised); the bone indices travel as the bits of the texels' floats. K and the method
// are specialization constants, so that the loops unroll and the other method's code goes away.
// n is a multiple of 4 except in the one padded group of a chunk's last n % 4 vertices.
// Bindings, in order:
//   0: vertices (texels), 1: bone indices (texels, uint bits), 2: weights (texels),
//   3: the bones of the call's group of characters (2 texels a bone: the unit quaternion and
//      (t, 0), or the real and dual parts), the character's first at texel pc.bone,
//   4: out (4 Vec3 per invocation),
//   5: flag: this dispatch's word, ORed with 1 where a skinned point of the first n is not finite
//      (a dual-quaternion blend with a zero real part writes NaN; large inputs overflow float32).
#define QVK_FAST 1
#include "io.glsl"

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint K = 4u;       // influences per vertex, 1 to 8
layout(constant_id = 2) const uint METHOD = 0u;  // 0 linear blend, 1 dual quaternion

layout(push_constant) uniform Push {
    uint n;      // vertices in this dispatch (clear: flag words)
    uint bone;   // the character's first bone texel in binding 3
    uint clear;  // 1: the dispatch that zeroes flags[0 .. n) (one word per invocation)
} pc;

QVK_IN4(0, inV)
QVK_IN4(1, inI)
QVK_IN4(2, inW)
QVK_IN4(3, inB)
QVK_OUT_VEC3X4(4, outV)
layout(std430, binding = 5) buffer Flag { uint flags[]; };

bool bad3(vec3 v) {
    uvec3 a = floatBitsToUint(v) & 0x7fffffffu;
    return max(max(a.x, a.y), a.z) >= 0x7f800000u;
}

// Linear blend: sum w_k (R_k v + t_k), R_k v as q_k v q_k* (2 texels a bone where the 3 x 4 matrix
// takes 3: on lavapipe a texel load costs more than the rotation's arithmetic).
vec3 skinLbs(vec3 v, uint f0, float iv[32], float wv[32]) {
    vec3 p = vec3(0.0);
    for (uint k = 0u; k < K; ++k) {
        uint b = pc.bone + 2u * floatBitsToUint(iv[f0 + k]);
        float w = wv[f0 + k];
        vec4 q = inB(b), t = inB(b + 1u);
        vec3 u = 2.0 * cross(q.xyz, v);
        p += w * (v + q.w * u + cross(q.xyz, u) + t.xyz);
    }
    return p;
}

vec3 skinDqs(vec3 v, uint f0, float iv[32], float wv[32]) {
    vec4 real = vec4(0.0), dual = vec4(0.0), first = vec4(0.0);
    for (uint k = 0u; k < K; ++k) {
        uint b = pc.bone + 2u * floatBitsToUint(iv[f0 + k]);
        vec4 qr = inB(b), qd = inB(b + 1u);
        if (k == 0u) first = qr;
        float w = wv[f0 + k];
        w = dot(first, qr) < 0.0 ? -w : w;
        real += w * qr;
        dual += w * qd;
    }
    float n2 = dot(real, real);
    if (!(n2 > 0.0)) return vec3(uintBitsToFloat(0x7fc00000u));
    float s = inversesqrt(n2);
    vec4 r = real * s, d = dual * s;
    // r unit: v + 2 w (u x v) + 2 u x (u x v); translation 2 vec(d r*) = 2 (r.w d - d.w u + u x d)
    vec3 t = 2.0 * cross(r.xyz, v);
    return v + r.w * t + cross(r.xyz, t) + 2.0 * (r.w * d.xyz - d.w * r.xyz + cross(r.xyz, d.xyz));
}

vec3 skinOne(vec3 v, uint f0, float iv[32], float wv[32]) {
    return METHOD == 0u ? skinLbs(v, f0, iv, wv) : skinDqs(v, f0, iv, wv);
}

void main() {
    uint g = gl_GlobalInvocationID.x;
    if (pc.clear != 0u) {
        if (g < pc.n) flags[g] = 0u;
        return;
    }
    if (4u * g >= pc.n) return;
    vec3 v[4];
    qvk_unpack3(inV(3u * g), inV(3u * g + 1u), inV(3u * g + 2u), v[0], v[1], v[2], v[3]);
    // The group's 4 K indices and weights, flat: vertex e's influence k at e K + k.
    float iv[32], wv[32];
    for (uint j = 0u; j < K; ++j) {
        vec4 ti = inI(K * g + j), tw = inW(K * g + j);
        iv[4u * j] = ti.x, iv[4u * j + 1u] = ti.y, iv[4u * j + 2u] = ti.z, iv[4u * j + 3u] = ti.w;
        wv[4u * j] = tw.x, wv[4u * j + 1u] = tw.y, wv[4u * j + 2u] = tw.z, wv[4u * j + 3u] = tw.w;
    }
    // Vertex by vertex, written out (not a loop: one this large is not unrolled, and lavapipe keeps
    // indirectly indexed arrays in memory), so that every array index is a constant.
    vec3 p0 = skinOne(v[0], 0u, iv, wv), p1 = skinOne(v[1], K, iv, wv);
    vec3 p2 = skinOne(v[2], 2u * K, iv, wv), p3 = skinOne(v[3], 3u * K, iv, wv);
    uint e = pc.n - 4u * g;  // vertices of this group within n (n - 4 g > 0)
    bool bad = bad3(p0) || (e > 1u && bad3(p1)) || (e > 2u && bad3(p2)) || (e > 3u && bad3(p3));
    vec4 a, b, c;
    qvk_pack3(p0, p1, p2, p3, a, b, c);
    outV(g, a, b, c);
    if (bad) atomicOr(flags[0], 1u);
}
