#version 450
// RANSAC hypotheses of rigid alignment (quatvk/ransac.hpp; host side: host/src/ops/align_ransac.cpp).
// One invocation per (problem, hypothesis): invocation k scores hypothesis k % H of problem k / H
// of the chunk. It draws 3 distinct indices with the hash of quatvk::ransacSample (bit for bit the
// host's), fits them exactly by the triad method in float32 (b - cb = R (a - ca), centred on the
// sample's centroids), and counts the points with |r|^2 <= T^2 over the whole problem, with the
// MSAC cost sum min(|r|^2, T^2). A degenerate sample (|u x v| <= kRansacCollinear |u| |v| for
// source or target) scores count 0, cost +inf. No shared memory, no barriers: the invocations of
// a workgroup mostly score the same problem and read the same point at the same time.
// Bindings: 0 src, 1 dst (tightly packed float[3N] of the chunk's points), 2 problems (uvec4:
// first point relative to the chunk, point count, problem index of the call, 0), 3 scores (uvec2:
// count, floatBitsToUint(cost)).
layout(local_size_x_id = 0) in;

layout(push_constant) uniform Push {
    uint total;      // problems * H in this chunk
    uint H;          // hypotheses per problem
    uint seedLo, seedHi;
    float thr2;      // T^2
    float collinear; // kRansacCollinear
} pc;

layout(std430, binding = 0) readonly buffer S { float src[]; };
layout(std430, binding = 1) readonly buffer D { float dst[]; };
layout(std430, binding = 2) readonly buffer P { uvec4 problems[]; };
layout(std430, binding = 3) writeonly buffer O { uvec2 scores[]; };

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

vec3 srcAt(uint i) { return vec3(src[3u * i], src[3u * i + 1u], src[3u * i + 2u]); }
vec3 dstAt(uint i) { return vec3(dst[3u * i], dst[3u * i + 1u], dst[3u * i + 2u]); }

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

void main() {
    uint k = gl_GlobalInvocationID.x;
    if (k >= pc.total) return;
    uint lp = k / pc.H, h = k - lp * pc.H;
    uvec4 pr = problems[lp];
    uint b = pr.x, n = pr.y;
    uint i0 = hash4(pr.z, h, 0u) % n;
    uint i1 = hash4(pr.z, h, 1u) % (n - 1u);
    uint i2 = hash4(pr.z, h, 2u) % (n - 2u);
    if (i1 >= i0) ++i1;
    uint lo = min(i0, i1), hi = max(i0, i1);
    if (i2 >= lo) ++i2;
    if (i2 >= hi) ++i2;
    vec3 a0 = srcAt(b + i0), a1 = srcAt(b + i1), a2 = srcAt(b + i2);
    vec3 b0 = dstAt(b + i0), b1 = dstAt(b + i1), b2 = dstAt(b + i2);
    mat3 fa, fb;
    bool okA = frameOf(a0, a1, a2, fa), okB = frameOf(b0, b1, b2, fb);
    if (!okA || !okB) {
        scores[k] = uvec2(0u, 0x7f800000u);  // +inf
        return;
    }
    mat3 R = fb * transpose(fa);
    vec3 ca = (a0 + a1 + a2) / 3.0, cb = (b0 + b1 + b2) / 3.0;
    uint count = 0u;
    float cost = 0.0;
    for (uint i = 0u; i < n; ++i) {
        vec3 r = (dstAt(b + i) - cb) - R * (srcAt(b + i) - ca);
        float r2 = dot(r, r);
        if (r2 <= pc.thr2) {
            ++count;
            cost += r2;
        } else {
            cost += pc.thr2;
        }
    }
    scores[k] = uvec2(count, floatBitsToUint(cost));
}
