#version 450
#extension GL_GOOGLE_include_directive : require
// Element-wise conversions and algebra. Compiled once per operation and variant (cmake/Shaders.cmake,
// CMakeLists.txt): QVK_OP (ids in ops.h) picks the operation, QVK_FAST=1 (ShaderId convert_<op>:
// texel-buffer loads, 64-bit stores) or QVK_FAST=0 (convert_<op>_plain: storage buffers, vec4
// loads and stores); see io.glsl. The operation is a preprocessor choice, not a specialization constant, so that each
// SPIR-V module holds one operation's code only: lavapipe translates and optimises the whole module
// at pipeline creation even when the driver's shader cache has the machine code, so a module with
// every operation costs several times one operation's module per pipeline (measured:
// docs/design/elementwise.md). Each invocation handles 4
// consecutive items, so that every record size fills whole 16-byte texels (4 Quat / AxisAngle = 4
// texels, 4 Vec3 = 3, 4 Mat3 = 9, row-major); n is a multiple of 4 in every dispatch (the host runs
// the last n % 4 items of a chunk as a padded group of their own). Bindings:
//   0: input a (every op)          1: input b (multiply: Quat, rotate: Vec3, poseApply*: Vec3,
//                                     poseCompose: Pose; else a dummy)
//   2: output (every op)           3: toEuler's gimbal flags, one byte per item (4 per uint); fromRotvec's,
//                                     fromEuler's, fromAxisAngle's large-angle marks, the same layout; else a dummy
// A broadcast input (push constant bcast, bit 0: a, bit 1: b) is one record, used by every item.
// Host side: host/src/ops/algebra.cpp, convert.cpp, elementwise.cpp (runConvert, the catalog's unary rows).
#include "io.glsl"
#include "ops.h"
#include "common.glsl"
#include "quat.glsl"

#ifndef QVK_OP
#error "QVK_OP must be defined (one of the QVK_OP_* ids of ops.h)"
#endif
#define QVK_IS(name) (QVK_OP == QVK_OP_##name)
// The rigid-transform ops (pose.glsl): records of 3, 6, 7, 8 or 16 floats, written texel by texel.
#define QVK_POSE_OP (QVK_OP >= QVK_OP_POSE_APPLY && QVK_OP <= QVK_OP_POSE_FROM_DUAL_QUAT)

QVK_IN4(0, inA)
QVK_IN4(1, inB)
#if QVK_IS(TO_MATRIX)
QVK_OUT_MAT3X4(2, outM)
#elif QVK_IS(ROTATE) || QVK_IS(TO_ROTVEC) || QVK_IS(TO_EULER) || QVK_IS(TO_MRP)
QVK_OUT_VEC3X4(2, outV)
#elif QVK_POSE_OP
QVK_OUT4(2, outT)
#else
QVK_OUT_QUAT4(2, outQ)
#endif
layout(std430, binding = 3) writeonly buffer Flags { uint flags[]; };

// Non-finite input (NaN or infinity in any component of an input element): an all-NaN output
// element, as the CPU reference (host/src/cpu/detail.hpp). Tested on the exponent bits, which no
// floating-point optimisation can fold away. conjugate is a sign flip and passes values through.
// With a = the bits without the sign, x is NaN or infinite iff a >= 0x7f800000 (exponent all
// ones), so the largest a of a record decides: a max and one compare (an any(equal(...)) form of
// the same test cost lavapipe far more, see docs/design/elementwise.md).
bool bad3(vec3 v) {
    uvec3 a = floatBitsToUint(v) & 0x7fffffffu;
    return max(max(a.x, a.y), a.z) >= 0x7f800000u;
}
bool bad4(vec4 v) {
    uvec4 a = floatBitsToUint(v) & 0x7fffffffu;
    return max(max(a.x, a.y), max(a.z, a.w)) >= 0x7f800000u;
}
bool bad9(float m[9]) {
    uint a = 0u;
    for (int c = 0; c < 9; ++c) a = max(a, floatBitsToUint(m[c]) & 0x7fffffffu);
    return a >= 0x7f800000u;
}
float qnan() { return uintBitsToFloat(0x7fc00000u); }
vec4 nan4(bool bad, vec4 r) { return bad ? vec4(qnan()) : r; }
vec3 nan3(bool bad, vec3 r) { return bad ? vec3(qnan()) : r; }

