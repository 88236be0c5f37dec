#version 450
#extension GL_GOOGLE_include_directive : require
// Per-point sums of Horn's absolute orientation (host side: host/src/ops/align.cpp and
// host/src/ops/reduce.cpp; finish: host/src/solve/finish.cpp).
//
// For d_a = a - shiftA and d_b = b - shiftB, each partial holds 18 floats (in 5 vec4):
//   w, sum w d_a (3), sum w d_b (3), sum w d_a[k] d_b[l] (9, row k), sum w |d_a|^2, sum w |d_b|^2.
// The host adds the partials in double, in index order (bitwise deterministic, no atomics).
//
// PASS == 1 (residuals): with the fit known, each partial holds 2 floats (in 1 vec4): w and
//   sum w |d_b - (M d_a + T)|^2, M = s R and T = t + s R shiftA - shiftB from the parameters
//   (3 vec4 per group, rows of M with T in .w; one set in one-problem mode): the rmsd from the
//   residuals themselves, not from the cancellation Sbb - 2 s lambda + s^2 Saa.
//
// GROUPS == 0: one problem; invocation i sums the points of 4-point blocks [i*BLOCKS, (i+1)*BLOCKS)
//              of the chunk and writes partial i. The shift is the host's (push constants).
// GROUPS == 1: CSR groups; invocation g sums group g and writes partial g (6 vec4, layout in
//              host/src/solve/finish.hpp) in one read of the group: each 4-point block is summed
//              about the running means, then merged (means move, co-moments gain
//              P - Sa Sb^T / W: one division per block), INNER blocks at a time into a local set
//              that is merged into the total (Chan et al.), so the sums come centred and the
//              means follow as the shifts. Every point is first taken relative to the group's
//              first point (exact for a small cluster far from the origin; the host adds it back
//              in double), and the partial carries the block sums' size before centring, which
//              tells the host how many digits the centring cancelled (a dominant weight far from
//              the running means). The partial also counts the distinct source points
//              with positive weight (up to 3), so the host need not read the group again.
//              PASS 1 uses the group's first point as the shift (the host knows it exactly).
//
// Data path: the points are tightly packed float[3N], read through RGBA32F storage texel
// buffers, 3 texels = 4 points (one block); the last partial block of the chunk is read as a
// whole block (texel indices clamped to the view, points past the data masked), the groups'
// first points point by point from the same views. No shared memory, no barriers: sums live in
// registers, summed in two levels (REDUCE_INNER_LOOP in reduce.glsl).
#define REDUCE_STREAMS 3
#include "reduce.glsl"
layout(constant_id = 5) const int PASS = 0;

layout(binding = 0, rgba32f) uniform readonly imageBuffer srcTex;
layout(binding = 1, rgba32f) uniform readonly imageBuffer dstTex;
layout(binding = 2, rgba32f) uniform readonly imageBuffer wTex;
// Bindings 3 to 5 (the streams as storage buffers in the reduction runner's layout): unused here,
// every read goes through the texel views, whose 2^27 texels reach further than
// maxStorageBufferRange (128 MiB on lavapipe): 10^5 groups of up to 1000 points in one dispatch.
// Bindings 6 to 8 (offsets, parameters, partials): reduce.glsl.

struct Sums {
    float w;
    vec3 a, b, ab0, ab1, ab2;
    float aa, bb;  // PASS 0: sum w |d_a|^2, sum w |d_b|^2
    float rr;      // PASS 1: sum w |d_b - (M d_a + T)|^2 (the residuals)
};

Sums zeroSums() { return Sums(0.0, vec3(0.0), vec3(0.0), vec3(0.0), vec3(0.0), vec3(0.0), 0.0, 0.0, 0.0); }

mat3 fitM;  // PASS 1: the fit, d_a -> M d_a + T
vec3 fitT;

void loadFit(uint g) {
    vec4 r0 = prm[3u * g], r1 = prm[3u * g + 1u], r2 = prm[3u * g + 2u];
    fitM = transpose(mat3(r0.xyz, r1.xyz, r2.xyz));  // GLSL matrices are column-major
    fitT = vec3(r0.w, r1.w, r2.w);
}

