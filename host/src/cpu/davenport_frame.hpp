// The per-call part of the Davenport-angle extraction (Shuster & Markley, as scipy 1.16): the axes
// normalised and checked, the angle lambda between the first and third axes and the quaternion
// that rotates the sequence onto a symmetric one. Computed once in double by the host, shared by
// the CPU reference (cpu/davenport.cpp) and the GPU path (ops/davenport.cpp, which hands it to the
// shader); the per-rotation work is done separately by each. Internal.
#pragma once

#include "quatvk/davenport.hpp"

namespace quatvk::cpu::detail {

struct DavenportFrame {
    Vec3d n1, n2, ncross;  ///< unit axes (n1 and n3 swapped for intrinsic), n1 x n2 (signs as `flip` says)
    double lambda = 0;     ///< angle from n1 to n3 about n2, in [0, pi]
    Quatd qLambda;         ///< rotation by lambda about n2
    bool flip = false;     ///< the sequence was odd: n2 negated, the second angle is negated at the end
    bool extrinsic = true;
    /// (a, b, c, d) = m (x, y, z, w): t = qLambda q, a = t.w, b = t.v . n1, c = t.v . n2, d = t.v . ncross
    /// (linear in q; the GPU path evaluates it in compensated float arithmetic).
    double m[4][4] = {};
};

/// Checks the axes (checkDavenportAxes) and builds the frame.
DavenportFrame davenportFrame(const char* op, const DavenportAxes& axes);

}  // namespace quatvk::cpu::detail
