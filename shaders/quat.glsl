// quat.glsl: the one home of the GPU quaternion math. Layout x, y, z, w (vec4 .xyzw, scalar last),
// Hamilton product, p' = q p q*. Transcendental functions are our own: lavapipe's built-in acos
// and atan are not accurate enough for the angle bound kAngleTol (tests/gpu_math_test.cpp
// measures both; the figures are in docs/design/decisions.md).
#ifndef QUATVK_QUAT_GLSL
#define QUATVK_QUAT_GLSL

const float QVK_PI = 3.14159265358979;
const float QVK_PI_2 = 1.57079632679490;
const float QVK_PI_4 = 0.785398163397448;

// ---- accurate scalar functions (float32; errors measured by tests/gpu_math_test.cpp) ----------

// atan(t) for |t| <= tan(pi/8): t + t z P(z), z = t^2, P of degree 3 fitted to the relative error
// of atan (least squares, reweighted towards minimax, on Chebyshev nodes; the fit lands on the
// classic float coefficients, e.g. Cephes' atanf). Approximation error 2e-8 relative; evaluated in float32
// (numpy, no FMA), 0.87 ulp at most over [0, tan(pi/8)] (the t^17 Taylor series it replaced: 0.65 ulp, 4 more
// multiply-adds; toEuler, three atan2 an item, -9 % CPU time). tests/gpu_math_test.cpp bounds atan2.
float qvk_atan_core(float t) {
    float z = t * t;
    float p = 8.053719252e-2;
    p = p * z - 1.387767792e-1;
    p = p * z + 1.997770965e-1;
    p = p * z - 3.333294988e-1;
    return t + t * z * p;
}

// atan(x) for 0 <= x <= 1.
// Written with selects, not branches: lavapipe runs both arms of a divergent branch, and the
// branchy forms of qvk_atan01 and qvk_atan2 evaluated the series four times per atan2 (toEuler,
// three atan2 an item, took ~30 % less device time with one; the values are bitwise the same).
float qvk_atan01(float x) {
    bool small = x <= 0.41421356;
    float r = qvk_atan_core(small ? x : (x - 1.0) / (x + 1.0));
    return small ? r : QVK_PI_4 + r;
}

// atan2(y, x) in [-pi, pi]; atan2(0, 0) = 0. The signs of zeros do not matter: atan2(-0, x < 0) =
// +pi, as atan2(+0, x < 0) (the CPU reference's toEuler turns -0 into +0 before std::atan2 for the
// same results).
// One series evaluation on min/max (selects, as qvk_atan01): the same values as the branchy form
// atan01(|y|/|x|) for |y| <= |x|, else pi/2 - atan01(|x|/|y|).
float qvk_atan2(float y, float x) {
    float ax = abs(x), ay = abs(y);
    bool steep = ay > ax;
    float r = qvk_atan01((steep ? ax : ay) / (steep ? ay : ax));
    r = steep ? QVK_PI_2 - r : r;
    if (ax == 0.0 && ay == 0.0) r = 0.0;
    if (x < 0.0) r = QVK_PI - r;
    return y < 0.0 ? -r : r;
}

// (sin r, cos r) for |r| <= pi/4: Taylor series, truncation error < 2e-9.
vec2 qvk_sincos_core(float r) {
    float z = r * r;
    float s = ((((1.0 / 362880.0) * z - 1.0 / 5040.0) * z + 1.0 / 120.0) * z - 1.0 / 6.0) * z;
    float c = (((((-1.0 / 3628800.0) * z + 1.0 / 40320.0) * z - 1.0 / 720.0) * z + 1.0 / 24.0) * z - 0.5) * z;
    return vec2(r + r * s, 1.0 + c);
}

// (sin x, cos x): Cody-Waite reduction by pi/2 in three parts (exact for |x| < ~6000).
vec2 qvk_sincos(float x) {
    float k = floor(x * 0.636619772 + 0.5);
    float r = ((x - k * 1.5703125) - k * 4.837512969970703e-4) - k * 7.549790126404332e-8;
    vec2 sc = qvk_sincos_core(r);
    int q = int(k) & 3;
    if (q == 0) return sc;
    if (q == 1) return vec2(sc.y, -sc.x);
    if (q == 2) return -sc;
    return vec2(-sc.y, sc.x);
}

