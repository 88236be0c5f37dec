#version 450
#extension GL_GOOGLE_include_directive : require
// Keyframe-track sampling, compiled twice (cmake/Shaders.cmake): QVK_FAST=1 (ShaderId slerp_tracks:
// texel loads, u64vec2 stores) and QVK_FAST=0 (slerp_tracks_plain: storage buffers); the data path
// is shaders/io.glsl. One dispatch samples a chunk of tracks in CSR layout; every query finds its track,
// then its key interval by binary search, and is interpolated in the mode INTERP
// (quatvk/tracks.hpp). Times are double-float pairs (hi, lo), rebased on their track's first key
// time on the host: the search compares pairs, the fraction comes from pair differences.
// Bindings, in order (all offsets local to the chunk):
//   0: keys (Quat)   1: key times ((hi, lo) pairs, 2 per texel in the fast path)
//   2: query times ((hi, lo) pairs, padded to 4 queries)
//   3: per track 4 words (first key, key count | flags, bucket table offset, bucket scale), then
//      the bucket tables (see sampleTrack)
//   4: query offsets (uint, nTracks + 1)
//   5: first track of each workgroup's queries (uint, groups + 1; the last entry is nTracks - 1)
//   6: out (Quat)    7: error flags (uint; atomicMin of the first bad query index)
//   10, 11: angular rate, acceleration (vec4 per query; rotation spline with RATES only, else a
//      dummy binding never written)
//   8: in-tangents, 9: out-tangents (Quat; cubicspline only, else a dummy binding); rotation
//      spline: 8 holds the segment cubics, 6 texels (c3, c2, c1, e2, e1, R) per key (the segment
//      starting there)
// A query outside its track's key range (Extrapolate::error) or with a NaN time writes NaNs and
// records its index in flags[flagIndex]; the host turns that into an error naming track and time.
// mode 1 initialises flags[0 .. n) to 0xffffffff (one invocation; dispatched before the samples).
// mode 2 (EVEN 2 only) builds the bucket tables of binding 3, whose places and scales the host set
// (prepareChunk), from the key times: n = the chunk's keys, 32 keys per invocation (strided); the
// samples follow after a barrier.
// Host side: host/src/ops/tracks.cpp, track_tables.cpp, splines.cpp.
#include "io.glsl"
#include "slerp.glsl"

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const int INTERP = 0;  // 0 slerp, 1 nlerp, 2 step, 3 cubicspline, 4 rotation spline
layout(constant_id = 2) const int EXTEND = 0;  // 1: Extrapolate::extend (SLERP extrapolation code compiled in)
layout(constant_id = 3) const int RATES = 0;   // rotation spline: 1 = also angular rate and acceleration
layout(constant_id = 4) const int EVEN = 0;    // 1: the evenly-spaced guess on tracks flagged even;
                                               // 2: the bucket index on tracks that have one
layout(constant_id = 5) const int VECTOR = 0;  // 1: a translation channel (host/src/ops/rigid_tracks.cpp): keys
                                               // (x, y, z, 0), INTERP 0 linear, 2 step, 3 cubicspline, not normalised
#define QVK_TRACK_STEPS 2  // key steps tried from the evenly-spaced guess before the binary search

layout(push_constant) uniform Push {
    uint n;          // queries in this chunk (mode 1: flags to initialise)
    uint nTracks;
    uint clampMode;  // 1: clamp query times to the track's key range
    uint flagIndex;
    uint mode;       // 0: sample, 1: initialise the flags, 2: build the bucket tables
    uint pad0, pad1, pad2;
} pc;

QVK_IN4(0, key)
QVK_IN4(8, tanIn)
QVK_IN4(9, tanOut)
QVK_OUT4(6, store)
// Times: (hi, lo) pairs, 2 per texel in the fast path, vec2 elements in the plain one.
#if QVK_FAST
layout(binding = 1, rgba32f) uniform readonly imageBuffer inKeyTimes;
layout(binding = 2, rgba32f) uniform readonly imageBuffer inTimes;
#else
layout(std430, binding = 1) readonly buffer InKeyTimes { vec2 inKeyTimes[]; };
layout(std430, binding = 2) readonly buffer InTimes { vec2 inTimes[]; };
#endif
layout(std430, binding = 3) buffer InTracks { uint trackData[]; };  // written by mode 2 only
layout(std430, binding = 4) readonly buffer QueryOffsets { uint queryOffsets[]; };
layout(std430, binding = 5) readonly buffer GroupTracks { uint groupTracks[]; };
layout(std430, binding = 7) buffer Flags { uint flags[]; };
layout(std430, binding = 10) writeonly buffer OutRate { vec4 outRate[]; };
layout(std430, binding = 11) writeonly buffer OutAcc { vec4 outAcc[]; };

