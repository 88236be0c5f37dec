// Push block of the element-wise kernels (host side: ops::ElementPush; ops::runConvert for
// convert.comp, ops::runElementwise for test kernels such as mathprobe.comp).
#ifndef QUATVK_COMMON_GLSL
#define QUATVK_COMMON_GLSL

layout(local_size_x_id = 0) in;

layout(push_constant) uniform Push {
    uint n;      // items in this chunk
    uint bcast;  // bit b: binding b holds one element used by every item
    uint p0, p1, p2, p3;
} pc;

#endif