// Quaternion k (0..3) of this invocation's group g from input a or b (texel 0 when broadcast).
vec4 quatA(uint g, uint k) { return (pc.bcast & 1u) != 0u ? inA(0u) : inA(4u * g + k); }
vec4 quatB(uint g, uint k) { return (pc.bcast & 2u) != 0u ? inB(0u) : inB(4u * g + k); }
// The four Vec3 of group g of input a or b.
void vec3A(uint g, out vec3 v0, out vec3 v1, out vec3 v2, out vec3 v3) { qvk_unpack3(inA(3u * g), inA(3u * g + 1u), inA(3u * g + 2u), v0, v1, v2, v3); }
void vec3B(uint g, out vec3 v0, out vec3 v1, out vec3 v2, out vec3 v3) { qvk_unpack3(inB(3u * g), inB(3u * g + 1u), inB(3u * g + 2u), v0, v1, v2, v3); }
#if QVK_IS(ROTATE) || QVK_IS(TO_ROTVEC) || QVK_IS(TO_EULER) || QVK_IS(TO_MRP)
void storeVec3(uint g, vec3 v0, vec3 v1, vec3 v2, vec3 v3) {
    vec4 a, b, c;
    qvk_pack3(v0, v1, v2, v3, a, b, c);
    outV(g, a, b, c);
}
#endif

// ---- one item of each operation (the same code for both variants) ----------------------------------
// The Euler sequence of toEuler / fromEuler: specialization constants (one pipeline per sequence
// used), so that the compiler folds the axis choice and the proper/Tait-Bryan and
// intrinsic/extrinsic branches away (lavapipe runs every arm of a branch it cannot fold: as push
// constants they cost toEuler ~20 % of its time). SEQ_AXES packs the three axes (2 bits each, as
// ops::packAxes), SEQ_INTRINSIC is 1 for an intrinsic sequence.
layout(constant_id = 1) const uint SEQ_AXES = 0u;
layout(constant_id = 2) const uint SEQ_INTRINSIC = 0u;
ivec3 axes() { return ivec3(int(SEQ_AXES & 3u), int((SEQ_AXES >> 2) & 3u), int((SEQ_AXES >> 4) & 3u)); }
bool intrinsicSeq() { return SEQ_INTRINSIC != 0u; }

