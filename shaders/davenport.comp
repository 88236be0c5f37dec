#version 450
#extension GL_GOOGLE_include_directive : require
// Davenport angles (quatvk/davenport.hpp; host side host/src/ops/davenport.cpp), one item per
// invocation, storage buffers (ops::runElementwise). Bindings, in order:
//   0: q (vec4, x y z w; one element for all items where bcast bit 0 is set),
//   1: the frame, computed once in double by the host (cpu::detail::DavenportFrame):
//      f[0] = q_lambda, f[1] = (n1, lambda), f[2] = (n2, flip: 1 or 0), f[3] = (n1 x n2, extrinsic: 1 or 0),
//   2: angles (3 floats an item), 3: gimbal flags (uint an item, 1 at gimbal lock).
// pc.p0: the gimbal-lock threshold (float bits, kGimbalEps).
#include "common.glsl"
#include "quat.glsl"

layout(std430, binding = 0) readonly buffer Q { vec4 q[]; };
layout(std430, binding = 1) readonly buffer F { vec4 f[4]; };
layout(std430, binding = 2) writeonly buffer A { float angles[]; };
layout(std430, binding = 3) writeonly buffer G { uint gimbal[]; };

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.n) return;
    vec4 qi = (pc.bcast & 1u) != 0u ? q[0] : q[i];
    qi = qvk_rescale_ratio_canonical(qi);  // q and -q give the same angles; any scale
    vec4 t = qvk_mul(f[0], qi);
    vec3 n1 = f[1].xyz, n2 = f[2].xyz, nc = f[3].xyz;
    float lambda = f[1].w;
    bool flip = f[2].w != 0.0, extrinsic = f[3].w != 0.0;
    float eps = uintBitsToFloat(pc.p0);
    precise float a = t.w, b = dot(t.xyz, n1), c = dot(t.xyz, n2), d = dot(t.xyz, nc);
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
    r.y -= lambda;
    r = vec3(qvk_wrap_pi(r.x), qvk_wrap_pi(r.y), qvk_wrap_pi(r.z));
    if (flip) r.y = -r.y;
    angles[3u * i] = r.x;
    angles[3u * i + 1u] = r.y;
    angles[3u * i + 2u] = r.z;
    gimbal[i] = lock == 0 ? 0u : 1u;
}
