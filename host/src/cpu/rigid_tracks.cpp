// CPU reference of rigid-motion tracks (quatvk/rigid_tracks.hpp): the translation channel in double
// (linear, step, glTF cubicspline; the clock rules of cpu::sampleTracks), and both channels into
// poses. (The rotation channel is cpu::sampleTracks.)
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "common/checks.hpp"
#include "common/vector_tracks.hpp"
#include "cpu/detail.hpp"
#include "quatvk/rigid_tracks.hpp"

namespace quatvk {

const char* name(TranslationInterp i) {
    switch (i) {
        case TranslationInterp::linear: return "linear";
        case TranslationInterp::step: return "step";
        case TranslationInterp::cubicspline: return "cubicspline";
    }
    return "?";
}

}  // namespace quatvk

namespace quatvk::detail {

template <class T>
void sampleVectorTracks(const char* op, const KeyframeTracksT<T>& tracks, std::span<const std::uint32_t> queryOffsets,
                        std::span<const double> queryTimes, std::span<Vec3T<T>> out, Interp interp, Extrapolate ex) {
    checkTracks(op, tracks, queryOffsets, queryTimes.size(), out.size(), interp);
    const auto v3 = [](const QuatT<T>& q) { return Vec3d{double(q.x), double(q.y), double(q.z)}; };
    const std::size_t nt = tracks.tracks();
    for (std::size_t j = 0; j < nt; ++j) {
        const std::size_t k0 = tracks.keyOffsets[j], k1 = tracks.keyOffsets[j + 1];
        const double ta = tracks.times[k0], tb = tracks.times[k1 - 1];
        for (std::size_t g = queryOffsets[j]; g < queryOffsets[j + 1]; ++g) {
            double t = queryTimes[g];
            if (std::isnan(t)) throw trackRangeError(op, tracks, j, g, t);
            if (k1 - k0 == 1) {
                out[g] = cpu::detail::storeVec<T>(v3(tracks.keys[k0]));
                continue;
            }
            const bool outside = !(t >= ta && t <= tb);
            if (outside && ex == Extrapolate::error) throw trackRangeError(op, tracks, j, g, t);
            if (outside && ex == Extrapolate::extend && interp != Interp::step) {
                const double u = extendFraction(tracks.times, k0, k1, t);
                if (beyondExtend(u)) throw trackRangeError(op, tracks, j, g, t, u);
            }
            if (ex == Extrapolate::clamp || (outside && interp == Interp::step)) t = std::clamp(t, ta, tb);
            auto first = tracks.times.begin() + std::ptrdiff_t(k0),
                 last = tracks.times.begin() + std::ptrdiff_t(k1 - 1);
            std::size_t i = std::size_t(std::upper_bound(first, last, t) - tracks.times.begin());
            i = i > k0 ? i - 1 : k0;
            const double t0 = tracks.times[i], t1 = tracks.times[i + 1];
            const double u = (t - t0) / (t1 - t0);
            const Vec3d a = v3(tracks.keys[i]), b = v3(tracks.keys[i + 1]);
            Vec3d p;
            if (interp == Interp::step) {
                p = u >= 1 ? b : a;
            } else if (interp == Interp::cubicspline && u >= 0 && u <= 1) {
                const Vec3d bo = v3(tracks.outTangents[i]), ai = v3(tracks.inTangents[i + 1]);
                const double d = t1 - t0, u2 = u * u, u3 = u2 * u;
                const double h00 = 2 * u3 - 3 * u2 + 1, h10 = d * (u3 - 2 * u2 + u), h01 = -2 * u3 + 3 * u2,
                             h11 = d * (u3 - u2);
                auto c = [&](double x0, double y0, double x1, double y1) {
                    return h00 * x0 + h10 * y0 + h01 * x1 + h11 * y1;
                };
                p = {c(a.x, bo.x, b.x, ai.x), c(a.y, bo.y, b.y, ai.y), c(a.z, bo.z, b.z, ai.z)};
            } else {  // linear, and extend of linear and cubicspline: the interval's line
                p = {(1 - u) * a.x + u * b.x, (1 - u) * a.y + u * b.y, (1 - u) * a.z + u * b.z};
            }
            out[g] = cpu::detail::storeVec<T>(p);
        }
    }
}

template <class T> void checkRigidTracks(const char* op, const RigidTracksT<T>& tracks) {
    if (tracks.rotation.keyOffsets.size() != tracks.translation.keyOffsets.size())
        failArgument(op, "the rotation channel has " + std::to_string(tracks.rotation.keyOffsets.size()) +
                             " key offsets and the translation channel " +
                             std::to_string(tracks.translation.keyOffsets.size()) +
                             "; both need tracks + 1 (the same tracks)");
}

#define QUATVK_INSTANTIATE(T)                                                                                   \
    template void sampleVectorTracks<T>(const char*, const KeyframeTracksT<T>&, std::span<const std::uint32_t>, \
                                        std::span<const double>, std::span<Vec3T<T>>, Interp, Extrapolate);     \
    template void checkRigidTracks<T>(const char*, const RigidTracksT<T>&);

QUATVK_INSTANTIATE(float)
QUATVK_INSTANTIATE(double)

#undef QUATVK_INSTANTIATE

}  // namespace quatvk::detail

