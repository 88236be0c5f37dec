#version 450
#extension GL_GOOGLE_include_directive : require
// Pairwise SLERP / NLERP, compiled twice (cmake/Shaders.cmake): QVK_FAST=1 (ShaderId slerp) and
// QVK_FAST=0 (slerp_plain); the data path is shaders/io.glsl.
// Each invocation handles 4 consecutive items (t is read as one vec4). Bindings, in order:
//   0: q0, 1: q1 (Quat = 4 floats), 2: t (float, 4 per texel), 3: out (Quat),
//   4: flag (uint): this chunk's own word (flags[0] of the bound range), ORed with 1 where an item
//      has an unusable input (slerp.glsl qvk_slerp_magnitudes / qvk_slerp_unusable: NaN or infinity
//      in q0, q1 or t, or an all-zero q0 or q1). The host reads it with the results
//      (Context::lastInputFlag); ORed with 2 where a t is outside [0, 1] or NaN (the chunk needs
//      EXTRAP: the host runs it again with it) and with 4 where |t| > maxT or t is NaN (the host's
//      range check then runs, to name the first such t). Read in bits: never folded by a compiler.
// bcast bit 3 (kInitFlags): the flag-clearing dispatch (flags[0 .. n) = 0, one word per
// invocation) that a batch runs before its chunks, with a barrier in between, on devices where the
// host cannot clear the words in mapped memory (staging, non-coherent memory).
// QVK_FAST 1: inputs through RGBA32F storage texel buffers (imageLoad), results as u64vec2 stores
// (shaderInt64); QVK_FAST 0: plain storage buffers only. The t values of a trailing partial group
// of 4 (n % 4 items) come in the push constants, so no buffer needs padding.
// Host side: host/src/ops/slerp_pairs.cpp.
#include "io.glsl"
#include "slerp.glsl"

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const int OP = 0;  // 0 = slerp, 1 = nlerp
// 1: some t of the chunk is outside [0, 1] (or NaN). lavapipe executes both sides of every branch
// (masked), so the extrapolation code is compiled in only where it is needed.
layout(constant_id = 2) const int EXTRAP = 0;

layout(push_constant) uniform Push {
    uint n;      // items in this chunk
    uint bcast;  // bit 0: q0 is one element for all items, bit 1: q1, bit 2: t (value in tconst)
    float tconst;
    uint maxT;   // the bits of float(kSlerpMaxT) (quatvk/slerp.hpp)
    vec4 tail;   // t of items 4 * (n / 4) ... n - 1
} pc;

QVK_IN4(0, loadQ0)
QVK_IN4(1, loadQ1)
QVK_IN4(2, loadT4)  // texel i: t of items 4i .. 4i + 3
QVK_OUT4(3, store)
layout(std430, binding = 4) buffer Flag { uint flags[]; };

vec4 interp(vec4 a, vec4 b, float t) { return OP == 1 ? qvk_nlerp(a, b, t) : qvk_slerp(a, b, t, EXTRAP != 0); }

void main() {
    uint i = gl_GlobalInvocationID.x;
    if ((pc.bcast & 8u) != 0u) {  // clear the flag words
        if (i < pc.n) flags[i] = 0u;
        return;
    }
    uint base = 4u * i;
    if (base >= pc.n) return;
    vec4 t4;
    if ((pc.bcast & 4u) != 0u) t4 = vec4(pc.tconst);
    else if (base + 4u <= pc.n) t4 = loadT4(i);
    else t4 = pc.tail;
    bool b0 = (pc.bcast & 1u) != 0u, b1 = (pc.bcast & 2u) != 0u;
    vec4 c0 = b0 ? loadQ0(0u) : vec4(0.0), c1 = b1 ? loadQ1(0u) : vec4(0.0);
    uvec2 seen = uvec2(0u, 0xffffffffu);  // the input flag's fold (slerp.glsl)
    uint tflags = 0u;
    for (uint k = 0u; k < 4u; ++k) {
        uint e = base + k;
        if (e < pc.n) {
            vec4 a = b0 ? c0 : loadQ0(e);
            vec4 b = b1 ? c1 : loadQ1(e);
            uvec2 m = qvk_slerp_magnitudes(a, b, t4[k]);
            seen = uvec2(max(seen.x, m.x), min(seen.y, m.y));
            uint u = floatBitsToUint(t4[k]);  // outside [0, 1]: above 1.0's bits, -0.0 excepted
            if (u > 0x3f800000u && u != 0x80000000u) tflags |= 2u;
            if ((u & 0x7fffffffu) > pc.maxT) tflags |= 4u;
            store(e, interp(a, b, t4[k]));
        }
    }
    uint f = (qvk_slerp_unusable(seen) ? 1u : 0u) | tflags;
    if (f != 0u) atomicOr(flags[0], f);
}