// ---- quaternion algebra -------------------------------------------------------------------------

vec4 qvk_mul(vec4 a, vec4 b) {
    return vec4(a.w * b.xyz + b.w * a.xyz + cross(a.xyz, b.xyz), a.w * b.w - dot(a.xyz, b.xyz));
}

vec4 qvk_conj(vec4 q) { return vec4(-q.xyz, q.w); }

// ---- scaling before squaring ------------------------------------------------------------------------
// |q|^2 of a float32 quaternion overflows for components above ~1.8e19 and underflows below
// ~1e-19. Every function that squares its input first scales it by a power of two (exact) so that
// its largest component lies in [0.5, 1): any finite input from the smallest normal float to
// FLT_MAX then gives the rotation of that input. Zero, NaN and infinity are passed through as they
// are (a zero quaternion still gives NaN, NaN/infinity give NaN: see the bad-input table in
// docs/design/reliability.md). Subnormal components may be flushed to zero by the device.

// 2^k for -126 <= k <= 127.
float qvk_pow2(int k) { return uintBitsToFloat(uint(k + 127) << 23); }

// The exponent e with m in [2^(e-1), 2^e) for positive normal m (biased exponent - 126).
int qvk_exponent(float m) { return int((floatBitsToUint(m) >> 23) & 255u) - 126; }

// x * 2^-e in two steps (each factor a normal float for e in [-126, 128]); f receives the factors.
vec4 qvk_rescale4(vec4 q, out vec2 f) {
    float m = max(max(abs(q.x), abs(q.y)), max(abs(q.z), abs(q.w)));
    f = vec2(1.0);
    if (!(m > 0.0) || isinf(m)) return q;  // zero, NaN, infinity: unchanged
    int e = qvk_exponent(m), h = e / 2;
    f = vec2(qvk_pow2(-h), qvk_pow2(h - e));
    return (q * f.x) * f.y;
}
vec4 qvk_rescale(vec4 q) { vec2 f; return qvk_rescale4(q, f); }
// The same scaling in one multiplication, for functions that do not change when q is scaled
// (toEuler: atan2 of linear forms; toMatrix: q q^T / |q|^2): the largest component lands in
// [0.5, 1), or [0.5, 4) above 2^126, where one factor 2^-e would not be a normal float. Away from
// underflow every power-of-two scaling gives these functions the same values bit for bit, so the
// results equal those of qvk_rescale there (the outputs of 300,000 test quaternions, 10^-8..10^8
// in size, were compared bit for bit). Measured effect: docs/design/elementwise.md.
// The factor is built from the exponent bits E of the largest magnitude alone: 2^(126 - E) for
// E <= 252, 2^-126 above; a zero or subnormal largest component (E = 0) gets 2^126, which leaves
// zero at zero and scales a subnormal as the clamp to -126 did; NaN and infinity inputs (E = 255)
// are scaled by 2^-126 and stay non-finite (their results are NaN anyway). Three integer
// operations, with the same bits for every finite input as the exponent, clamp and select they
// replace.
vec4 qvk_rescale_ratio(vec4 q) {
    uvec4 a = floatBitsToUint(q) & 0x7fffffffu;
    uint m = max(max(a.x, a.y), max(a.z, a.w)) & 0x7f800000u;  // the largest exponent field
    return q * uintBitsToFloat((253u << 23) - min(m, 252u << 23));
}
// qvk_rescale_ratio and the canonical sign (qvk_canonical's rule: the sign of the first non-zero
// of w, x, y, z) in the same one multiplication: the sign goes into the factor. For the functions
// of the rotation alone that take q with w >= 0 (toEuler, toRotvec, toAxisAngle), so that q and -q
// give the same bits. The zero tests are on the magnitude bits (a subnormal counts as non-zero; a
// NaN's result is NaN anyway). Integer operations only: cheaper than qvk_canonical after the
// scaling (figures: docs/design/elementwise.md).
vec4 qvk_rescale_ratio_canonical(vec4 q) {
    uvec4 u = floatBitsToUint(q), a = u & 0x7fffffffu;
    uint m = max(max(a.x, a.y), max(a.z, a.w)) & 0x7f800000u;
    uint k = a.w != 0u ? u.w : (a.x != 0u ? u.x : (a.y != 0u ? u.y : u.z));
    return q * uintBitsToFloat(((253u << 23) - min(m, 252u << 23)) | (k & 0x80000000u));
}
vec3 qvk_rescale3(vec3 v, out vec2 f) {
    float m = max(max(abs(v.x), abs(v.y)), abs(v.z));
    f = vec2(1.0);
    if (!(m > 0.0) || isinf(m)) return v;
    int e = qvk_exponent(m), h = e / 2;
    f = vec2(qvk_pow2(-h), qvk_pow2(h - e));
    return (v * f.x) * f.y;
}
// The same, with fi = (1 / f.x, 1 / f.y), also powers of two: undoing the scaling by multiplying
// with fi gives the very values a division by f gives (both are the exact quotient rounded once),
// without the divisions.
vec3 qvk_rescale3i(vec3 v, out vec2 fi) {
    float m = max(max(abs(v.x), abs(v.y)), abs(v.z));
    fi = vec2(1.0);
    if (!(m > 0.0) || isinf(m)) return v;
    int e = qvk_exponent(m), h = e / 2;
    fi = vec2(qvk_pow2(h), qvk_pow2(e - h));
    return (v * qvk_pow2(-h)) * qvk_pow2(h - e);
}

