#version 450
#extension GL_GOOGLE_include_directive : require
// Test probe for the scalar functions of quat.glsl: for each input pair (a, b) writes
// own atan2(a, b), built-in atan(a, b), own sin(a), own cos(a), built-in sin(a), built-in cos(a).
// Used by tests/gpu_math_test.cpp to measure both on the device; compiled into the test program
// only (tests/CMakeLists.txt), run as vk::ShaderId::test.
#include "common.glsl"
#include "quat.glsl"

layout(std430, binding = 0) readonly buffer In { float ab[]; };
layout(std430, binding = 1) writeonly buffer Out { float r[]; };

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.n) return;
    float a = ab[2u * i], b = ab[2u * i + 1u];
    vec2 sc = qvk_sincos(a);
    r[6u * i] = qvk_atan2(a, b);
    r[6u * i + 1u] = atan(a, b);
    r[6u * i + 2u] = sc.x;
    r[6u * i + 3u] = sc.y;
    r[6u * i + 4u] = sin(a);
    r[6u * i + 5u] = cos(a);
}
