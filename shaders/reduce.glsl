// The skeleton shared by the reduction shaders (align.comp, mean.comp; host side:
// host/src/ops/reduce.cpp): spec constants, push constants, the bindings of the reduction
// runner's layout after the streams, the two-level INNER loop and the vec4 partial store.
//
// The including shader defines REDUCE_STREAMS (the number of input streams) first and declares
// its streams itself: binding s (s < REDUCE_STREAMS) is stream s as an RGBA32F texel view,
// binding REDUCE_STREAMS + s the same bytes as a storage buffer. Then come the group offsets,
// the per-group parameters and the partials.
#ifndef QUATVK_REDUCE_GLSL
#define QUATVK_REDUCE_GLSL

#ifndef REDUCE_STREAMS
#error "define REDUCE_STREAMS before including reduce.glsl"
#endif

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const int GROUPS = 0;    // 0: one problem in blocks; 1: CSR groups
layout(constant_id = 2) const int WEIGHTED = 0;  // 1: the weight stream is read
layout(constant_id = 3) const int BLOCKS = 256;  // one problem: 4-item blocks per invocation
layout(constant_id = 4) const int INNER = 16;    // blocks per local sum of the two-level sum

layout(std430, binding = 2 * REDUCE_STREAMS) readonly buffer Offsets { uint offs[]; };
layout(std430, binding = 2 * REDUCE_STREAMS + 1) readonly buffer Params { vec4 prm[]; };
layout(std430, binding = 2 * REDUCE_STREAMS + 2) writeonly buffer Partials { vec4 partial4[]; };

layout(push_constant) uniform Push {
    uint n;       // items in this chunk
    uint groups;  // GROUPS: groups in this chunk
    uint base;    // GROUPS: offs[] is absolute; base = the item index of the chunk's first item
    uint pad;
    vec4 shiftA;  // align, one problem: shift of the source points (xyz)
    vec4 shiftB;  // align, one problem: shift of the target points
} pc;

// The two-level sum over the 4-item blocks [J0, J1): INNER blocks at a time into a local set,
// then the local set into the running total, so float32 rounding grows with
// sqrt(INNER) + sqrt(blocks / INNER) instead of sqrt(blocks). START declares and clears the
// local set, BLOCK adds block k (the loop variable) to it and FOLD merges it into the total;
// j is the first block of the local set.
#define REDUCE_INNER_LOOP(J0, J1, START, BLOCK, FOLD)      \
    for (uint j = (J0); j < (J1); j += uint(INNER)) {        \
        uint je = min(j + uint(INNER), (J1));                 \
        START;                                                \
        for (uint k = j; k < je; ++k) {                       \
            BLOCK;                                            \
        }                                                     \
        FOLD;                                                 \
    }

// Stores vec4 i of the partial of slot `slot`, partials of `size` vec4 each.
void storePartial(uint slot, uint size, uint i, vec4 v) { partial4[size * slot + i] = v; }

#endif