vec4 qvk_normalize(vec4 q) {
    q = qvk_rescale_ratio(q);
    return q * inversesqrt(dot(q, q));
}

// conj(q) / |q|^2 = conj(r) / |r|^2 * 2^-e with r = q 2^-e.
vec4 qvk_inverse(vec4 q) {
    vec2 f;
    vec4 r = qvk_rescale4(q, f);
    return ((qvk_conj(r) / dot(r, r)) * f.x) * f.y;
}

// p' = R(q/|q|) p for any nonzero finite q: with t = (2 / |q|^2) (u x p), p' = p + w t + u x t
// (for unit q the textbook p + 2w(u x p) + 2u x (u x p); the factor 1/|q|^2 is shared by both
// terms, so q needs no normalising: one division instead of a square root, a division and four
// products; rotate at 2^22 -6 % CPU time, docs/design/elementwise.md). q is scaled by a power of two first
// (qvk_rescale_ratio: |q|^2 cannot overflow), and p like q in qvk_rescale3i (rotation is linear),
// so points up to FLT_MAX rotate without overflow inside (a result above FLT_MAX is inf). A zero q
// gives NaN (2 / 0 times a zero cross product).
vec3 qvk_rotate(vec4 q, vec3 p) {
    q = qvk_rescale_ratio(q);
    vec2 fi;
    vec3 s = qvk_rescale3i(p, fi);
    vec3 t = (2.0 / dot(q, q)) * cross(q.xyz, s);
    return ((s + q.w * t + cross(q.xyz, t)) * fi.x) * fi.y;
}

// Canonical sign: w > 0, or for w == 0 the first non-zero of x, y, z positive (+0 and -0 both
// count as zero). The sign of the first non-zero of w, x, y, z decides: three selects and one
// comparison (a NaN counts as non-zero and flips nothing). Zero components may come out -0 where
// the CPU reference's come out +0 (equal as numbers; qvk_atan2 ignores the sign of a zero).
vec4 qvk_canonical(vec4 q) {
    float k = !(q.w == 0.0) ? q.w : (!(q.x == 0.0) ? q.x : (!(q.y == 0.0) ? q.y : q.z));
    return k < 0.0 ? -q : q;
}

// ---- conversions ----------------------------------------------------------------------------------

// Row-major 3x3 of the rotation q/|q|: m[3r + c].
void qvk_to_matrix(vec4 q, out float m[9]) {
    q = qvk_rescale_ratio(q);  // R is a function of q q^T / |q|^2
    float s = 2.0 / dot(q, q);
    float xx = q.x * q.x * s, yy = q.y * q.y * s, zz = q.z * q.z * s;
    float xy = q.x * q.y * s, xz = q.x * q.z * s, yz = q.y * q.z * s;
    float wx = q.w * q.x * s, wy = q.w * q.y * s, wz = q.w * q.z * s;
    m[0] = 1.0 - (yy + zz); m[1] = xy - wz;         m[2] = xz + wy;
    m[3] = xy + wz;         m[4] = 1.0 - (xx + zz); m[5] = yz - wx;
    m[6] = xz - wy;         m[7] = yz + wx;         m[8] = 1.0 - (xx + yy);
}