namespace quatvk::cpu {

template <class T>
void sampleTranslationTracks(const TranslationTracksT<T>& tracks, std::span<const std::uint32_t> queryOffsets,
                             std::span<const double> queryTimes, std::span<Vec3T<T>> out, TranslationInterp interp,
                             Extrapolate extrapolate) {
    const quatvk::detail::PaddedTranslations<T> p(tracks, interp == TranslationInterp::cubicspline);
    quatvk::detail::sampleVectorTracks<T>("cpu::sampleTranslationTracks", p.view, queryOffsets, queryTimes, out,
                                          quatvk::detail::asInterp(interp), extrapolate);
}

template <class T>
void sampleRigidTracks(const RigidTracksT<T>& tracks, std::span<const std::uint32_t> queryOffsets,
                       std::span<const double> queryTimes, std::span<PoseT<T>> out, RigidTrackOptions opt) {
    quatvk::detail::checkRigidTracks("cpu::sampleRigidTracks", tracks);
    const bool cubic = opt.translation == TranslationInterp::cubicspline;
    const quatvk::detail::PaddedTranslations<T> p(tracks.translation, cubic);
    // Both channels' structure checked before any sample (the rotation's first).
    quatvk::detail::checkTracks("cpu::sampleRigidTracks", tracks.rotation, queryOffsets, queryTimes.size(), out.size(),
                                opt.rotation);
    quatvk::detail::checkTracks(quatvk::detail::kTranslationOp, p.view, queryOffsets, queryTimes.size(), out.size(),
                                quatvk::detail::asInterp(opt.translation));
    std::vector<QuatT<T>> q(out.size());
    std::vector<Vec3T<T>> t(out.size());
    try {
        sampleTracks<T>(tracks.rotation, queryOffsets, queryTimes, q, TrackOptions{opt.rotation, opt.extrapolate});
    } catch (const TrackRangeError& e) {
        throw quatvk::detail::trackRangeError(quatvk::detail::kRotationOp, tracks.rotation, e.track, e.query, e.time,
                                              e.fraction);
    }
    quatvk::detail::sampleVectorTracks<T>(quatvk::detail::kTranslationOp, p.view, queryOffsets, queryTimes, t,
                                          quatvk::detail::asInterp(opt.translation), opt.extrapolate);
    for (std::size_t g = 0; g < out.size(); ++g) out[g] = {q[g], t[g]};
}

#define QUATVK_INSTANTIATE(T)                                                                                 \
    template void sampleTranslationTracks<T>(const TranslationTracksT<T>&, std::span<const std::uint32_t>,    \
                                             std::span<const double>, std::span<Vec3T<T>>, TranslationInterp, \
                                             Extrapolate);                                                    \
    template void sampleRigidTracks<T>(const RigidTracksT<T>&, std::span<const std::uint32_t>,                \
                                       std::span<const double>, std::span<PoseT<T>>, RigidTrackOptions);

QUATVK_INSTANTIATE(float)
QUATVK_INSTANTIATE(double)

#undef QUATVK_INSTANTIATE

}  // namespace quatvk::cpu
