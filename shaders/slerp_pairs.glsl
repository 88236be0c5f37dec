// Body of the pairwise SLERP / NLERP kernels (slerp.comp: fast path, slerp_plain.comp: plain SSBOs).
// Each invocation handles 4 consecutive items (t is read as one vec4). Bindings, in order:
//   0: q0, 1: q1 (Quat = 4 floats), 2: t (float, 4 per texel in the fast path), 3: out (Quat)
// QVK_FAST 1: inputs through RGBA32F storage texel buffers (imageLoad), results as u64vec2 stores
// (shaderInt64); QVK_FAST 0: plain storage buffers only. The t values of a trailing partial group
// of 4 (n % 4 items) come in the push constants, so no buffer needs padding.
// Host side: host/src/ops/slerp.cpp.
layout(local_size_x_id = 0) in;
layout(constant_id = 1) const int OP = 0;  // 0 = slerp, 1 = nlerp
// 1: some t of the chunk is outside [0, 1] (or NaN). lavapipe executes both sides of every branch
// (masked), so the extrapolation code is compiled in only where it is needed.
layout(constant_id = 2) const int EXTRAP = 0;

layout(push_constant) uniform Push {
    uint n;      // items in this chunk
    uint bcast;  // bit 0: q0 is one element for all items, bit 1: q1, bit 2: t (value in tconst)
    float tconst;
    uint pad;
    vec4 tail;   // t of items 4 * (n / 4) ... n - 1
} pc;

#if QVK_FAST
layout(binding = 0, rgba32f) uniform readonly imageBuffer inQ0;
layout(binding = 1, rgba32f) uniform readonly imageBuffer inQ1;
layout(binding = 2, rgba32f) uniform readonly imageBuffer inT;
layout(std430, binding = 3) writeonly buffer Out { u64vec2 outQ[]; };
vec4 loadQ0(uint e) { return imageLoad(inQ0, int(e)); }
vec4 loadQ1(uint e) { return imageLoad(inQ1, int(e)); }
vec4 loadT4(uint i) { return imageLoad(inT, int(i)); }
void store(uint e, vec4 q) {
    outQ[e] = u64vec2(packUint2x32(floatBitsToUint(q.xy)), packUint2x32(floatBitsToUint(q.zw)));
}
#else
layout(std430, binding = 0) readonly buffer InQ0 { vec4 inQ0[]; };
layout(std430, binding = 1) readonly buffer InQ1 { vec4 inQ1[]; };
layout(std430, binding = 2) readonly buffer InT { float inT[]; };
layout(std430, binding = 3) writeonly buffer Out { vec4 outQ[]; };
vec4 loadQ0(uint e) { return inQ0[e]; }
vec4 loadQ1(uint e) { return inQ1[e]; }
vec4 loadT4(uint i) { return vec4(inT[4u * i], inT[4u * i + 1u], inT[4u * i + 2u], inT[4u * i + 3u]); }
void store(uint e, vec4 q) { outQ[e] = q; }
#endif

vec4 interp(vec4 a, vec4 b, float t) { return OP == 1 ? qvk_nlerp(a, b, t) : qvk_slerp(a, b, t, EXTRAP != 0); }

void main() {
    uint i = gl_GlobalInvocationID.x;
    uint base = 4u * i;
    if (base >= pc.n) return;
    vec4 t4;
    if ((pc.bcast & 4u) != 0u) t4 = vec4(pc.tconst);
    else if (base + 4u <= pc.n) t4 = loadT4(i);
    else t4 = pc.tail;
    bool b0 = (pc.bcast & 1u) != 0u, b1 = (pc.bcast & 2u) != 0u;
    vec4 c0 = b0 ? loadQ0(0u) : vec4(0.0), c1 = b1 ? loadQ1(0u) : vec4(0.0);
    for (uint k = 0u; k < 4u; ++k) {
        uint e = base + k;
        if (e < pc.n) {
            vec4 a = b0 ? c0 : loadQ0(e);
            vec4 b = b1 ? c1 : loadQ1(e);
            store(e, interp(a, b, t4[k]));
        }
    }
}