// Shepperd's method: branch on the largest of trace and the diagonal, normalise, w >= 0.
vec4 qvk_from_matrix(float m[9]) {
    float tr = m[0] + m[4] + m[8];
    // The case: 0 w (trace largest), 1 x, 2 y, 3 z (the largest diagonal element), as the branches
    // of the textbook form; one square root and one division for the case taken, selects for the rest
    // (lavapipe runs every arm of a branch: the four-arm form cost four of each).
    bool cw = tr >= m[0] && tr >= m[4] && tr >= m[8];
    bool cx = !cw && m[0] >= m[4] && m[0] >= m[8];
    bool cy = !cw && !cx && m[4] >= m[8];
    bool cz = !cw && !cx && !cy;
    float d = cw ? 1.0 + tr
            : cx ? 1.0 + m[0] - m[4] - m[8]
            : cy ? 1.0 - m[0] + m[4] - m[8]
                 : 1.0 - m[0] - m[4] + m[8];
    float big = 0.5 * sqrt(max(d, 0.0));
    float s = 0.25 / big;
    float a = m[7] - m[5], b = m[2] - m[6], c = m[3] - m[1];  // 4 w x, 4 w y, 4 w z
    float e = m[1] + m[3], f = m[2] + m[6], g = m[5] + m[7];  // 4 x y, 4 x z, 4 y z
    vec4 q = vec4(cw ? a : cy ? e : f,
                  cw ? b : cx ? e : g,
                  cw ? c : cx ? f : g,
                  cx ? a : cy ? b : c) * s;
    if (cw) q.w = big;
    if (cx) q.x = big;
    if (cy) q.y = big;
    if (cz) q.z = big;
    return qvk_canonical(qvk_normalize(q));
}

// Rotation vector (angle in [0, pi]) of q/|q|.
vec3 qvk_to_rotvec(vec4 q) {
    q = qvk_rescale_ratio_canonical(q);
    float s = length(q.xyz);
    float scale;
    if (s < 1e-4 * q.w) {
        float r = s / q.w;  // atan(r)/r = 1 - r^2/3 + ...
        scale = 2.0 / q.w * (1.0 - r * r / 3.0);
    } else {
        scale = 2.0 * qvk_atan2(s, q.w) / s;
    }
    return q.xyz * scale;
}

vec4 qvk_from_rotvec(vec3 v) {
    float th = length(v);
    vec2 sc = qvk_sincos(0.5 * th);
    float k = th < 1e-4 ? 0.5 - th * th / 48.0 : sc.x / th;
    return qvk_canonical(vec4(v * k, sc.y));
}

// Modified Rodrigues parameters p = axis * tan(angle / 4) of q/|q| with |p| <= 1 (scipy's as_mrp):
// xyz / (|q| + w) of the canonical sign (w >= 0). No cancellation at any angle: at 180 degrees
// (w -> 0) the denominator tends to |q|, at 0 to 2|q|. A zero quaternion gives NaN (0 / 0).
vec3 qvk_to_mrp(vec4 q) {
    q = qvk_rescale_ratio_canonical(q);  // largest component in [0.5, 4): |q|^2 cannot overflow
    return q.xyz / (length(q) + q.w);
}

// The quaternion (w >= 0) of the MRP p: (2p, 1 - |p|^2) / (1 + |p|^2). Where |p| > 1 (angles
// beyond 180 degrees) the shadow parameters -p / |p|^2 (the same rotation, length 1 / |p|) are used,
// with |p| found from p scaled to a largest component of 1, so that no square overflows; |p|
// beyond FLT_MAX gives a shadow of 0, the identity (the rotation by 360 degrees less 4 / |p| rad).
vec4 qvk_from_mrp(vec3 p) {
    float m = max(max(abs(p.x), abs(p.y)), abs(p.z));
    if (m > 1.0) {
        vec3 u = p / m;     // largest component 1
        float l = length(u);  // in [1, sqrt 3]
        float n = m * l;      // |p|
        if (n > 1.0) p = -(u / l) / n;
    }
    float s = dot(p, p);  // <= 3
    return qvk_canonical(vec4(2.0 * p, 1.0 - s) / (1.0 + s));
}

