// Body of the keyframe-track sampling kernels (slerp_tracks.comp: fast path, slerp_tracks_plain.comp:
// plain SSBOs). One dispatch samples a chunk of tracks in CSR layout; every query finds its track
// and then its key interval by binary search, and is interpolated by SLERP (slerp.glsl).
// Bindings, in order (all offsets local to the chunk):
//   0: keys (Quat)           1: key times (float, 4 per texel in the fast path)
//   2: query times (float, 4 per texel in the fast path)
//   3: per track (first key, key count, first key time, last key time) as 4 floats (the counts are
//      exact: < 2^24 keys per chunk)   4: query offsets (uint, nTracks + 1)
//   5: first track of each workgroup's queries (uint, groups + 1; the last entry is nTracks - 1)
//   6: out (Quat)            7: error flags (uint; atomicMin of the first bad query index)
// A query outside its track's key range (without clamping) or with a NaN time writes NaNs and
// records its index in flags[flagIndex]; the host turns that into an error naming track and time.
// mode 1 initialises flags[0 .. n) to 0xffffffff (one invocation; dispatched before the samples).
// Host side: host/src/ops/slerp.cpp.
layout(local_size_x_id = 0) in;

layout(push_constant) uniform Push {
    uint n;          // queries in this chunk (mode 1: flags to initialise)
    uint nTracks;
    uint clampMode;  // 1: clamp query times to the track's key range
    uint flagIndex;
    uint mode;       // 0: sample, 1: initialise the flags
    uint pad0, pad1, pad2;
    vec4 tail;       // query times 4 * (n / 4) ... n - 1
} pc;

#if QVK_FAST
layout(binding = 0, rgba32f) uniform readonly imageBuffer inKeys;
layout(binding = 1, rgba32f) uniform readonly imageBuffer inKeyTimes;
layout(binding = 2, rgba32f) uniform readonly imageBuffer inTimes;
layout(binding = 3, rgba32f) uniform readonly imageBuffer inTracks;
#else
layout(std430, binding = 0) readonly buffer InKeys { vec4 inKeys[]; };
layout(std430, binding = 1) readonly buffer InKeyTimes { float inKeyTimes[]; };
layout(std430, binding = 2) readonly buffer InTimes { float inTimes[]; };
layout(std430, binding = 3) readonly buffer InTracks { vec4 inTracks[]; };
#endif
layout(std430, binding = 4) readonly buffer QueryOffsets { uint queryOffsets[]; };
layout(std430, binding = 5) readonly buffer GroupTracks { uint groupTracks[]; };
#if QVK_FAST
layout(std430, binding = 6) writeonly buffer Out { u64vec2 outQ[]; };
#else
layout(std430, binding = 6) writeonly buffer Out { vec4 outQ[]; };
#endif
layout(std430, binding = 7) buffer Flags { uint flags[]; };

#if QVK_FAST
vec4 key(uint k) { return imageLoad(inKeys, int(k)); }
float keyTime(uint k) { return imageLoad(inKeyTimes, int(k >> 2u))[k & 3u]; }
vec4 times4(uint i) { return imageLoad(inTimes, int(i)); }
vec4 trackInfo(uint j) { return imageLoad(inTracks, int(j)); }
void store(uint e, vec4 q) {
    outQ[e] = u64vec2(packUint2x32(floatBitsToUint(q.xy)), packUint2x32(floatBitsToUint(q.zw)));
}
#else
vec4 key(uint k) { return inKeys[k]; }
float keyTime(uint k) { return inKeyTimes[k]; }
vec4 times4(uint i) { return vec4(inTimes[4u * i], inTimes[4u * i + 1u], inTimes[4u * i + 2u], inTimes[4u * i + 3u]); }
vec4 trackInfo(uint j) { return inTracks[j]; }
void store(uint e, vec4 q) { outQ[e] = q; }
#endif

// The track of query g: the last j in [lo, hi] with queryOffsets[j] <= g (tracks without queries
// are skipped by that rule).
uint findTrack(uint g, uint lo, uint hi) {
    while (lo < hi) {
        uint mid = (lo + hi + 1u) >> 1;
        if (queryOffsets[mid] <= g) lo = mid;
        else hi = mid - 1u;
    }
    return lo;
}

// The sample of track j at time t; ok = false for a time outside the range (or NaN).
vec4 sampleTrack(uint j, float t, out bool ok) {
    vec4 info = trackInfo(j);
    uint k0 = uint(info.x), k1 = k0 + uint(info.y);
    ok = !isnan(t);
    if (k1 - k0 == 1u) return qvk_normalize(key(k0));  // a constant track
    float ta = info.z, tb = info.w;
    if (pc.clampMode != 0u) t = t < ta ? ta : (t > tb ? tb : t);
    ok = ok && t >= ta && t <= tb;
    if (!ok) return vec4(0.0);
    // Invariant: keyTime(lo) <= t, hi = lo + (keys left); the interval is [lo, lo + 1].
    uint lo = k0, hi = k1 - 1u;
    while (hi - lo > 1u) {
        uint mid = (lo + hi) >> 1;
        if (keyTime(mid) <= t) lo = mid;
        else hi = mid;
    }
    float t0 = keyTime(lo), t1 = keyTime(hi);
    return qvk_slerp01(key(lo), key(hi), min((t - t0) / (t1 - t0), 1.0));
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (pc.mode == 1u) {
        if (i == 0u)
            for (uint k = 0u; k < pc.n; ++k) flags[k] = 0xffffffffu;
        return;
    }
    uint base = 4u * i;
    if (base >= pc.n) return;
    vec4 t4 = base + 4u <= pc.n ? times4(i) : pc.tail;
    uint w = gl_WorkGroupID.x;
    uint lo = groupTracks[w], hi = groupTracks[w + 1u];
    for (uint k = 0u; k < 4u; ++k) {
        uint g = base + k;
        if (g < pc.n) {
            uint j = findTrack(g, lo, hi);
            lo = j;  // queries are sorted by track
            bool ok;
            vec4 q = sampleTrack(j, t4[k], ok);
            if (!ok) {
                q = vec4(uintBitsToFloat(0x7fc00000u));
                atomicMin(flags[pc.flagIndex], g);
            }
            store(g, q);
        }
    }
}