#if QVK_FAST
vec2 keyTime(uint k) {
    vec4 p = imageLoad(inKeyTimes, int(k >> 1u));
    return (k & 1u) != 0u ? p.zw : p.xy;
}
// The times of queries 4i .. 4i + 3 as (hi, lo) pairs.
void times4(uint i, out vec4 a, out vec4 b) {
    a = imageLoad(inTimes, int(2u * i));
    b = imageLoad(inTimes, int(2u * i + 1u));
}
#else
vec2 keyTime(uint k) { return inKeyTimes[k]; }
void times4(uint i, out vec4 a, out vec4 b) {
    a = vec4(inTimes[4u * i], inTimes[4u * i + 1u]);
    b = vec4(inTimes[4u * i + 2u], inTimes[4u * i + 3u]);
}
#endif

// a <= b for normalised (hi, lo) pairs (hi = float(x), lo = float(x - hi)).
bool pairLE(vec2 a, vec2 b) { return a.x < b.x || (a.x == b.x && a.y <= b.y); }
// a - b in float: the hi difference is exact where a and b are within a factor 2 (Sterbenz), else
// rounded once relative to the result; `precise` keeps the compiler from reassociating.
float pairDiff(vec2 a, vec2 b) {
    precise float h = a.x - b.x;
    precise float l = a.y - b.y;
    precise float r = h + l;
    return r;
}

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

// sum c[i] z^i (Horner), 7 terms.
float qvk_series7(float z, float c0, float c1, float c2, float c3, float c4, float c5, float c6) {
    return c0 + z * (c1 + z * (c2 + z * (c3 + z * (c4 + z * (c5 + z * c6)))));
}

// Angular rate and acceleration of the rotation exp(r) from d(rotvec)/dt = rd and its derivative
// rdd, as scipy's RotationSpline computes them (host/src/cpu/spline.cpp in double). The
// coefficients k2 = (n - sin n)/n^3, k1' = (2 - 2 cos n - n sin n)/n^4 and
// k2' = (-2n + 3 sin n - n cos n)/n^5 cancel badly in float32 for small n: below n = 2 they come
// from their Taylor series (7 terms, truncation below 1e-11 relative); k1 = (1 - cos n)/n^2 from
// the half-angle sine.
void splineRates(vec3 r, vec3 rd, vec3 rdd, out vec3 rate, out vec3 acc) {
    float n = length(r), z = n * n;
    float h = 0.5 * n;
    vec2 sch = qvk_sincos(h);
    float sinc = h < 1e-3 ? 1.0 - h * h / 6.0 : sch.x / h;
    float k1 = 0.5 * sinc * sinc;
    float k2, a1, a2;
    if (n < 2.0) {
        k2 = qvk_series7(z, 1.0 / 6.0, -1.0 / 120.0, 1.0 / 5040.0, -1.0 / 362880.0, 2.505210838544172e-08,
                         -1.6059043836821613e-10, 7.6471637318198164e-13);
        a1 = qvk_series7(z, 1.0 / 12.0, -1.0 / 180.0, 1.0 / 6720.0, -1.0 / 453600.0, 2.08767569878681e-08,
                         -1.376489471727567e-10, 6.6912682653423392e-13);
        a2 = qvk_series7(z, -1.0 / 60.0, 1.0 / 1260.0, -1.0 / 60480.0, 1.0 / 4989600.0, -1.6059043836821615e-09,
                         9.1765964781837793e-12, -3.936040156083729e-14);
    } else {
        vec2 sc = qvk_sincos(n);
        k2 = (n - sc.x) / (z * n);
        a1 = (2.0 - 2.0 * sc.y - n * sc.x) / (z * z);
        a2 = (-2.0 * n + 3.0 * sc.x - n * sc.y) / (z * z * n);
    }
    // (I - k1 [r]x + k2 [r]x^2) v
    vec3 crd = cross(r, rd);
    rate = rd - k1 * crd + k2 * cross(r, crd);
    vec3 crdd = cross(r, rdd);
    vec3 ccp = cross(r, crd), dccp = cross(rd, crd);
    acc = rdd - k1 * crdd + k2 * cross(r, crdd) + dot(r, rd) * (a1 * crd + a2 * ccp) + k2 * dccp;
}

