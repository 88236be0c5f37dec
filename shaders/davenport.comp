#version 450
#extension GL_GOOGLE_include_directive : require
// Davenport angles (quatvk/davenport.hpp; host side host/src/ops/davenport.cpp), one item per
// invocation, storage buffers (ops::runElementwise). Bindings, in order:
//   0: q (vec4, x y z w; one element for all items where bcast bit 0 is set),
//   1: the frame, computed once in double by the host (cpu::detail::DavenportFrame):
//      f[0..3] = the rows of m rounded to float, f[4..7] = what the rounding left (m - float(m)),
//      f[8] = (lambda rounded, lambda - float(lambda), flip: 1 or 0, extrinsic: 1 or 0),
//   2: angles (3 floats an item), 3: gimbal flags (uint an item, 1 at gimbal lock).
// pc.p0: the gimbal-lock threshold (float bits, kGimbalEps).
//
// (a, b, c, d) = m q are the components that Bernardes & Viollet's extraction takes. Near gimbal
// lock the outer angles are atan2 of small c, d (or a, b): a plain float dot product of q with the
// rounded frame would carry errors of 1e-7 |q| there, 1e-5 rad and more in the angles. The products
// are therefore evaluated as in twice the float precision (Ogita, Rump & Oishi's Dot2: Dekker's
// exact product and Knuth's exact sum, on the frame's two float parts), which leaves a, b, c, d
// correctly rounded but for a few ulp, as the Euler kernel's single sums are.
#include "common.glsl"
#include "quat.glsl"

layout(std430, binding = 0) readonly buffer Q { vec4 q[]; };
layout(std430, binding = 1) readonly buffer F { vec4 f[9]; };
layout(std430, binding = 2) writeonly buffer A { float angles[]; };
layout(std430, binding = 3) writeonly buffer G { uint gimbal[]; };

// Error-free transformations: exact under the correctly rounded float addition and multiplication
// that Vulkan requires; `precise` keeps the compiler from reassociating or contracting them.
void two_sum(float a, float b, out float s, out float e) {
    precise float x = a + b;
    precise float z = x - a;
    precise float y = (a - (x - z)) + (b - z);
    s = x;
    e = y;
}

void split(float a, out float hi, out float lo) {
    precise float c = 4097.0 * a;  // Veltkamp: 2^12 + 1 (|a| <= 4 here: no overflow)
    precise float h = c - (c - a);
    precise float l = a - h;
    hi = h;
    lo = l;
}

void two_prod(float a, float b, out float p, out float e) {
    float ah, al, bh, bl;
    split(a, ah, al);
    split(b, bh, bl);
    precise float x = a * b;
    precise float y = ((ah * bh - x) + ah * bl + al * bh) + al * bl;
    p = x;
    e = y;
}

// (hi + lo) . v, as if in twice the float precision, rounded once
float dot2(vec4 hi, vec4 lo, vec4 v) {
    float p, s, h, r, t;
    two_prod(hi.x, v.x, p, s);
    for (int k = 1; k < 4; ++k) {
        two_prod(hi[k], v[k], h, r);
        two_sum(p, h, p, t);
        precise float acc = s + (t + r);
        s = acc;
    }
    precise float low = lo.x * v.x + lo.y * v.y + lo.z * v.z + lo.w * v.w;
    precise float res = p + (s + low);
    return res;
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.n) return;
    vec4 qi = (pc.bcast & 1u) != 0u ? q[0] : q[i];
    qi = qvk_rescale_ratio_canonical(qi);  // q and -q give the same angles; any scale (exact)
    bool flip = f[8].z != 0.0, extrinsic = f[8].w != 0.0;
    float eps = uintBitsToFloat(pc.p0);
    precise float a = dot2(f[0], f[4], qi), b = dot2(f[1], f[5], qi), c = dot2(f[2], f[6], qi),
                  d = dot2(f[3], f[7], qi);
    vec3 r;
    r.y = 2.0 * qvk_atan2(sqrt(c * c + d * d), sqrt(a * a + b * b));
    int lock = abs(r.y) <= eps ? 1 : (abs(r.y - QVK_PI) <= eps ? 2 : 0);
    float halfSum = qvk_atan2(b, a), halfDiff = qvk_atan2(d, c);
    if (lock == 0) {
        float first = halfSum - halfDiff, third = halfSum + halfDiff;
        r.x = extrinsic ? first : third;
        r.z = extrinsic ? third : first;
    } else {
        r.z = 0.0;
        r.x = lock == 1 ? 2.0 * halfSum : 2.0 * halfDiff * (extrinsic ? -1.0 : 1.0);
    }
    r.y = (r.y - f[8].x) - f[8].y;  // minus lambda (two float parts)
    r = vec3(qvk_wrap_pi(r.x), qvk_wrap_pi(r.y), qvk_wrap_pi(r.z));
    if (flip) r.y = -r.y;
    angles[3u * i] = r.x;
    angles[3u * i + 1u] = r.y;
    angles[3u * i + 2u] = r.z;
    gimbal[i] = lock == 0 ? 0u : 1u;
}
