#version 450
#extension GL_GOOGLE_include_directive : require
// One iteration of the robust (IRLS) alignment of CSR groups (host side: host/src/ops/align_robust.cpp;
// the loss rules: host/include/quatvk/align_robust.hpp). Invocation g reads group g once: every
// point's residual r = |d_b - (M d_a + T)| under the group's current fit, its new weight
// w0 psi(r)/r for the loss (PASS = the RobustLoss id) at the group's threshold c, and the weighted
// sums of the next fit, in the grouped layout of shaders/align.comp (6 vec4: sums about running
// means merged block by block, Chan et al.; the host finishes them as the plain grouped sums). The
// partial's vec4 2 .w carries the largest change of a weight factor psi(r)/r from the previous fit's
// (0 where the group has none): the host's convergence test.
//
// Parameters per group (7 vec4): rows of M = s R with T in .w for the current fit, the same for the
// previous fit, then (c, has previous, 0, 0). d_a = a - a[first], d_b = b - b[first] (the group's
// first points, as align.comp's residual pass). Data path as align.comp (texel views, 4-point blocks).
#define REDUCE_STREAMS 3
#include "reduce.glsl"
layout(constant_id = 5) const int PASS = 1;  // the loss: 1 huber, 2 cauchy, 3 geman-mcclure, 4 tls

layout(binding = 0, rgba32f) uniform readonly imageBuffer srcTex;
layout(binding = 1, rgba32f) uniform readonly imageBuffer dstTex;
layout(binding = 2, rgba32f) uniform readonly imageBuffer wTex;

struct Sums {
    float w;
    vec3 a, b, ab0, ab1, ab2;
    float aa, bb;
};

Sums zeroSums() { return Sums(0.0, vec3(0.0), vec3(0.0), vec3(0.0), vec3(0.0), vec3(0.0), 0.0, 0.0); }

mat3 fitM, prevM;
vec3 fitT, prevT;
float thr;
bool hasPrev;

void loadFit(uint g) {
    vec4 r0 = prm[7u * g], r1 = prm[7u * g + 1u], r2 = prm[7u * g + 2u];
    fitM = transpose(mat3(r0.xyz, r1.xyz, r2.xyz));  // GLSL matrices are column-major
    fitT = vec3(r0.w, r1.w, r2.w);
    r0 = prm[7u * g + 3u], r1 = prm[7u * g + 4u], r2 = prm[7u * g + 5u];
    prevM = transpose(mat3(r0.xyz, r1.xyz, r2.xyz));
    prevT = vec3(r0.w, r1.w, r2.w);
    vec4 e = prm[7u * g + 6u];
    thr = e.x;
    hasPrev = e.y != 0.0;
}

// psi(r) / r of the loss at the threshold thr (1 at r = 0).
float factor(float r) {
    float u = r / thr;
    if (PASS == 1) return r <= thr ? 1.0 : thr / r;
    if (PASS == 2) return 1.0 / (1.0 + u * u);
    if (PASS == 3) {
        float d = 1.0 + u * u;
        return 1.0 / (d * d);
    }
    return r <= thr ? 1.0 : 0.0;
}

float maxDelta = 0.0;

// The IRLS weight of a point (d_a, d_b relative to the group's first points) with prior weight w0.
float irlsWeight(float w0, vec3 a, vec3 b) {
    float f = factor(length(b - (fitM * a + fitT)));
    if (hasPrev) maxDelta = max(maxDelta, abs(f - factor(length(b - (prevM * a + prevT)))));
    return w0 * f;
}

void add(inout Sums s, float w, vec3 a, vec3 b) {
    vec3 wa = w * a;
    s.w += w;
    s.a += wa;
    s.b += w * b;
    s.ab0 += wa.x * b;
    s.ab1 += wa.y * b;
    s.ab2 += wa.z * b;
    s.aa += dot(wa, a);
    s.bb += w * dot(b, b);
}

vec3 pointAt(bool dst, uint i) {
    uint f = 3u * i;
    int t = int(f >> 2u);
    uint c = f & 3u;
    vec4 v0 = dst ? imageLoad(dstTex, t) : imageLoad(srcTex, t);
    if (c <= 1u) return c == 0u ? v0.xyz : v0.yzw;
    vec4 v1 = dst ? imageLoad(dstTex, t + 1) : imageLoad(srcTex, t + 1);
    return c == 2u ? vec3(v0.zw, v1.x) : vec3(v0.w, v1.xy);
}

struct Block {
    vec3 a[4];
    vec3 b[4];
    vec4 w;
};

