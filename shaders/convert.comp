#version 450
#extension GL_GOOGLE_include_directive : require
// Element-wise conversions and algebra. The operation is specialization constant 1 (OP, ids in ops.h); every
// binding is a tightly packed float array (Quat = 4 floats, Vec3 = 3, Mat3 = 9 row-major,
// AxisAngle = 4), binding 2 of toEuler holds one uint flag per item.
#include "ops.h"
#include "common.glsl"
#include "quat.glsl"

layout(constant_id = 1) const int OP = 0;

layout(std430, binding = 0) readonly buffer In0 { float in0[]; };
layout(std430, binding = 1) buffer Io1 { float io1[]; };
layout(std430, binding = 2) buffer Io2 { float io2[]; };
layout(std430, binding = 2) buffer Flags { uint flags[]; };
// The same bindings seen as vec4 arrays: one load or store per quaternion (scalar loads are slow
// on lavapipe, which lowers each to a per-lane loop).
layout(std430, binding = 0) readonly buffer In0v { vec4 in0v[]; };
layout(std430, binding = 1) buffer Io1v { vec4 io1v[]; };
layout(std430, binding = 2) buffer Io2v { vec4 io2v[]; };

vec4 load4_0(uint e) { return in0v[e]; }
vec4 load4_1(uint e) { return io1v[e]; }
vec3 load3_0(uint e) { return vec3(in0[3u * e], in0[3u * e + 1u], in0[3u * e + 2u]); }
vec3 load3_1(uint e) { return vec3(io1[3u * e], io1[3u * e + 1u], io1[3u * e + 2u]); }
void store4_1(uint i, vec4 v) { io1v[i] = v; }
void store4_2(uint i, vec4 v) { io2v[i] = v; }
void store3_1(uint i, vec3 v) { io1[3u * i] = v.x; io1[3u * i + 1u] = v.y; io1[3u * i + 2u] = v.z; }
void store3_2(uint i, vec3 v) { io2[3u * i] = v.x; io2[3u * i + 1u] = v.y; io2[3u * i + 2u] = v.z; }

// Non-finite input (NaN or infinity in any component of an input element): an all-NaN output
// element, as the CPU reference (host/src/cpu/detail.hpp). Tested on the exponent bits, which no
// floating-point optimisation can fold away. conjugate is a sign flip and passes values through.
bool bad1(float x) { return (floatBitsToUint(x) & 0x7f800000u) == 0x7f800000u; }
bool bad3(vec3 v) { return any(equal(floatBitsToUint(v) & uvec3(0x7f800000u), uvec3(0x7f800000u))); }
bool bad4(vec4 v) { return any(equal(floatBitsToUint(v) & uvec4(0x7f800000u), uvec4(0x7f800000u))); }
float qnan() { return uintBitsToFloat(0x7fc00000u); }
vec4 nan4(bool bad, vec4 r) { return bad ? vec4(qnan()) : r; }
vec3 nan3(bool bad, vec3 r) { return bad ? vec3(qnan()) : r; }

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.n) return;
    ivec3 ax = ivec3(int(pc.p0 & 3u), int((pc.p0 >> 2) & 3u), int((pc.p0 >> 4) & 3u));
    bool intrinsic = pc.p1 != 0u;
    if (OP == QVK_OP_NORMALIZE) { vec4 q = load4_0(i); store4_1(i, nan4(bad4(q), qvk_normalize(q))); }
    else if (OP == QVK_OP_CONJUGATE) store4_1(i, qvk_conj(load4_0(i)));
    else if (OP == QVK_OP_INVERSE) { vec4 q = load4_0(i); store4_1(i, nan4(bad4(q), qvk_inverse(q))); }
    else if (OP == QVK_OP_MULTIPLY) {
        vec4 a = load4_0(qvk_elem(0u, i)), b = load4_1(qvk_elem(1u, i));
        store4_2(i, nan4(bad4(a) || bad4(b), qvk_mul(a, b)));
    } else if (OP == QVK_OP_ROTATE) {
        vec4 q = load4_0(qvk_elem(0u, i));
        vec3 p = load3_1(i);
        store3_2(i, nan3(bad4(q) || bad3(p), qvk_rotate(qvk_normalize(q), p)));
    } else if (OP == QVK_OP_TO_MATRIX) {
        float m[9];
        vec4 q = load4_0(i);
        qvk_to_matrix(q, m);
        bool b = bad4(q);
        for (uint c = 0u; c < 9u; ++c) io1[9u * i + c] = b ? qnan() : m[c];
    } else if (OP == QVK_OP_FROM_MATRIX) {
        float m[9];
        bool b = false;
        for (uint c = 0u; c < 9u; ++c) {
            m[c] = in0[9u * i + c];
            b = b || bad1(m[c]);
        }
        store4_1(i, nan4(b, qvk_from_matrix(m)));
    } else if (OP == QVK_OP_TO_ROTVEC) { vec4 q = load4_0(i); store3_1(i, nan3(bad4(q), qvk_to_rotvec(q))); }
    else if (OP == QVK_OP_FROM_ROTVEC) { vec3 v = load3_0(i); store4_1(i, nan4(bad3(v), qvk_from_rotvec(v))); }
    else if (OP == QVK_OP_TO_AXIS_ANGLE) { vec4 q = load4_0(i); store4_1(i, nan4(bad4(q), qvk_to_axis_angle(q))); }
    else if (OP == QVK_OP_FROM_AXIS_ANGLE) { vec4 a = load4_0(i); store4_1(i, nan4(bad4(a), qvk_from_axis_angle(a))); }
    else if (OP == QVK_OP_TO_EULER) {
        uint g;
        vec4 q = load4_0(i);
        vec3 e = qvk_to_euler(q, ax, intrinsic, uintBitsToFloat(pc.p2), g);
        bool b = bad4(q);
        store3_1(i, nan3(b, e));
        flags[i] = b ? 0u : g;
    } else if (OP == QVK_OP_FROM_EULER) { vec3 e = load3_0(i); store4_1(i, nan4(bad3(e), qvk_from_euler(e, ax, intrinsic))); }
}