vec4 qvk_to_axis_angle(vec4 q) {
    q = qvk_rescale_ratio_canonical(q);
    float s = length(q.xyz);
    if (s == 0.0) return vec4(1.0, 0.0, 0.0, 0.0);
    return vec4(q.xyz / s, 2.0 * qvk_atan2(s, q.w));
}

vec4 qvk_from_axis_angle(vec4 a) {
    vec2 f;
    a.xyz = qvk_rescale3(a.xyz, f);  // axes of any finite length (1e-30 .. 3e38)
    float n = length(a.xyz);
    if (n == 0.0) return vec4(0.0, 0.0, 0.0, 1.0);
    vec2 sc = qvk_sincos(0.5 * a.w);
    return qvk_canonical(vec4(a.xyz * (sc.x / n), sc.y));
}

// Elementary rotation about axis i (0 = x, 1 = y, 2 = z).
vec4 qvk_axis_quat(int i, float angle) {
    vec2 sc = qvk_sincos(0.5 * angle);
    vec4 q = vec4(0.0, 0.0, 0.0, sc.y);
    q[i] = sc.x;
    return q;
}

// Euler angles, scipy's conventions: extrinsic "xyz" (a, b, c) is R = Rz(c) Ry(b) Rx(a); intrinsic
// "XYZ" is R = Rx(a) Ry(b) Rz(c).
vec4 qvk_from_euler(vec3 ang, ivec3 ax, bool intrinsic) {
    vec4 qa = qvk_axis_quat(ax.x, ang.x), qb = qvk_axis_quat(ax.y, ang.y), qc = qvk_axis_quat(ax.z, ang.z);
    vec4 q = intrinsic ? qvk_mul(qvk_mul(qa, qb), qc) : qvk_mul(qc, qvk_mul(qb, qa));
    return qvk_canonical(q);
}

float qvk_wrap_pi(float a) {
    if (a < -QVK_PI) return a + 2.0 * QVK_PI;
    if (a > QVK_PI) return a - 2.0 * QVK_PI;
    return a;
}

// Bernardes & Viollet 2022 (as scipy): returns the angles; gimbal = 1 at gimbal lock, where the
// third angle is set to 0. eps: threshold on the middle angle (radians).
vec3 qvk_to_euler(vec4 q, ivec3 ax, bool intrinsic, float eps, out uint gimbal) {
    q = qvk_rescale_ratio_canonical(q);  // q and -q give the same angles, bit for bit
    bool extrinsic = !intrinsic;
    int i = ax.x, j = ax.y, k = ax.z;
    if (intrinsic) { i = ax.z; k = ax.x; }
    bool proper = i == k;
    if (proper) k = 3 - i - j;
    float sgn = float((i - j) * (j - k) * (k - i) / 2);
    precise float a, b, c, d;  // precise: no factoring (q f) - (p f) -> (q - p) f, which overflows near FLT_MAX
    if (proper) {
        a = q.w; b = q[i]; c = q[j]; d = q[k] * sgn;
    } else {
        a = q.w - q[j]; b = q[i] + q[k] * sgn; c = q[j] + q.w; d = q[k] * sgn - q[i];
    }
    vec3 r;
    r.y = 2.0 * qvk_atan2(sqrt(c * c + d * d), sqrt(a * a + b * b));
    int lock = abs(r.y) <= eps ? 1 : (abs(r.y - QVK_PI) <= eps ? 2 : 0);
    float halfSum = qvk_atan2(b, a), halfDiff = qvk_atan2(d, c);
    if (lock == 0) {
        r.x = halfSum - halfDiff;
        r.z = halfSum + halfDiff;
    } else {
        // The third angle (after the intrinsic reversal below) is 0.
        float other = lock == 1 ? 2.0 * halfSum : 2.0 * halfDiff * (extrinsic ? -1.0 : 1.0);
        if (extrinsic) { r.z = 0.0; r.x = other; }
        else { r.x = 0.0; r.z = other; }
    }
    if (!proper) {
        r.z *= sgn;
        r.y -= QVK_PI_2;
    }
    if (intrinsic) r = r.zyx;
    gimbal = lock == 0 ? 0u : 1u;
    // r.y = 2 atan2(>= 0, >= 0) lies in [0, pi] (float(pi) at most), minus pi/2 for Tait-Bryan: it
    // needs no wrapping.
    return vec3(qvk_wrap_pi(r.x), r.y, qvk_wrap_pi(r.z));
}

#endif