void add(inout Sums s, float w, vec3 a, vec3 b) {
    if (PASS == 1) {
        vec3 d = b - (fitM * a + fitT);
        s.w += w;
        s.rr += w * dot(d, d);
        return;
    }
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

void merge(inout Sums s, Sums t) {
    s.w += t.w;
    s.a += t.a;
    s.b += t.b;
    s.ab0 += t.ab0;
    s.ab1 += t.ab1;
    s.ab2 += t.ab2;
    s.aa += t.aa;
    s.bb += t.bb;
    s.rr += t.rr;
}

// One partial of the one-problem mode: 5 vec4 (w, sa, sb, sab rows, saa, sbb, one pad);
// residual pass: 1 vec4 (w, sum of squares, 2 pads).
void store(uint slot, Sums s) {
    if (PASS == 1) {
        storePartial(slot, 1u, 0u, vec4(s.w, s.rr, 0.0, 0.0));
    } else {
        storePartial(slot, 5u, 0u, vec4(s.w, s.a));
        storePartial(slot, 5u, 1u, vec4(s.b, s.ab0.x));
        storePartial(slot, 5u, 2u, vec4(s.ab0.yz, s.ab1.xy));
        storePartial(slot, 5u, 3u, vec4(s.ab1.z, s.ab2));
        storePartial(slot, 5u, 4u, vec4(s.aa, s.bb, 0.0, 0.0));
    }
}

// Point i from its texel(s): floats 3i .. 3i+2 start at component (3i) mod 4 of texel 3i / 4 and
// run into the next texel from component 2 on. The views cover the data rounded up to whole
// texels (host/src/ops/reduce.cpp), so the texels read here exist.
vec3 pointAt(bool dst, uint i) {
    uint f = 3u * i;
    int t = int(f >> 2u);
    uint c = f & 3u;
    vec4 v0 = dst ? imageLoad(dstTex, t) : imageLoad(srcTex, t);
    if (c <= 1u) return c == 0u ? v0.xyz : v0.yzw;
    vec4 v1 = dst ? imageLoad(dstTex, t + 1) : imageLoad(srcTex, t + 1);
    return c == 2u ? vec3(v0.zw, v1.x) : vec3(v0.w, v1.xy);
}
vec3 srcAt(uint i) { return pointAt(false, i); }
vec3 dstAt(uint i) { return pointAt(true, i); }

// Block k (points 4k .. 4k+3), whole texels only: k < pc.n / 4.
struct Block {
    vec3 a[4];
    vec3 b[4];
    vec4 w;
};

// Block k; in the chunk's last, partial block the texels past the data are clamped to the last
// one the view has (the caller masks those points).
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

// Adds the points of block B (points i .. i+3) that lie in [i0, i1), relative to (sA, sB). Select,
// never multiply: a neighbour's NaN (or the bytes past the data) must not leak in.
void addBlock(inout Sums s, Block B, uint i, uint i0, uint i1, vec3 sA, vec3 sB) {
    for (uint p = 0u; p < 4u; ++p) {
        bool inside = inRange(i + p, i0, i1);
        add(s, inside ? B.w[p] : 0.0, inside ? B.a[p] - sA : vec3(0.0), inside ? B.b[p] - sB : vec3(0.0));
    }
}

void mainOne() {
    uint inv = gl_GlobalInvocationID.x;
    uint nBlocks = (pc.n + 3u) >> 2;
    uint b0 = inv * uint(BLOCKS);
    if (b0 >= nBlocks) return;
    uint b1 = min(b0 + uint(BLOCKS), nBlocks);
    uint full = pc.n >> 2;
    uint bf = min(b1, full);
    vec3 sA = pc.shiftA.xyz, sB = pc.shiftB.xyz;
    if (PASS == 1) loadFit(0u);
    Sums tot = zeroSums();
    REDUCE_INNER_LOOP(b0, bf, Sums s = zeroSums(), {
        Block B = loadBlock(k);
        add(s, B.w.x, B.a[0] - sA, B.b[0] - sB);
        add(s, B.w.y, B.a[1] - sA, B.b[1] - sB);
        add(s, B.w.z, B.a[2] - sA, B.b[2] - sB);
        add(s, B.w.w, B.a[3] - sA, B.b[3] - sB);
    }, merge(tot, s))
    if (b1 > full) {  // the chunk's last, partial block (masked)
        Sums s = zeroSums();
        addBlock(s, loadBlock(full), 4u * full, 0u, pc.n, sA, sB);
        merge(tot, s);
    }
    store(inv, tot);
}

// PASS 0 of the groups: running means and the co-moments about them (block sums about the
// current means merged per block, local sets merged per INNER blocks), so the sums come centred
// (the host's centring then cancels nothing) without a second read of the group. The running
// means (float) go to the host as the group's shifts.
struct Moments {
    float w;
    vec3 ma, mb;
    Sums c;  // c.a, c.b stay 0: sums about the running means
};

// Chan, Golub and LeVeque's merge of two sets of moments (the two-level sum: rounding grows
// with the INNER blocks of a local set plus the number of sets, not with the whole group).
void chanMerge(inout Moments m, Moments t) {
    float wn = m.w + t.w;
    float r = wn != 0.0 ? t.w / wn : 0.0;
    vec3 da = t.ma - m.ma, db = t.mb - m.mb;
    m.ma += r * da;
    m.mb += r * db;
    float s = m.w * r;  // W_m W_t / W
    vec3 sda = s * da;
    m.c.ab0 += t.c.ab0 + sda.x * db;
    m.c.ab1 += t.c.ab1 + sda.y * db;
    m.c.ab2 += t.c.ab2 + sda.z * db;
    m.c.aa += t.c.aa + dot(sda, da);
    m.c.bb += t.c.bb + s * dot(db, db);
    m.w = wn;
}

// Adds the sums s of a block taken about m's running means (s.a = sum w d_a, s.b = sum w d_b,
// the products and squares likewise): the means move by s.a / W_new, s.b / W_new and the
// co-moments gain s.ab - s.a s.b^T / W_new (one division per block, not per point).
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

// Distinct source points with positive weight among those seen (0 to 3; the host flags a group
// with fewer than 3 as too few points): the first two kept, compared exactly as the host does.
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

void mainGroups() {
    uint g = gl_GlobalInvocationID.x;
    if (g >= pc.groups) return;
    uint i0 = offs[g] - pc.base, i1 = offs[g + 1u] - pc.base;
    // Every block that holds a point of the group, the last partial block of the chunk too
    // (masked): a group's sums do not depend on where the chunks end.
    uint j0 = i0 >> 2, j1 = (i1 + 3u) >> 2;
    if (PASS == 1) {
        // The residuals of the host's fit, relative to the group's first point.
        Sums tot = zeroSums();
        if (i1 > i0) {
            vec3 sA = srcAt(i0), sB = dstAt(i0);
            loadFit(g);
            REDUCE_INNER_LOOP(j0, j1, Sums s = zeroSums(), addBlock(s, loadBlock(k), 4u * k, i0, i1, sA, sB),
                              merge(tot, s))
        }
        store(g, tot);
        return;
    }
    // Means relative to the group's first point (o): p - o is exact for a small cluster far from
    // the origin, so the means' rounding is that of the cluster's size, not of its distance.
    Moments m = Moments(0.0, vec3(0.0), vec3(0.0), zeroSums());
    float raw = 0.0;  // the block sums' sum w (|d_a|^2 + |d_b|^2) before centring (the cancellation)
    if (i1 > i0) {
        vec3 oA = srcAt(i0), oB = dstAt(i0);
        REDUCE_INNER_LOOP(j0, j1, Moments t = Moments(0.0, m.ma, m.mb, zeroSums()), {
            Block B = loadBlock(k);
            uint i = 4u * k;
            for (uint p = 0u; p < 4u; ++p) {
                seen(inRange(i + p, i0, i1) && B.w[p] > 0.0, B.a[p]);
                B.a[p] -= oA;
                B.b[p] -= oB;
            }
            Sums s = zeroSums();
            addBlock(s, B, i, i0, i1, t.ma, t.mb);
            raw += s.aa + s.bb;
            mergeShifted(t, s);
        }, if (j == j0) m = t; else chanMerge(m, t))
    }
    // 6 vec4: the sums about the means, then the means relative to the first point
    storePartial(g, 6u, 0u, vec4(m.w, float(nd), m.c.aa, m.c.bb));
    storePartial(g, 6u, 1u, vec4(m.c.ab0, raw));
    storePartial(g, 6u, 2u, vec4(m.c.ab1, 0.0));
    storePartial(g, 6u, 3u, vec4(m.c.ab2, 0.0));
    storePartial(g, 6u, 4u, vec4(m.ma, 0.0));
    storePartial(g, 6u, 5u, vec4(m.mb, 0.0));
}

void main() {
    if (GROUPS != 0) mainGroups();
    else mainOne();
}