// The sample of track j at time t; ok = false for a time outside the range (without clamp or
// extend) or a NaN time.
vec4 sampleTrack(uint j, vec2 t, out bool ok, out vec3 rate, out vec3 acc) {
    uvec4 info = uvec4(trackData[4u * j], trackData[4u * j + 1u], trackData[4u * j + 2u], trackData[4u * j + 3u]);
    bool even = (info.y & 0x80000000u) != 0u;     // keys evenly spaced: set by the host (prepareChunk)
    bool bucketed = (info.y & 0x40000000u) != 0u;  // a bucket table at trackData[info.z]
    info.y &= 0x3fffffffu;                         // the key count
    uint k0 = info.x, k1 = k0 + info.y;
    ok = !isnan(t.x) && !isnan(t.y);
    rate = vec3(0.0);
    acc = vec3(0.0);
    if (info.y == 1u) return VECTOR != 0 ? key(k0) : qvk_normalize(key(k0));  // a constant track
    vec2 ta = keyTime(k0), tb = keyTime(k1 - 1u);
    bool before = !pairLE(ta, t), after = !pairLE(t, tb);
    bool held = pc.clampMode != 0u && (before || after);  // clamped: zero rate and acceleration
    if (pc.clampMode != 0u || (INTERP == 2 && EXTEND != 0)) {
        t = before ? ta : (after ? tb : t);
        before = false;
        after = false;
    }
    if (EXTEND == 0) ok = ok && !before && !after;
    if (!ok) return vec4(0.0);
    // The interval [lo, lo + 1]: lo = the last key with keyTime(lo) <= t, clamped to [k0, k1 - 2].
    // Invariant of the search: keyTime(lo) <= t (or lo = k0), keyTime(hi) > t (or hi = k1 - 1).
    // On tracks whose keys the host found evenly spaced (each key within one place of where an even
    // spacing puts it), first a guess from t's fraction of the track's time span, checked and moved
    // by up to QVK_TRACK_STEPS keys; where it brackets t the search below does nothing. Every
    // narrowing keeps the invariant, so the result is the binary search's on any key times (on
    // irregular keys the guess is not tried). lavapipe runs the code of a branch whether or not a
    // lane takes it, so the guess is compiled in only where the host asks (EVEN, per chunk: most of
    // its queries on even tracks); there it took ~20 % off the device time, and ~11 % was added to
    // chunks of irregular keys when it was always compiled in.
    uint lo = k0, hi = k1 - 1u;
    if (EVEN == 1 && even) {
        float span = pairDiff(tb, ta);
        float f = span > 0.0 ? clamp(pairDiff(t, ta) / span, 0.0, 1.0) : 0.0;
        uint g = min(k0 + uint(f * float(info.y - 1u)), k1 - 2u);
        for (int step = 0; step <= QVK_TRACK_STEPS; ++step) {
            bool atLo = g == k0 || pairLE(keyTime(g), t);            // keyTime(g) <= t
            bool atHi = g + 1u == k1 - 1u || !pairLE(keyTime(g + 1u), t);  // keyTime(g + 1) > t
            if (atLo && atHi) {
                lo = g;
                hi = g + 1u;
                break;
            }
            if (atLo) lo = max(lo, g + 1u);  // keyTime(g + 1) <= t too
            else hi = min(hi, g);            // keyTime(g) > t
            if (hi - lo <= 1u) break;
            g = atLo ? g + 1u : g - 1u;
        }
    }
    // Bucket index (EVEN 2, tracks the host gave a table): bucket(x) = uint(min(max(x.x, 0), tb.x) * s)
    // with s = uintBitsToFloat(info.w) a power of two, so the product is exact and the host computes
    // the same buckets (bucketTable in host/src/ops/track_tables.cpp). bucket() is monotone in the pair
    // order, so every key of a lower bucket than t's is < t and every key of a higher one is > t:
    // with start[b] = the first key (of the track) whose bucket is >= b, keyTime(k0 + start[b] - 1)
    // <= t (or start[b] = 0) and keyTime(k0 + start[b + 1]) > t (or it is the last key). That is the
    // search's invariant, so the search within gives the interval of the full one, bit for bit.
    if (EVEN == 2 && bucketed) {
        uint b = uint(clamp(t.x, 0.0, tb.x) * uintBitsToFloat(info.w));
        uint s0 = trackData[info.z + b], s1 = trackData[info.z + b + 1u];
        lo = max(k0 + s0, k0 + 1u) - 1u;
        hi = min(k0 + s1, k1 - 1u);
    }
    while (hi - lo > 1u) {
        uint mid = (lo + hi) >> 1;
        if (pairLE(keyTime(mid), t)) lo = mid;
        else hi = mid;
    }
    vec2 t0 = keyTime(lo), t1 = keyTime(hi);
    float d = pairDiff(t1, t0);
    float u = pairDiff(t, t0) / d;
    vec4 a = key(lo), b = key(hi);
    vec4 q;
    if (VECTOR != 0) {
        // Translations (quatvk/rigid_tracks.hpp): (1 - u) a + u b, exact on the keys; extend continues
        // the interval's line (cubicspline too); step holds the key (t was clamped for extend).
        if (INTERP == 2) return u >= 1.0 ? b : a;
        float s = clamp(u, 0.0, 1.0);
        if (EXTEND != 0 && (before || after)) s = u;
        if (INTERP == 3 && !(before || after)) {
            float s2 = s * s, s3 = s2 * s;
            return (2.0 * s3 - 3.0 * s2 + 1.0) * a + (d * (s3 - 2.0 * s2 + s)) * tanOut(lo) +
                   (3.0 * s2 - 2.0 * s3) * b + (d * (s3 - s2)) * tanIn(hi);
        }
        return (1.0 - s) * a + s * b;
    }
    if (INTERP == 4) {
        // RotationSpline: key_lo * exp(r(tau)); extend continues the end segment's cubic (scipy).
        // The expansion about the nearer end of the segment (host/src/ops/splines.cpp, sampleSplinesWith).
        float tau = pairDiff(t, t0), sig = pairDiff(t, t1);
        uint c = 6u * lo;
        vec3 c3 = tanIn(c).xyz, r, rd, rdd;
        bool nearStart = tau <= 0.5 * d;
        float x = nearStart ? tau : sig;
        vec3 p2 = tanIn(nearStart ? c + 1u : c + 3u).xyz, p1 = tanIn(nearStart ? c + 2u : c + 4u).xyz;
        r = ((c3 * x + p2) * x + p1) * x + (nearStart ? vec3(0.0) : tanIn(c + 5u).xyz);
        if (RATES != 0) {
            rd = (3.0 * c3 * x + 2.0 * p2) * x + p1;
            rdd = 6.0 * c3 * x + 2.0 * p2;
            splineRates(r, rd, rdd, rate, acc);
            if (held) {
                rate = vec3(0.0);
                acc = vec3(0.0);
            }
        }
        float th = length(r);
        vec2 sc = qvk_sincos(0.5 * th);
        float k = th < 1e-3 ? 0.5 - th * th / 48.0 : sc.x / th;
        // Normalised: far outside the range (|r| beyond ~6000 rad) the float32 sine is not reduced.
        return qvk_normalize(qvk_mul(a, vec4(r * k, sc.y)));
    }
    if (INTERP == 0) q = qvk_slerp01(a, b, clamp(u, 0.0, 1.0));
    else if (INTERP == 1) q = qvk_nlerp(a, b, clamp(u, 0.0, 1.0));
    else if (INTERP == 2) q = qvk_normalize(u >= 1.0 ? b : a);
    else {
        float s = clamp(u, 0.0, 1.0), s2 = s * s, s3 = s2 * s;
        vec4 p = (2.0 * s3 - 3.0 * s2 + 1.0) * a + (d * (s3 - 2.0 * s2 + s)) * tanOut(lo) + (3.0 * s2 - 2.0 * s3) * b +
                 (d * (s3 - s2)) * tanIn(hi);
        q = qvk_normalize(p);
    }
    // Normalised: far extrapolation (large |u|) amplifies the rounding of the weights.
    if (EXTEND != 0 && INTERP != 2) q = (before || after) ? qvk_normalize(qvk_slerp(a, b, u, true)) : q;
    return q;
}

