#version 450
#extension GL_GOOGLE_include_directive : require
// Reduction of rotations by symmetry (quatvk/symmetry.hpp; host side: host/src/ops/reduce_rotations.cpp).
// One invocation per rotation p: over every pair (l, r) of left x right, |w| of l p r (the scalar
// part: dot(l p, (-r.xyz, r.w))); the chosen pair is the first in l-major order whose |w| is
// within pc.tol of the largest (two passes: the largest, then the first above it - tol); writes
// the canonical unit quaternion of l p r and the two indices. Bindings, in order:
//   0: p (Quat = 4 floats, any non-zero norm), 1: left, 2: right (unit quaternions, normalised on
//   the host), 3: out (Quat), 4: left indices (uint), 5: right indices (uint).
#include "quat.glsl"

layout(local_size_x_id = 0) in;

layout(push_constant) uniform Push {
    uint n;     // rotations p in this chunk
    uint nl;    // |left| >= 1
    uint nr;    // |right| >= 1
    float tol;  // kReduceTieTol
} pc;

layout(std430, binding = 0) readonly buffer P { vec4 p[]; };
layout(std430, binding = 1) readonly buffer L { vec4 lq[]; };
layout(std430, binding = 2) readonly buffer R { vec4 rq[]; };
layout(std430, binding = 3) writeonly buffer O { vec4 outq[]; };
layout(std430, binding = 4) writeonly buffer LI { uint li[]; };
layout(std430, binding = 5) writeonly buffer RI { uint ri[]; };

// |w| of a r for a = l p: the scalar part of the Hamilton product.
float scalarPart(vec4 a, vec4 r) { return abs(a.w * r.w - dot(a.xyz, r.xyz)); }

void main() {
    uint k = gl_GlobalInvocationID.x;
    if (k >= pc.n) return;
    vec4 u = qvk_normalize(p[k]);
    float best = -1.0;
    for (uint i = 0u; i < pc.nl; ++i) {
        vec4 a = qvk_mul(lq[i], u);
        for (uint j = 0u; j < pc.nr; ++j) best = max(best, scalarPart(a, rq[j]));
    }
    // The first pair at or above best - tol (the best pair itself is, so the loop ends there at
    // the latest; the same arithmetic as above, so its |w| is the very value of the first pass).
    float threshold = best - pc.tol;
    uint bi = 0u, bj = 0u;
    bool found = false;
    for (uint i = 0u; i < pc.nl && !found; ++i) {
        vec4 a = qvk_mul(lq[i], u);
        for (uint j = 0u; j < pc.nr; ++j) {
            if (scalarPart(a, rq[j]) >= threshold) {
                bi = i;
                bj = j;
                found = true;
                break;
            }
        }
    }
    vec4 q = qvk_mul(qvk_mul(lq[bi], u), rq[bj]);
    outq[k] = qvk_canonical(q * inversesqrt(dot(q, q)));
    li[k] = bi;
    ri[k] = bj;
}
