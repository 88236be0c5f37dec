// The translation channel of rigid-motion tracks (quatvk/rigid_tracks.hpp) as the rotation track
// machinery sees it: 3-vectors padded to (x, y, z, 0) quaternion-shaped keys, so that the structural
// checks, range errors, chunk planning and the tracks kernel (shaders/slerp_tracks.comp, VECTOR 1)
// are those of the rotation channel. Internal: not installed.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "quatvk/rigid_tracks.hpp"
#include "quatvk/tracks.hpp"

namespace quatvk::detail {

/// The rotation mode whose key search and weights the translation mode uses (slerp: linear).
inline Interp asInterp(TranslationInterp i) {
    return i == TranslationInterp::step          ? Interp::step
           : i == TranslationInterp::cubicspline ? Interp::cubicspline
                                                 : Interp::slerp;
}

/// Padded copies of a translation channel and a KeyframeTracksT view of them (valid while this
/// object lives and is not moved).
template <class T> struct PaddedTranslations {
    std::vector<QuatT<T>> values, in, out;
    KeyframeTracksT<T> view;
    PaddedTranslations(const TranslationTracksT<T>& t, bool cubic) {
        auto pad = [](std::span<const Vec3T<T>> v, std::vector<QuatT<T>>& d) {
            d.resize(v.size());
            for (std::size_t i = 0; i < v.size(); ++i) d[i] = {v[i].x, v[i].y, v[i].z, T(0)};
        };
        pad(t.values, values);
        if (cubic) {
            pad(t.inTangents, in);
            pad(t.outTangents, out);
        }
        view = {t.keyOffsets, t.times, values, in, out};
    }
    PaddedTranslations(const PaddedTranslations&) = delete;
    PaddedTranslations& operator=(const PaddedTranslations&) = delete;
};

/// The op names of the channels' range errors.
inline constexpr const char* kTranslationOp = "sampleRigidTracks (translation channel)";
inline constexpr const char* kRotationOp = "sampleRigidTracks (rotation channel)";

/// The CPU reference of the translation channel on the padded view (double arithmetic); out[g] the
/// sample of query g. Checks (checkTracks, range) as sampleTracks, errors named by `op`.
template <class T>
void sampleVectorTracks(const char* op, const KeyframeTracksT<T>& padded, std::span<const std::uint32_t> queryOffsets,
                        std::span<const double> queryTimes, std::span<Vec3T<T>> out, Interp interp, Extrapolate ex);

/// Rotation.tracks() == translation.tracks() (InvalidArgument naming both otherwise).
template <class T> void checkRigidTracks(const char* op, const RigidTracksT<T>& tracks);

}  // namespace quatvk::detail
