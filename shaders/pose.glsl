// pose.glsl: rigid transforms (quatvk/pose.hpp), included by convert.comp for the QVK_OP_POSE_* ops.
// A pose is 7 floats x, y, z, w, tx, ty, tz: p' = R(q/|q|) p + t. A group's 4 records of F floats
// are its F whole texels of the stream, each loaded once (item k of group g starts at float
// F (4g + k); a broadcast input's one record at float 0), and the group's results, 4 F floats = F
// whole texels, are written texel by texel. The host side: host/src/ops/pose.cpp; the CPU
// reference: host/src/cpu/pose.cpp.
#ifndef QUATVK_POSE_GLSL
#define QUATVK_POSE_GLSL

// ---- the math of one item ------------------------------------------------------------------------

vec3 qvk_pose_apply(vec4 q, vec3 t, vec3 p) { return qvk_rotate(q, p) + t; }
vec3 qvk_pose_apply_inverse(vec4 q, vec3 t, vec3 p) { return qvk_rotate(qvk_conj(q), p - t); }

// a o b: q = qa qb (not normalised, as qvk_mul), t = ta + Ra tb.
void qvk_pose_compose(vec4 qa, vec3 ta, vec4 qb, vec3 tb, out vec4 q, out vec3 t) {
    q = qvk_mul(qa, qb);
    t = ta + qvk_rotate(qa, tb);
}

// Exponential coordinates of the pose (q, t): the rotation vector phi (angle in [0, pi]) and
// v = J_l(phi)^-1 t = t - 1/2 phi x t + c2 (phi (phi . t) - theta^2 t), with
// c2 = (1 - (theta/2) cot(theta/2)) / theta^2 = 1/12 + theta^2/720 + theta^4/30240 + ... (the series
// below 0.25 rad, truncation below 3e-9 relative); (theta/2) cot(theta/2) = h w / s of the unit
// quaternion (h = theta/2 = atan2(s, w), s = |xyz|): exact at pi (w = 0).
void qvk_pose_to_exp(vec4 q, vec3 t, out vec3 phi, out vec3 v) {
    q = qvk_canonical(qvk_normalize(q));
    float s = length(q.xyz);
    float h = qvk_atan2(s, q.w);
    float th = 2.0 * h;
    phi = s > 0.0 ? q.xyz * (th / s) : vec3(0.0);
    float t2 = th * th;
    float c2 = th < 0.25 ? (1.0 / 12.0) + t2 * ((1.0 / 720.0) + t2 * (1.0 / 30240.0)) : (1.0 - h * q.w / s) / t2;
    v = t - 0.5 * cross(phi, t) + c2 * (phi * dot(phi, t) - t2 * t);
}

// The pose of exponential coordinates (phi, v), |phi| <= 16 (larger angles: the host, in double):
// q = qvk_from_rotvec(phi), t = J_l(phi) v = v + A (u x v) + B (u (u . v) - v) with u = phi / theta,
// A = (1 - cos theta) / theta = 2 sin^2(theta/2) / theta, B = 1 - sin(theta) / theta; below 0.25 rad
// the series in phi itself: A u x v = (1/2 - theta^2/24 + theta^4/720) phi x v,
// B (u (u . v) - v) = (1/6 - theta^2/120 + theta^4/5040) (phi (phi . v) - theta^2 v).
// J_l(phi) v (the translation of qvk_pose_from_exp; pose_sclerp.comp too).
vec3 qvk_pose_jl(vec3 phi, vec3 v) {
    float th = length(phi);
    float t2 = th * th;
    if (th < 0.25) {
        float a = 0.5 - t2 * ((1.0 / 24.0) - t2 * (1.0 / 720.0));
        float b = (1.0 / 6.0) - t2 * ((1.0 / 120.0) - t2 * (1.0 / 5040.0));
        return v + a * cross(phi, v) + b * (phi * dot(phi, v) - t2 * v);
    }
    vec2 sc = qvk_sincos(0.5 * th);
    vec3 u = phi / th;
    float a = 2.0 * sc.x * sc.x / th, b = 1.0 - 2.0 * sc.x * sc.y / th;
    return v + a * cross(u, v) + b * (u * dot(u, v) - v);
}

void qvk_pose_from_exp(vec3 phi, vec3 v, out vec4 q, out vec3 t) {
    q = qvk_from_rotvec(phi);
    t = qvk_pose_jl(phi, v);
}

