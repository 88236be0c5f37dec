// Element-wise operation ids: the one home of the numbering, included by shaders/convert.comp
// (the OP specialization constant) and by the C++ side. Plain #defines, so that the same file is
// valid GLSL and C++. Each id has its row in host/src/catalog/elementwise.def, in the same order
// (checked at build time); CMakeLists.txt reads the kernel list from these lines.
#ifndef QUATVK_OPS_H
#define QUATVK_OPS_H

#define QVK_OP_NORMALIZE 0
#define QVK_OP_CONJUGATE 1
#define QVK_OP_INVERSE 2
#define QVK_OP_MULTIPLY 3
#define QVK_OP_ROTATE 4
#define QVK_OP_TO_MATRIX 5
#define QVK_OP_FROM_MATRIX 6
#define QVK_OP_TO_ROTVEC 7
#define QVK_OP_FROM_ROTVEC 8
#define QVK_OP_TO_AXIS_ANGLE 9
#define QVK_OP_FROM_AXIS_ANGLE 10
#define QVK_OP_TO_EULER 11
#define QVK_OP_FROM_EULER 12
#define QVK_OP_FROM_MRP 13
#define QVK_OP_TO_MRP 14
#define QVK_OP_POSE_APPLY 15
#define QVK_OP_POSE_APPLY_INVERSE 16
#define QVK_OP_POSE_COMPOSE 17
#define QVK_OP_POSE_INVERSE 18
#define QVK_OP_POSE_TO_MATRIX4 19
#define QVK_OP_POSE_FROM_MATRIX4 20
#define QVK_OP_POSE_TO_EXP_COORDS 21
#define QVK_OP_POSE_FROM_EXP_COORDS 22
#define QVK_OP_POSE_TO_DUAL_QUAT 23
#define QVK_OP_POSE_FROM_DUAL_QUAT 24
#define QVK_OP_COUNT 25

#endif