#if QVK_IS(NORMALIZE) || QVK_IS(CONJUGATE) || QVK_IS(INVERSE) || QVK_IS(TO_AXIS_ANGLE) || QVK_IS(FROM_AXIS_ANGLE)
vec4 quat1(vec4 q) {
#if QVK_IS(NORMALIZE)
    return nan4(bad4(q), qvk_normalize(q));
#elif QVK_IS(CONJUGATE)
    return qvk_conj(q);
#elif QVK_IS(INVERSE)
    return nan4(bad4(q), qvk_inverse(q));
#elif QVK_IS(TO_AXIS_ANGLE)
    return nan4(bad4(q), qvk_to_axis_angle(q));
#else
    return nan4(bad4(q), qvk_from_axis_angle(q));
#endif
}
#endif
// fromRotvec, fromEuler, fromAxisAngle: 1 where the item has an angle the host reduces in double
// (ops/convert.cpp: kHostReduceAbove = 16 rad), one byte per item at binding 3. A superset of the
// host's test: |a| > 16 for Euler and axis-angle angles (the same float32 compare); |v|^2 > 255 in
// float32 for a rotation vector (the host's |v|^2 > 256 is taken in double). Infinities are marked
// too (the host leaves them alone). Where any item is marked the host reduces and runs the call again.
#if QVK_IS(FROM_ROTVEC)
uint bigAngle(vec3 v) { return dot(v, v) > 255.0 ? 1u : 0u; }
#elif QVK_IS(FROM_EULER)
uint bigAngle(vec3 v) { return any(greaterThan(abs(v), vec3(16.0))) ? 1u : 0u; }
#elif QVK_IS(FROM_AXIS_ANGLE)
uint bigAngle(vec4 a) { return abs(a.w) > 16.0 ? 1u : 0u; }
#endif
#if QVK_IS(FROM_ROTVEC) || QVK_IS(FROM_EULER) || QVK_IS(FROM_MRP)
vec4 fromVec3(vec3 v) {
#if QVK_IS(FROM_ROTVEC)
    return nan4(bad3(v), qvk_from_rotvec(v));
#elif QVK_IS(FROM_MRP)
    return nan4(bad3(v), qvk_from_mrp(v));
#else
    return nan4(bad3(v), qvk_from_euler(v, axes(), intrinsicSeq()));
#endif
}
#endif
vec3 rotate1(vec4 q, vec3 p) { return nan3(bad4(q) || bad3(p), qvk_rotate(q, p)); }
vec3 toRotvec1(vec4 q) { return nan3(bad4(q), qvk_to_rotvec(q)); }
vec3 toMrp1(vec4 q) { return nan3(bad4(q), qvk_to_mrp(q)); }
vec3 toEuler1(vec4 q, out uint flag) {
    uint g;
    vec3 e = qvk_to_euler(q, axes(), intrinsicSeq(), uintBitsToFloat(pc.p2), g);
    bool b = bad4(q);
    flag = b ? 0u : (g & 255u);
    return nan3(b, e);
}
void toMatrix1(vec4 q, out float m[9]) {
    qvk_to_matrix(q, m);
    if (bad4(q))
        for (int c = 0; c < 9; ++c) m[c] = qnan();
}
#if QVK_IS(FROM_MATRIX) || QVK_IS(POSE_FROM_MATRIX4)
// MATRIX_ANY = 1 (gpu::fromAnyMatrix): scipy 1.10's from_matrix of any finite matrix. The case is the
// first largest of m00, m11, m22 and the exact trace (scipy's argmax), the quaternion scipy's (no square
// root: the chosen component is 1 - tr + 2 m_ii or 1 + tr, >= 1), then normalised, w >= 0. Entries
// above 2^64 are scaled by 2^-64 with the 1 of the formula (exact: the same direction; no sum
// overflows float32). 0 (gpu::fromMatrix): qvk_from_matrix, unchanged.
layout(constant_id = 3) const uint MATRIX_ANY = 0u;
vec4 fromAnyMatrix(float m[9]) {
    float amax = 0.0;
    for (int c = 0; c < 9; ++c) amax = max(amax, abs(m[c]));
    float one = 1.0;
    if (amax > 18446744073709551616.0) {
        for (int c = 0; c < 9; ++c) m[c] *= 5.42101086242752217e-20;
        one = 5.42101086242752217e-20;
    }
    // m_ii >= tr tested as m_jj + m_kk <= 0: one rounded sum keeps the exact sign, so the choice is
    // exact (the CPU reference's, whatever the rounding of tr).
    bool cx = m[0] >= m[4] && m[0] >= m[8] && m[4] + m[8] <= 0.0;
    bool cy = !cx && m[4] >= m[8] && m[0] + m[8] <= 0.0;
    bool cz = !cx && !cy && m[0] + m[4] <= 0.0;
    bool cw = !cx && !cy && !cz;
    float tr = m[0] + m[4] + m[8];
    float d = cw ? one + tr : one - tr + 2.0 * (cx ? m[0] : cy ? m[4] : m[8]);
    float a = m[7] - m[5], b = m[2] - m[6], c = m[3] - m[1];
    float e = m[1] + m[3], f = m[2] + m[6], g = m[5] + m[7];
    vec4 q = cw ? vec4(a, b, c, d) : cx ? vec4(d, e, f, a) : cy ? vec4(e, d, g, b) : vec4(f, g, d, c);
    return qvk_canonical(qvk_normalize(q));
}
vec4 fromMatrix1(float m[9]) { return nan4(bad9(m), MATRIX_ANY != 0u ? fromAnyMatrix(m) : qvk_from_matrix(m)); }
#endif

// ---- groups of 4 items ---------------------------------------------------------------------------------
#if QVK_IS(TO_MATRIX)
void toMatrix4(uint g) {
    float m0[9], m1[9], m2[9], m3[9];
    toMatrix1(quatA(g, 0u), m0);
    toMatrix1(quatA(g, 1u), m1);
    toMatrix1(quatA(g, 2u), m2);
    toMatrix1(quatA(g, 3u), m3);
    vec4 t[9];
    t[0] = vec4(m0[0], m0[1], m0[2], m0[3]);
    t[1] = vec4(m0[4], m0[5], m0[6], m0[7]);
    t[2] = vec4(m0[8], m1[0], m1[1], m1[2]);
    t[3] = vec4(m1[3], m1[4], m1[5], m1[6]);
    t[4] = vec4(m1[7], m1[8], m2[0], m2[1]);
    t[5] = vec4(m2[2], m2[3], m2[4], m2[5]);
    t[6] = vec4(m2[6], m2[7], m2[8], m3[0]);
    t[7] = vec4(m3[1], m3[2], m3[3], m3[4]);
    t[8] = vec4(m3[5], m3[6], m3[7], m3[8]);
    outM(g, t);
}
#endif