// Unit dual quaternion (real part q/|q| with w >= 0, dual part 1/2 (t, 0) * real).
void qvk_pose_to_dual(vec4 q, vec3 t, out vec4 r, out vec4 d) {
    r = qvk_canonical(qvk_normalize(q));
    d = 0.5 * qvk_mul(vec4(t, 0.0), r);
}

// The pose of a dual quaternion (r, d) of any scale: q = r/|r| (w >= 0), t = 2 vec(d conj(r)) / |r|^2.
// Both parts are scaled by the power of two that brings r's largest component to [0.5, 1) (t does
// not change: it is homogeneous of degree 0 in (r, d)). A zero r gives NaN (the host refuses it).
void qvk_pose_from_dual(vec4 r, vec4 d, out vec4 q, out vec3 t) {
    vec2 f;
    r = qvk_rescale4(r, f);
    d = (d * f.x) * f.y;
    float n2 = dot(r, r);
    q = qvk_canonical(r * inversesqrt(n2));
    t = 2.0 * qvk_mul(d, qvk_conj(r)).xyz / n2;
}

// ---- groups of 4 items (convert.comp; not with QVK_POSE_MATH_ONLY) -----------------------------------
#ifndef QVK_POSE_MATH_ONLY

#if QVK_IS(POSE_APPLY) || QVK_IS(POSE_APPLY_INVERSE)
const uint QVK_FA = 7u, QVK_FB = 3u, QVK_FO = 3u;
#elif QVK_IS(POSE_COMPOSE)
const uint QVK_FA = 7u, QVK_FB = 7u, QVK_FO = 7u;
#elif QVK_IS(POSE_INVERSE)
const uint QVK_FA = 7u, QVK_FB = 0u, QVK_FO = 7u;
#elif QVK_IS(POSE_TO_MATRIX4)
const uint QVK_FA = 7u, QVK_FB = 0u, QVK_FO = 16u;
#elif QVK_IS(POSE_FROM_MATRIX4)
const uint QVK_FA = 16u, QVK_FB = 0u, QVK_FO = 7u;
#elif QVK_IS(POSE_TO_EXP_COORDS)
const uint QVK_FA = 7u, QVK_FB = 0u, QVK_FO = 6u;
#elif QVK_IS(POSE_FROM_EXP_COORDS)
const uint QVK_FA = 6u, QVK_FB = 0u, QVK_FO = 7u;
#elif QVK_IS(POSE_TO_DUAL_QUAT)
const uint QVK_FA = 7u, QVK_FB = 0u, QVK_FO = 8u;
#else  // POSE_FROM_DUAL_QUAT
const uint QVK_FA = 8u, QVK_FB = 0u, QVK_FO = 7u;
#endif

