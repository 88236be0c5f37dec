// io.glsl: the data path of the kernels, written once. Compiled twice (cmake/Shaders.cmake,
// -DQVK_FAST=1 / 0):
//   QVK_FAST 1, the fast path: inputs read through RGBA32F storage texel buffers (imageLoad, one
//     16-byte texel per load), results written as u64vec2 (two 64-bit stores per 16 bytes; needs
//     shaderInt64). lavapipe lowers plain storage-buffer accesses to per-lane loops; texel loads
//     and 64-bit stores are vectorised.
//   QVK_FAST 0, the plain path: storage buffers only, vec4 elements (devices without shaderInt64).
// Both move the same bytes to and from the same places, so results are bitwise the same.
// Include it right after #version and the include extension (it may enable an extension).
//   QVK_IN4(binding, name)   declares `vec4 name(uint j)`: texel j of an input binding
//   QVK_OUT4(binding, name)  declares `void name(uint j, vec4 v)`: writes texel j of an output
//                            (fast: u64vec2, plain: vec4; the SLERP kernels)
//                            Every kernel stores through QVK_OUT4: on lavapipe (Mesa 22.3, LLVM 15)
//                            each storage-buffer store is a loop over the SIMD lanes per component,
//                            so two 64-bit components cost less than four 32-bit ones (toMatrix
//                            at 2^22: 25 vs 31 ms of CPU time a call; docs/elementwise.md)
// Host side: the fast kernels bind inputs as texel views (vk::Batch::texelView), the plain ones as
// storage buffers; outputs are storage buffers in both (host/src/ops/elementwise.cpp, slerp.cpp).
#ifndef QUATVK_IO_GLSL
#define QUATVK_IO_GLSL

#ifndef QVK_FAST
#error "QVK_FAST must be defined (1: texel loads and 64-bit stores, 0: plain storage buffers)"
#endif

#if QVK_FAST
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require

u64vec2 qvk_pack64(vec4 v) { return u64vec2(packUint2x32(floatBitsToUint(v.xy)), packUint2x32(floatBitsToUint(v.zw))); }

#define QVK_IN4(b, name) \
    layout(binding = b, rgba32f) uniform readonly imageBuffer name##_tex; \
    vec4 name(uint j) { return imageLoad(name##_tex, int(j)); }
#define QVK_OUT4(b, name) \
    layout(std430, binding = b) writeonly buffer name##_buf { u64vec2 name##_data[]; }; \
    void name(uint j, vec4 v) { name##_data[j] = qvk_pack64(v); }
#else
#define QVK_IN4(b, name) \
    layout(std430, binding = b) readonly buffer name##_buf { vec4 name##_data[]; }; \
    vec4 name(uint j) { return name##_data[j]; }
#define QVK_OUT4(b, name) \
    layout(std430, binding = b) writeonly buffer name##_buf { vec4 name##_data[]; }; \
    void name(uint j, vec4 v) { name##_data[j] = v; }
#endif

// Four 12-byte records (Vec3) in three texels, and back.
void qvk_unpack3(vec4 a, vec4 b, vec4 c, out vec3 v0, out vec3 v1, out vec3 v2, out vec3 v3) {
    v0 = a.xyz;
    v1 = vec3(a.w, b.xy);
    v2 = vec3(b.zw, c.x);
    v3 = c.yzw;
}
void qvk_pack3(vec3 v0, vec3 v1, vec3 v2, vec3 v3, out vec4 a, out vec4 b, out vec4 c) {
    a = vec4(v0, v1.x);
    b = vec4(v1.yz, v2.xy);
    c = vec4(v2.z, v3);
}

#endif
