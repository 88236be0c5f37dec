#version 450
#extension GL_GOOGLE_include_directive : require
// Skinning (quatvk/skin.hpp; host side: host/src/ops/skin.cpp). One invocation per vertex of one
// character (a dispatch per chunk of vertices and character). Linear blend: the bones are 3 x 4
// matrices [R | t] (rows as vec4, t in .w), p' = sum w_k (R_k v + t_k). Dual quaternion: the bones
// are unit dual quaternions (real, dual: two vec4), each influence negated where its real part's
// dot with the first influence's is negative (exactly 0: kept), summed with the weights, divided
// by the norm of the summed real part and applied to v; a zero real part writes NaN (the host
// reports it). Bindings, in order:
//   0: vertices (3 floats each), 1: bone indices (uint, K per vertex), 2: weights (float, K per
//   vertex), 3: the character's bones (vec4, 3 or 2 per bone), 4: out (3 floats per vertex).
#include "quat.glsl"

layout(local_size_x_id = 0) in;

layout(push_constant) uniform Push {
    uint n;       // vertices in this chunk
    uint k;       // influences per vertex, 1 to 8
    uint method;  // 0 linear blend, 1 dual quaternion
} pc;

layout(std430, binding = 0) readonly buffer V { float vtx[]; };
layout(std430, binding = 1) readonly buffer I { uint idx[]; };
layout(std430, binding = 2) readonly buffer W { float wt[]; };
layout(std430, binding = 3) readonly buffer Bn { vec4 bone[]; };
layout(std430, binding = 4) writeonly buffer O { float outp[]; };

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.n) return;
    vec3 v = vec3(vtx[3u * i], vtx[3u * i + 1u], vtx[3u * i + 2u]);
    uint base = i * pc.k;
    vec3 p = vec3(0.0);
    if (pc.method == 0u) {
        for (uint j = 0u; j < pc.k; ++j) {
            uint b = 3u * idx[base + j];
            float w = wt[base + j];
            vec4 r0 = bone[b], r1 = bone[b + 1u], r2 = bone[b + 2u];
            p += w * vec3(dot(r0.xyz, v) + r0.w, dot(r1.xyz, v) + r1.w, dot(r2.xyz, v) + r2.w);
        }
    } else {
        vec4 first = bone[2u * idx[base]];
        vec4 real = vec4(0.0), dual = vec4(0.0);
        for (uint j = 0u; j < pc.k; ++j) {
            uint b = 2u * idx[base + j];
            vec4 qr = bone[b];
            float w = wt[base + j];
            w = dot(first, qr) < 0.0 ? -w : w;
            real += w * qr;
            dual += w * bone[b + 1u];
        }
        float n2 = dot(real, real);
        if (n2 > 0.0) {
            float s = inversesqrt(n2);
            vec4 r = real * s, d = dual * s;
            // translation: 2 vec(d r*) = 2 (r.w d.xyz - d.w r.xyz + r.xyz x d.xyz)
            p = qvk_rotate(r, v) + 2.0 * (r.w * d.xyz - d.w * r.xyz + cross(r.xyz, d.xyz));
        } else {
            p = vec3(uintBitsToFloat(0x7fc00000u));
        }
    }
    outp[3u * i] = p.x;
    outp[3u * i + 1u] = p.y;
    outp[3u * i + 2u] = p.z;
}
