// io.glsl: the data path of the kernels, written once. Compiled twice (cmake/Shaders.cmake,
// -DQVK_FAST=1 / 0):
//   QVK_FAST 1, the fast path: inputs read through RGBA32F storage texel buffers (imageLoad, one
//     16-byte texel per load), results written as 64-bit components (needs shaderInt64; the
//     element-wise groups below also scalar block layout). lavapipe lowers plain storage-buffer
//     accesses to per-lane loops; texel loads and 64-bit stores are vectorised.
//   QVK_FAST 0, the plain path: storage buffers only, vec4 elements (devices without shaderInt64).
// Both move the same bytes to and from the same places, so results are bitwise the same.
// Include it right after #version and the include extension (it may enable an extension).
//   QVK_IN4(binding, name)   declares `vec4 name(uint j)`: texel j of an input binding
//   QVK_OUT4(binding, name)  declares `void name(uint j, vec4 v)`: writes texel j of an output
//                            (fast: u64vec2, plain: vec4; the SLERP kernels)
//   QVK_OUT_QUAT4, QVK_OUT_VEC3X4, QVK_OUT_MAT3X4(binding, name): `void name(uint g, texels...)`
//                            writes the 4, 3 or 9 texels of group g (4 records; convert.comp)
//                            as u64vec4 (and one u64vec2 where the count is odd); plain: vec4.
// Why the widest stores: on lavapipe (Mesa 22.3, LLVM 15) each storage-buffer store is a loop over
// the SIMD lanes, with a bounds test per component and a fixed cost per lane; so two 64-bit
// components cost less than four 32-bit ones, and four less than two twice (measured:
// docs/design/elementwise.md).
// Host side: the fast kernels bind inputs as texel views (vk::Batch::texelView), the plain ones as
// storage buffers; outputs are storage buffers in both (host/src/ops/elementwise.cpp, slerp_pairs.cpp, tracks.cpp).
#ifndef QUATVK_IO_GLSL
#define QUATVK_IO_GLSL

#ifndef QVK_FAST
#error "QVK_FAST must be defined (1: texel loads and 64-bit stores, 0: plain storage buffers)"
#endif

#if QVK_FAST
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#extension GL_EXT_scalar_block_layout : require  // the element-wise groups (u64vec4 at 16-byte offsets)

u64vec2 qvk_pack64(vec4 v) { return u64vec2(packUint2x32(floatBitsToUint(v.xy)), packUint2x32(floatBitsToUint(v.zw))); }

#define QVK_IN4(b, name) \
    layout(binding = b, rgba32f) uniform readonly imageBuffer name##_tex; \
    vec4 name(uint j) { return imageLoad(name##_tex, int(j)); }
#define QVK_OUT4(b, name) \
    layout(std430, binding = b) writeonly buffer name##_buf { u64vec2 name##_data[]; }; \
    void name(uint j, vec4 v) { name##_data[j] = qvk_pack64(v); }
// Groups of 4 records, written with the widest stores (scalar block layout: u64vec4 at any
// 16-byte offset). g: the group; the texels in the order the plain variant writes them.
struct qvk_v4x3 { u64vec4 a; u64vec2 b; };              // 4 Vec3: 3 texels, 48 bytes
struct qvk_m4x9 { u64vec4 a, b, c, d; u64vec2 e; };     // 4 Mat3: 9 texels, 144 bytes
#define QVK_OUT_QUAT4(bnd, name) \
    layout(scalar, binding = bnd) writeonly buffer name##_buf { u64vec4 name##_data[]; }; \
    void name(uint g, vec4 q0, vec4 q1, vec4 q2, vec4 q3) { \
        name##_data[2u * g] = u64vec4(qvk_pack64(q0), qvk_pack64(q1)); \
        name##_data[2u * g + 1u] = u64vec4(qvk_pack64(q2), qvk_pack64(q3)); }
#define QVK_OUT_VEC3X4(bnd, name) \
    layout(scalar, binding = bnd) writeonly buffer name##_buf { qvk_v4x3 name##_data[]; }; \
    void name(uint g, vec4 t0, vec4 t1, vec4 t2) { \
        name##_data[g].a = u64vec4(qvk_pack64(t0), qvk_pack64(t1)); \
        name##_data[g].b = qvk_pack64(t2); }
#define QVK_OUT_MAT3X4(bnd, name) \
    layout(scalar, binding = bnd) writeonly buffer name##_buf { qvk_m4x9 name##_data[]; }; \
    void name(uint g, vec4 t[9]) { \
        name##_data[g].a = u64vec4(qvk_pack64(t[0]), qvk_pack64(t[1])); \
        name##_data[g].b = u64vec4(qvk_pack64(t[2]), qvk_pack64(t[3])); \
        name##_data[g].c = u64vec4(qvk_pack64(t[4]), qvk_pack64(t[5])); \
        name##_data[g].d = u64vec4(qvk_pack64(t[6]), qvk_pack64(t[7])); \
        name##_data[g].e = qvk_pack64(t[8]); }
#else
#define QVK_IN4(b, name) \
    layout(std430, binding = b) readonly buffer name##_buf { vec4 name##_data[]; }; \
    vec4 name(uint j) { return name##_data[j]; }
#define QVK_OUT4(b, name) \
    layout(std430, binding = b) writeonly buffer name##_buf { vec4 name##_data[]; }; \
    void name(uint j, vec4 v) { name##_data[j] = v; }
#define QVK_OUT_QUAT4(bnd, name) \
    layout(std430, binding = bnd) writeonly buffer name##_buf { vec4 name##_data[]; }; \
    void name(uint g, vec4 q0, vec4 q1, vec4 q2, vec4 q3) { \
        name##_data[4u * g] = q0; name##_data[4u * g + 1u] = q1; \
        name##_data[4u * g + 2u] = q2; name##_data[4u * g + 3u] = q3; }
#define QVK_OUT_VEC3X4(bnd, name) \
    layout(std430, binding = bnd) writeonly buffer name##_buf { vec4 name##_data[]; }; \
    void name(uint g, vec4 t0, vec4 t1, vec4 t2) { \
        name##_data[3u * g] = t0; name##_data[3u * g + 1u] = t1; name##_data[3u * g + 2u] = t2; }
#define QVK_OUT_MAT3X4(bnd, name) \
    layout(std430, binding = bnd) writeonly buffer name##_buf { vec4 name##_data[]; }; \
    void name(uint g, vec4 t[9]) { for (uint j = 0u; j < 9u; ++j) name##_data[9u * g + j] = t[j]; }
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
