#version 450
#extension GL_GOOGLE_include_directive : require
// Pairwise SLERP / NLERP, plain variant: storage buffers only (devices without shaderInt64).
#define QVK_FAST 0
#include "slerp.glsl"
#include "slerp_pairs.glsl"
