#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
// Keyframe tracks (slerp, nlerp, step, cubicspline), fast path: texel-buffer loads, u64vec2 stores.
#define QVK_FAST 1
#include "slerp.glsl"
#include "slerp_tracks_body.glsl"