#if QVK_IS(FROM_MATRIX)
void fromMatrix4(uint g) {
    vec4 t[9];
    for (uint j = 0u; j < 9u; ++j) t[j] = inA(9u * g + j);
    float m0[9], m1[9], m2[9], m3[9];
    m0 = float[9](t[0].x, t[0].y, t[0].z, t[0].w, t[1].x, t[1].y, t[1].z, t[1].w, t[2].x);
    m1 = float[9](t[2].y, t[2].z, t[2].w, t[3].x, t[3].y, t[3].z, t[3].w, t[4].x, t[4].y);
    m2 = float[9](t[4].z, t[4].w, t[5].x, t[5].y, t[5].z, t[5].w, t[6].x, t[6].y, t[6].z);
    m3 = float[9](t[6].w, t[7].x, t[7].y, t[7].z, t[7].w, t[8].x, t[8].y, t[8].z, t[8].w);
    outQ(g, fromMatrix1(m0), fromMatrix1(m1), fromMatrix1(m2), fromMatrix1(m3));
}
#endif

#if QVK_POSE_OP
#include "pose.glsl"
#endif

void main() {
    uint g = gl_GlobalInvocationID.x;
    if (4u * g >= pc.n) return;
#if QVK_IS(MULTIPLY)
    vec4 r[4];
    for (uint k = 0u; k < 4u; ++k) {
        vec4 a = quatA(g, k), b = quatB(g, k);
        r[k] = nan4(bad4(a) || bad4(b), qvk_mul(a, b));
    }
    outQ(g, r[0], r[1], r[2], r[3]);
#elif QVK_IS(ROTATE)
    vec3 p0, p1, p2, p3;
    vec3B(g, p0, p1, p2, p3);
    storeVec3(g, rotate1(quatA(g, 0u), p0), rotate1(quatA(g, 1u), p1), rotate1(quatA(g, 2u), p2),
              rotate1(quatA(g, 3u), p3));
#elif QVK_IS(TO_MATRIX)
    toMatrix4(g);
#elif QVK_IS(FROM_MATRIX)
    fromMatrix4(g);
#elif QVK_IS(TO_ROTVEC)
    storeVec3(g, toRotvec1(quatA(g, 0u)), toRotvec1(quatA(g, 1u)), toRotvec1(quatA(g, 2u)), toRotvec1(quatA(g, 3u)));
#elif QVK_IS(TO_MRP)
    storeVec3(g, toMrp1(quatA(g, 0u)), toMrp1(quatA(g, 1u)), toMrp1(quatA(g, 2u)), toMrp1(quatA(g, 3u)));
#elif QVK_IS(TO_EULER)
    uint f0, f1, f2, f3;
    vec3 e0 = toEuler1(quatA(g, 0u), f0), e1 = toEuler1(quatA(g, 1u), f1), e2 = toEuler1(quatA(g, 2u), f2),
         e3 = toEuler1(quatA(g, 3u), f3);
    storeVec3(g, e0, e1, e2, e3);
    flags[g] = f0 | (f1 << 8) | (f2 << 16) | (f3 << 24);
#elif QVK_IS(FROM_ROTVEC) || QVK_IS(FROM_EULER) || QVK_IS(FROM_MRP)
    vec3 v0, v1, v2, v3;
    vec3A(g, v0, v1, v2, v3);
    outQ(g, fromVec3(v0), fromVec3(v1), fromVec3(v2), fromVec3(v3));
#if QVK_IS(FROM_ROTVEC) || QVK_IS(FROM_EULER)
    flags[g] = bigAngle(v0) | (bigAngle(v1) << 8) | (bigAngle(v2) << 16) | (bigAngle(v3) << 24);
#endif
#elif QVK_IS(FROM_AXIS_ANGLE)
    vec4 a0 = quatA(g, 0u), a1 = quatA(g, 1u), a2 = quatA(g, 2u), a3 = quatA(g, 3u);
    outQ(g, quat1(a0), quat1(a1), quat1(a2), quat1(a3));
    flags[g] = bigAngle(a0) | (bigAngle(a1) << 8) | (bigAngle(a2) << 16) | (bigAngle(a3) << 24);
#elif QVK_POSE_OP
    qvk_pose_group(g);
#else  // normalize, conjugate, inverse, toAxisAngle, fromAxisAngle: Quat -> Quat
    outQ(g, quat1(quatA(g, 0u)), quat1(quatA(g, 1u)), quat1(quatA(g, 2u)), quat1(quatA(g, 3u)));
#endif
}
