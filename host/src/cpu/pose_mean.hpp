// The translation half of the rigid mean (quatvk/pose_motion.hpp), shared by the CPU reference and
// the GPU path (whose rotation mean is the device's). Internal.
#pragma once

#include <cstddef>

#include "cpu/detail.hpp"
#include "quatvk/pose_motion.hpp"

namespace quatvk::cpu::detail {

/// The rotation mean m of the n poses p (weights w, nullptr: all 1) completed with the weighted mean
/// translation sum w t / sum w in double. A mean flagged kAlignFewPoints, kAlignBadWeight or
/// kAlignNonFinite keeps the identity pose; a non-finite translation mean flags kAlignNonFinite.
template <class T>
inline PoseMeanResult finishPoseMean(const MeanResult& m, const PoseT<T>* p, const T* w, std::size_t n) {
    PoseMeanResult r;
    r.rotation = m;
    if (m.flags & (kAlignFewPoints | kAlignBadWeight | kAlignNonFinite)) return r;
    double sw = 0, sx = 0, sy = 0, sz = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const double wi = w ? double(w[i]) : 1.0;
        sw += wi;
        sx += wi * double(p[i].t.x), sy += wi * double(p[i].t.y), sz += wi * double(p[i].t.z);
    }
    const Vec3d t{sx / sw, sy / sw, sz / sw};
    if (!finite(t)) {  // translations that overflow in the sum, or infinite ones
        r.rotation.flags |= kAlignNonFinite;
        return r;
    }
    r.pose = {m.q, t};
    return r;
}

}  // namespace quatvk::cpu::detail
