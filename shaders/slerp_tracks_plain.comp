#version 450
#extension GL_GOOGLE_include_directive : require
// Keyframe tracks (slerp, nlerp, step, cubicspline), plain variant: storage buffers only (devices without shaderInt64).
#define QVK_FAST 0
#include "slerp.glsl"
#include "slerp_tracks_body.glsl"