Block loadBlock(uint k) {
    Block B;
    int t = int(3u * k), last = int((3u * pc.n + 3u) >> 2) - 1;
    int t1 = min(t + 1, last), t2 = min(t + 2, last);
    vec4 a0 = imageLoad(srcTex, t), a1 = imageLoad(srcTex, t1), a2 = imageLoad(srcTex, t2);
    vec4 b0 = imageLoad(dstTex, t), b1 = imageLoad(dstTex, t1), b2 = imageLoad(dstTex, t2);
    B.a[0] = a0.xyz; B.a[1] = vec3(a0.w, a1.xy); B.a[2] = vec3(a1.zw, a2.x); B.a[3] = a2.yzw;
    B.b[0] = b0.xyz; B.b[1] = vec3(b0.w, b1.xy); B.b[2] = vec3(b1.zw, b2.x); B.b[3] = b2.yzw;
    B.w = WEIGHTED != 0 ? imageLoad(wTex, int(k)) : vec4(1.0);
    return B;
}

bool inRange(uint i, uint i0, uint i1) { return i >= i0 && i < i1; }

void addBlock(inout Sums s, Block B, uint i, uint i0, uint i1, vec3 sA, vec3 sB) {
    for (uint p = 0u; p < 4u; ++p) {
        bool inside = inRange(i + p, i0, i1);
        add(s, inside ? B.w[p] : 0.0, inside ? B.a[p] - sA : vec3(0.0), inside ? B.b[p] - sB : vec3(0.0));
    }
}

struct Moments {
    float w;
    vec3 ma, mb;
    Sums c;
};

void chanMerge(inout Moments m, Moments t) {
    float wn = m.w + t.w;
    float r = wn != 0.0 ? t.w / wn : 0.0;
    vec3 da = t.ma - m.ma, db = t.mb - m.mb;
    m.ma += r * da;
    m.mb += r * db;
    float s = m.w * r;
    vec3 sda = s * da;
    m.c.ab0 += t.c.ab0 + sda.x * db;
    m.c.ab1 += t.c.ab1 + sda.y * db;
    m.c.ab2 += t.c.ab2 + sda.z * db;
    m.c.aa += t.c.aa + dot(sda, da);
    m.c.bb += t.c.bb + s * dot(db, db);
    m.w = wn;
}

void mergeShifted(inout Moments m, Sums s) {
    float wn = m.w + s.w;
    float inv = wn != 0.0 ? 1.0 / wn : 0.0;
    vec3 da = s.a * inv, db = s.b * inv;
    m.ma += da;
    m.mb += db;
    m.c.ab0 += s.ab0 - s.a.x * db;
    m.c.ab1 += s.ab1 - s.a.y * db;
    m.c.ab2 += s.ab2 - s.a.z * db;
    m.c.aa += s.aa - dot(s.a, da);
    m.c.bb += s.bb - dot(s.b, db);
    m.w = wn;
}

uint nd = 0u;
vec3 d0, d1;

void seen(bool use, vec3 a) {
    bool first = nd == 0u;
    bool second = nd == 1u && any(notEqual(a, d0));
    bool third = nd == 2u && any(notEqual(a, d0)) && any(notEqual(a, d1));
    d0 = use && first ? a : d0;
    d1 = use && second ? a : d1;
    nd += use && (first || second || third) ? 1u : 0u;
}

void main() {
    uint g = gl_GlobalInvocationID.x;
    if (g >= pc.groups) return;
    uint i0 = offs[g] - pc.base, i1 = offs[g + 1u] - pc.base;
    uint j0 = i0 >> 2, j1 = (i1 + 3u) >> 2;
    Moments m = Moments(0.0, vec3(0.0), vec3(0.0), zeroSums());
    float raw = 0.0;
    if (i1 > i0) {
        vec3 oA = pointAt(false, i0), oB = pointAt(true, i0);
        loadFit(g);
        REDUCE_INNER_LOOP(j0, j1, Moments t = Moments(0.0, m.ma, m.mb, zeroSums()), {
            Block B = loadBlock(k);
            uint i = 4u * k;
            for (uint p = 0u; p < 4u; ++p) {
                bool inside = inRange(i + p, i0, i1);
                vec3 a = B.a[p];
                B.a[p] -= oA;
                B.b[p] -= oB;
                // Select, never multiply: a neighbour's NaN must not leak in.
                B.w[p] = inside ? irlsWeight(B.w[p], B.a[p], B.b[p]) : 0.0;
                seen(inside && B.w[p] > 0.0, a);
            }
            Sums s = zeroSums();
            addBlock(s, B, i, i0, i1, t.ma, t.mb);
            raw += s.aa + s.bb;
            mergeShifted(t, s);
        }, if (j == j0) m = t; else chanMerge(m, t))
    }
    storePartial(g, 6u, 0u, vec4(m.w, float(nd), m.c.aa, m.c.bb));
    storePartial(g, 6u, 1u, vec4(m.c.ab0, raw));
    storePartial(g, 6u, 2u, vec4(m.c.ab1, maxDelta));
    storePartial(g, 6u, 3u, vec4(m.c.ab2, 0.0));
    storePartial(g, 6u, 4u, vec4(m.ma, 0.0));
    storePartial(g, 6u, 5u, vec4(m.mb, 0.0));
}