// The group's texels of input a / b, loaded once each (a record's floats straddle texels: read
// float by float, 4 items of F floats would load each texel up to 4 times). A broadcast input is
// its one record in whole texels at texel 0 (the loads past it are clamped to its last texel).
void poseTexels(uint g, out float fa[4u * QVK_FA], out float fb[4u * QVK_FB + 4u]) {
    bool ba = (pc.bcast & 1u) != 0u, bb = (pc.bcast & 2u) != 0u;
    for (uint j = 0u; j < QVK_FA; ++j) {
        vec4 x = inA(ba ? min(j, (QVK_FA + 3u) / 4u - 1u) : QVK_FA * g + j);
        fa[4u * j] = x.x, fa[4u * j + 1u] = x.y, fa[4u * j + 2u] = x.z, fa[4u * j + 3u] = x.w;
    }
    for (uint j = 0u; j < QVK_FB; ++j) {
        vec4 x = inB(bb ? min(j, (QVK_FB + 3u) / 4u - 1u) : QVK_FB * g + j);
        fb[4u * j] = x.x, fb[4u * j + 1u] = x.y, fb[4u * j + 2u] = x.z, fb[4u * j + 3u] = x.w;
    }
}
// Item k of the group, called with k = 0, 1, 2, 3: after inlining every array index is a constant
// (a loop over k this large is not unrolled, and lavapipe keeps indirectly indexed arrays in memory).
void poseItem(uint k, bool ba, bool bb, float fa[4u * QVK_FA], float fb[4u * QVK_FB + 4u], inout float o[64]) {
    float a[16], b[7], r[16];
    uint bits = 0u;  // the largest magnitude bits of the inputs (non-finite: >= 0x7f800000)
    for (uint c = 0u; c < QVK_FA; ++c) {
        a[c] = ba ? fa[c] : fa[QVK_FA * k + c];  // float c of item k (of the one record)
        bits = max(bits, floatBitsToUint(a[c]) & 0x7fffffffu);
    }
    for (uint c = 0u; c < QVK_FB; ++c) {
        b[c] = bb ? fb[c] : fb[QVK_FB * k + c];
        bits = max(bits, floatBitsToUint(b[c]) & 0x7fffffffu);
    }
    vec4 q = vec4(a[0], a[1], a[2], a[3]);
    vec3 t = vec3(a[4], a[5], a[6]);
#if QVK_IS(POSE_APPLY) || QVK_IS(POSE_APPLY_INVERSE)
    vec3 p = vec3(b[0], b[1], b[2]);
    vec3 y = QVK_IS(POSE_APPLY) ? qvk_pose_apply(q, t, p) : qvk_pose_apply_inverse(q, t, p);
    r[0] = y.x; r[1] = y.y; r[2] = y.z;
#elif QVK_IS(POSE_COMPOSE) || QVK_IS(POSE_INVERSE) || QVK_IS(POSE_FROM_MATRIX4) || QVK_IS(POSE_FROM_EXP_COORDS) || \
QVK_IS(POSE_FROM_DUAL_QUAT)
    vec4 qo;
    vec3 to;
#if QVK_IS(POSE_COMPOSE)
    qvk_pose_compose(q, t, vec4(b[0], b[1], b[2], b[3]), vec3(b[4], b[5], b[6]), qo, to);
#elif QVK_IS(POSE_INVERSE)
    qo = qvk_conj(q);
    to = -qvk_rotate(qo, t);
#elif QVK_IS(POSE_FROM_MATRIX4)
    qo = fromAnyMatrix(float[9](a[0], a[1], a[2], a[4], a[5], a[6], a[8], a[9], a[10]));
    to = vec3(a[3], a[7], a[11]);
#elif QVK_IS(POSE_FROM_EXP_COORDS)
    qvk_pose_from_exp(vec3(a[0], a[1], a[2]), vec3(a[3], a[4], a[5]), qo, to);
#else
    qvk_pose_from_dual(vec4(a[0], a[1], a[2], a[3]), vec4(a[4], a[5], a[6], a[7]), qo, to);
#endif
    r[0] = qo.x; r[1] = qo.y; r[2] = qo.z; r[3] = qo.w; r[4] = to.x; r[5] = to.y; r[6] = to.z;
#elif QVK_IS(POSE_TO_MATRIX4)
    float m[9];
    qvk_to_matrix(q, m);
    r = float[16](m[0], m[1], m[2], t.x, m[3], m[4], m[5], t.y, m[6], m[7], m[8], t.z, 0.0, 0.0, 0.0, 1.0);
#elif QVK_IS(POSE_TO_EXP_COORDS)
    vec3 phi, v;
    qvk_pose_to_exp(q, t, phi, v);
    r[0] = phi.x; r[1] = phi.y; r[2] = phi.z; r[3] = v.x; r[4] = v.y; r[5] = v.z;
#else  // POSE_TO_DUAL_QUAT
    vec4 dr, dd;
    qvk_pose_to_dual(q, t, dr, dd);
    r[0] = dr.x; r[1] = dr.y; r[2] = dr.z; r[3] = dr.w; r[4] = dd.x; r[5] = dd.y; r[6] = dd.z; r[7] = dd.w;
#endif
    bool bad = bits >= 0x7f800000u;
    for (uint c = 0u; c < QVK_FO; ++c) o[QVK_FO * k + c] = bad ? qnan() : r[c];
}
void qvk_pose_group(uint g) {
    float o[64];
    float fa[4u * QVK_FA], fb[4u * QVK_FB + 4u];
    poseTexels(g, fa, fb);
    bool ba = (pc.bcast & 1u) != 0u, bb = (pc.bcast & 2u) != 0u;
    poseItem(0u, ba, bb, fa, fb, o);
    poseItem(1u, ba, bb, fa, fb, o);
    poseItem(2u, ba, bb, fa, fb, o);
    poseItem(3u, ba, bb, fa, fb, o);
    for (uint j = 0u; j < QVK_FO; ++j)
        outT(QVK_FO * g + j, vec4(o[4u * j], o[4u * j + 1u], o[4u * j + 2u], o[4u * j + 3u]));
}

#endif  // QVK_POSE_MATH_ONLY

#endif
