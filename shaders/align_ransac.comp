#version 450
// RANSAC hypotheses of rigid alignment (quatvk/ransac.hpp; host side: host/src/ops/align_ransac.cpp).
// One workgroup of 32 invocations per (problem, block of 32 K hypotheses, K = 8 from 256 on):
// workgroup w scores hypotheses [32 K (w % B), 32 K (w % B + 1)) of problem w / B of the chunk
// (B = pc.blocks), each invocation K of them (h = 32 K (w % B) + 32 j + local id, j < K) in one
// read of the points.
// Each hypothesis draws 3 distinct indices with the hash of quatvk::ransacSample (bit for bit the
// host's), fits them exactly by the triad method in float32 (b - cb = R (a - ca), centred on the
// sample's centroids), and counts the points with |r|^2 <= T^2 over the whole problem, with the
// MSAC cost sum min(|r|^2, T^2) (summed in point order). A degenerate sample
// (|u x v| <= kRansacCollinear |u| |v| for source or target) scores nothing. The workgroup keeps
// its best hypothesis (more inliers, then a lower cost, then the lower index; shared memory, one
// tree of barriers) and writes it: the host merges a problem's blocks in order with the same rule.
// Data path: the points are tightly packed float[3N], read through RGBA32F storage texel buffers,
// 3 texels = 4 points (one block; lavapipe lowers storage-buffer loads to per-lane loops, texel
// loads are vectorised); the blocks at the problem's ends are masked.
// Bindings: 0 src, 1 dst (texel views of the chunk's points), 2 problems (uvec4: first point
// relative to the chunk, point count, problem index of the call, 0), 3 best (uvec4 per workgroup:
// count, floatBitsToUint(cost), hypothesis, 0; none: 0, +inf, 0xffffffff).
layout(local_size_x_id = 0) in;  // 32 (the host's kWorkgroup; the shared array below)

layout(push_constant) uniform Push {
    uint points;     // points in this chunk (the views' data)
    uint H;          // hypotheses per problem
    uint seedLo, seedHi;
    float thr2;      // T^2
    float collinear; // kRansacCollinear
    uint blocks;     // workgroups per problem: ceil(H / 256)
    uint pad;
} pc;

layout(binding = 0, rgba32f) uniform readonly imageBuffer srcTex;
layout(binding = 1, rgba32f) uniform readonly imageBuffer dstTex;
layout(std430, binding = 2) readonly buffer P { uvec4 problems[]; };
layout(std430, binding = 3) writeonly buffer O { uvec4 best[]; };

// K: hypotheses per invocation, 1 .. KMAX (the host's, from H: no workgroup scores many more
// hypotheses than a problem has).
layout(constant_id = 1) const uint K = 8u;
const uint WG = 32u, KMAX = 8u;
shared uvec4 pick[WG];

uint mixBits(uint x) {
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return x;
}

uint hash4(uint problem, uint h, uint draw) {
    uint v = mixBits(pc.seedLo ^ 0x9e3779b9u);
    v = mixBits(v ^ pc.seedHi);
    v = mixBits(v ^ problem);
    v = mixBits(v ^ h);
    return mixBits(v ^ draw);
}

// Point i from its texel(s): floats 3i .. 3i+2 start at component (3i) mod 4 of texel 3i / 4 and
// run into the next texel from component 2 on (the views cover the data rounded up to texels).
vec3 pointAt(bool dst, uint i) {
    uint f = 3u * i;
    int t = int(f >> 2u);
    uint c = f & 3u;
    vec4 v0 = dst ? imageLoad(dstTex, t) : imageLoad(srcTex, t);
    if (c <= 1u) return c == 0u ? v0.xyz : v0.yzw;
    vec4 v1 = dst ? imageLoad(dstTex, t + 1) : imageLoad(srcTex, t + 1);
    return c == 2u ? vec3(v0.zw, v1.x) : vec3(v0.w, v1.xy);
}

// The orthonormal frame (columns e1, e2, e3) of a triangle; false: degenerate.
bool frameOf(vec3 p0, vec3 p1, vec3 p2, out mat3 f) {
    vec3 u = p1 - p0, v = p2 - p0, w = cross(u, v);
    float nu = length(u), nv = length(v), nw = length(w);
    f = mat3(1.0);
    if (!(nw > pc.collinear * nu * nv) || isinf(nw) || isnan(nw)) return false;
    vec3 e1 = u / nu, e3 = w / nw;
    f = mat3(e1, cross(e3, e1), e3);
    return true;
}