// Mode 2: the bucket tables, start[b] = the first key whose bucket is >= b (bucketTable in
// host/src/ops/track_tables.cpp states the same table), for keys [k, end) of the chunk: key i of a
// track writes the buckets after its predecessor's up to its own, the last key also start[nb] = n.
// Every entry is written once; the buckets are the samples' (same high floats, same exact product).
#define QVK_TABLE_KEYS 32u  // keys per invocation: one track search, each key time read once
void bucketKeys(uint k, uint end) {
    uint lo = 0u, hi = pc.nTracks;  // the track of key k: the last j whose first key is <= k
    while (hi - lo > 1u) {
        uint mid = (lo + hi) >> 1;
        if (trackData[4u * mid] <= k) lo = mid;
        else hi = mid;
    }
    uint j = lo, k0 = 0u, n = 0u, at = 0u, prev = 0u;
    float s = 0.0, last = 0.0;
    bool table = false;
    for (; k < end; ++k) {
        if (k == k0 + n || n == 0u) {  // the track's first key (or the first of this invocation)
            j = n == 0u ? j : j + 1u;
            k0 = trackData[4u * j];
            uint count = trackData[4u * j + 1u];
            n = count & 0x3fffffffu;
            table = (count & 0x40000000u) != 0u;
            at = trackData[4u * j + 2u];
            s = uintBitsToFloat(trackData[4u * j + 3u]);
            last = table ? keyTime(k0 + n - 1u).x : 0.0;
            if (table && k > k0) prev = uint(clamp(keyTime(k - 1u).x, 0.0, last) * s);
        }
        if (!table) continue;
        uint i = k - k0;
        uint bk = uint(clamp(keyTime(k).x, 0.0, last) * s);
        for (uint b = i == 0u ? 0u : prev + 1u; b <= bk; ++b) trackData[at + b] = i;
        if (i + 1u == n) trackData[at + bk + 1u] = n;
        prev = bk;
    }
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (pc.mode == 1u) {
        if (i == 0u)
            for (uint k = 0u; k < pc.n; ++k) flags[k] = 0xffffffffu;
        return;
    }
    if (pc.mode == 2u) {
        if (EVEN == 2)
            for (uint k = i * QVK_TABLE_KEYS; k < pc.n; k += gl_NumWorkGroups.x * gl_WorkGroupSize.x * QVK_TABLE_KEYS)
                bucketKeys(k, min(k + QVK_TABLE_KEYS, pc.n));
        return;
    }
    uint base = 4u * i;
    if (base >= pc.n) return;
    vec4 ta, tb;
    times4(i, ta, tb);
    vec2 t4[4] = vec2[4](ta.xy, ta.zw, tb.xy, tb.zw);
    uint w = gl_WorkGroupID.x;
    uint lo = groupTracks[w], hi = groupTracks[w + 1u];
    for (uint k = 0u; k < 4u; ++k) {
        uint g = base + k;
        if (g < pc.n) {
            uint j = findTrack(g, lo, hi);
            lo = j;  // queries are sorted by track
            bool ok;
            vec3 rate, acc;
            vec4 q = sampleTrack(j, t4[k], ok, rate, acc);
            if (!ok) {
                q = vec4(uintBitsToFloat(0x7fc00000u));
                rate = q.xyz;
                acc = q.xyz;
                atomicMin(flags[pc.flagIndex], g);
            }
            store(g, q);
            if (RATES != 0) {
                outRate[g] = vec4(rate, 0.0);
                outAcc[g] = vec4(acc, 0.0);
            }
        }
    }
}
