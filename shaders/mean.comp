#version 450
#extension GL_GOOGLE_include_directive : require
// Per-quaternion sums of Markley's mean (host side: host/src/ops/mean.cpp and ops/reduce.cpp;
// finish: host/src/solve/finish.cpp). Each partial holds 12 floats:
//   w, sum w u_i u_j (10: xx xy xz xw yy yz yw zz zw ww), pad
// for u = q / |q| (q and -q give the same products, bit for bit). The host adds the partials in
// double, in index order.
//
// GROUPS == 0: one problem; invocation i sums quaternions [i*4*BLOCKS, (i+1)*4*BLOCKS) of the chunk.
// GROUPS == 1: CSR groups; invocation g sums group g.
// Quaternions are read one RGBA32F texel each; weights 4 per texel, the chunk's last partial
// texel of weights from the storage-buffer binding of the same bytes.
#include "quat.glsl"
#define REDUCE_STREAMS 2
#include "reduce.glsl"

layout(binding = 0, rgba32f) uniform readonly imageBuffer qTex;
layout(binding = 1, rgba32f) uniform readonly imageBuffer wTex;
layout(std430, binding = 2) readonly buffer QF { float qF[]; };
layout(std430, binding = 3) readonly buffer WF { float wF[]; };
// Bindings 4 to 6 (offsets, parameters (unused here), partials): reduce.glsl.

struct Sums {
    float w;
    vec4 d;   // xx yy zz ww
    vec3 o0;  // xy xz xw
    vec3 o1;  // yz yw zw
};

Sums zeroSums() { return Sums(0.0, vec4(0.0), vec3(0.0), vec3(0.0)); }

void add(inout Sums s, float w, vec4 q) {
    vec4 u = qvk_normalize(q);  // scaled first: components up to FLT_MAX
    vec4 wu = w * u;
    s.w += w;
    s.d += wu * u;
    s.o0 += wu.x * u.yzw;
    s.o1 += vec3(wu.y * u.zw, wu.z * u.w);
}

void merge(inout Sums s, Sums t) {
    s.w += t.w;
    s.d += t.d;
    s.o0 += t.o0;
    s.o1 += t.o1;
}

// 3 vec4: w, xx xy xz xw | yy yz yw zz | zw ww, pad (the 12 floats in the order above).
void store(uint slot, Sums s) {
    storePartial(slot, 3u, 0u, vec4(s.w, s.d.x, s.o0.x, s.o0.y));
    storePartial(slot, 3u, 1u, vec4(s.o0.z, s.d.y, s.o1.x, s.o1.y));
    storePartial(slot, 3u, 2u, vec4(s.d.z, s.o1.z, s.d.w, 0.0));
}

// Weights of quaternions 4k .. 4k+3 (block k).
vec4 weights(uint k) {
    if (WEIGHTED == 0) return vec4(1.0);
    if (k < (pc.n >> 2)) return imageLoad(wTex, int(k));
    vec4 w = vec4(0.0);
    uint i = 4u * k;
    if (i < pc.n) w.x = wF[i];
    if (i + 1u < pc.n) w.y = wF[i + 1u];
    if (i + 2u < pc.n) w.z = wF[i + 2u];
    return w;
}

vec4 quat(uint i) { return imageLoad(qTex, int(min(i, pc.n - 1u))); }  // clamped: masked lanes past the end

void addMasked(inout Sums s, uint i, uint i0, uint i1, float w) {
    bool inside = i >= i0 && i < i1;  // select, never multiply: a neighbour's NaN must not leak in
    add(s, inside ? w : 0.0, inside ? quat(i) : vec4(0.0, 0.0, 0.0, 1.0));
}

void main() {
    uint i0, i1;
    uint slot = gl_GlobalInvocationID.x;
    if (GROUPS != 0) {
        if (slot >= pc.groups) return;
        i0 = offs[slot] - pc.base;
        i1 = offs[slot + 1u] - pc.base;
    } else {
        i0 = slot * uint(4 * BLOCKS);
        if (i0 >= pc.n) return;
        i1 = min(i0 + uint(4 * BLOCKS), pc.n);
    }
    Sums tot = zeroSums();
    uint j0 = i0 >> 2, j1 = (i1 + 3u) >> 2;
    REDUCE_INNER_LOOP(j0, j1, Sums s = zeroSums(), {
        vec4 w = weights(k);
        uint i = 4u * k;
        addMasked(s, i, i0, i1, w.x);
        addMasked(s, i + 1u, i0, i1, w.y);
        addMasked(s, i + 2u, i0, i1, w.z);
        addMasked(s, i + 3u, i0, i1, w.w);
    }, merge(tot, s))
    store(slot, tot);
}
