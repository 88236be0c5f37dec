// Conventions of the element-wise kernels (host side: vk::ElementPush, vk::runElementwise).
#ifndef QUATVK_COMMON_GLSL
#define QUATVK_COMMON_GLSL

layout(local_size_x_id = 0) in;

layout(push_constant) uniform Push {
    uint n;      // items in this chunk
    uint bcast;  // bit b: binding b holds one element used by every item
    uint p0, p1, p2, p3;
} pc;

// Element index of item i in binding b (0 for a broadcast binding).
uint qvk_elem(uint b, uint i) { return (pc.bcast & (1u << b)) != 0u ? 0u : i; }

#endif