// Whether score a beats b: more inliers, then a lower cost, then the lower hypothesis index.
bool better(uvec4 a, uvec4 b) {
    if (a.x != b.x) return a.x > b.x;
    float ca = uintBitsToFloat(a.y), cb = uintBitsToFloat(b.y);
    if (ca != cb) return ca < cb;
    return a.z < b.z;
}

mat3 R[KMAX];
vec3 ca[KMAX], cb[KMAX];
uint count[KMAX];
float cost[KMAX];

// Scores the points of block k (points 4k .. 4k+3) in [i0, i1) for every hypothesis of the invocation.
void scoreBlock(uint k, uint i0, uint i1, int last) {
    int t = int(3u * k), t1 = min(t + 1, last), t2 = min(t + 2, last);
    vec4 x0 = imageLoad(srcTex, t), x1 = imageLoad(srcTex, t1), x2 = imageLoad(srcTex, t2);
    vec4 y0 = imageLoad(dstTex, t), y1 = imageLoad(dstTex, t1), y2 = imageLoad(dstTex, t2);
    vec3 A[4] = vec3[4](x0.xyz, vec3(x0.w, x1.xy), vec3(x1.zw, x2.x), x2.yzw);
    vec3 B[4] = vec3[4](y0.xyz, vec3(y0.w, y1.xy), vec3(y1.zw, y2.x), y2.yzw);
    for (uint p = 0u; p < 4u; ++p) {
        uint i = 4u * k + p;
        bool use = i >= i0 && i < i1;
        for (uint j = 0u; j < K; ++j) {
            vec3 r = (B[p] - cb[j]) - R[j] * (A[p] - ca[j]);
            float r2 = dot(r, r);
            bool hit = r2 <= pc.thr2;
            count[j] += use && hit ? 1u : 0u;
            if (use) cost[j] += hit ? r2 : pc.thr2;
        }
    }
}

void main() {
    uint wg = gl_WorkGroupID.x, lid = gl_LocalInvocationID.x;
    uint lp = wg / pc.blocks, blk = wg - lp * pc.blocks;
    uvec4 pr = problems[lp];
    uint b = pr.x, n = pr.y;
    bool ok[KMAX];
    uint hyp[KMAX];
    for (uint j = 0u; j < K; ++j) {
        uint h = blk * (WG * K) + j * WG + lid;
        hyp[j] = h;
        uint hs = min(h, pc.H - 1u);  // past H: computed, never kept
        uint i0 = hash4(pr.z, hs, 0u) % n;
        uint i1 = hash4(pr.z, hs, 1u) % (n - 1u);
        uint i2 = hash4(pr.z, hs, 2u) % (n - 2u);
        if (i1 >= i0) ++i1;
        uint lo = min(i0, i1), hi = max(i0, i1);
        if (i2 >= lo) ++i2;
        if (i2 >= hi) ++i2;
        vec3 a0 = pointAt(false, b + i0), a1 = pointAt(false, b + i1), a2 = pointAt(false, b + i2);
        vec3 b0 = pointAt(true, b + i0), b1 = pointAt(true, b + i1), b2 = pointAt(true, b + i2);
        mat3 fa, fb;
        bool okA = frameOf(a0, a1, a2, fa), okB = frameOf(b0, b1, b2, fb);
        ok[j] = okA && okB && h < pc.H;
        R[j] = fb * transpose(fa);
        ca[j] = (a0 + a1 + a2) / 3.0;
        cb[j] = (b0 + b1 + b2) / 3.0;
    }
    for (uint j = 0u; j < K; ++j) count[j] = 0u, cost[j] = 0.0;
    // Every block that holds a point of the problem, in point order, the points outside it
    // masked (one loop: the kernel compiles in a third of the time of a split one, as fast).
    uint k0 = b >> 2, k1 = (b + n + 3u) >> 2;
    int last = int((3u * pc.points + 3u) >> 2) - 1;
    for (uint k = k0; k < k1; ++k) scoreBlock(k, b, b + n, last);
    uvec4 mine = uvec4(0u, 0x7f800000u, 0xffffffffu, 0u);  // none: 0 inliers, +inf
    for (uint j = 0u; j < K; ++j) {
        uvec4 s = uvec4(count[j], floatBitsToUint(cost[j]), hyp[j], 0u);
        if (ok[j] && better(s, mine)) mine = s;
    }
    pick[lid] = mine;
    barrier();
    for (uint s = WG / 2u; s > 0u; s >>= 1u) {
        if (lid < s) {
            uvec4 o = pick[lid + s];
            if (better(o, pick[lid])) pick[lid] = o;
        }
        barrier();
    }
    if (lid == 0u) best[wg] = pick[0];
}
