// Rigid-motion keyframe tracks (quatvk/rigid_tracks.hpp) from Python: sample_rigid_tracks, a rotation
// channel (as sample_tracks) and a translation channel (glTF LINEAR, STEP, CUBICSPLINE) sampled at the
// same query times into (Q, 7) poses x, y, z, w, tx, ty, tz. Errors as sample_tracks: ValueError with
// the library's message (track, query, time; "translation channel" for that channel).
#include <string>
#include <vector>

#include "bind.hpp"
#include "quatvk/rigid_tracks.hpp"

namespace quatvk::py_bind {

namespace {

TranslationInterp parseTranslationInterp(const std::string& fn, const std::string& s) {
    for (TranslationInterp i : {TranslationInterp::linear, TranslationInterp::step, TranslationInterp::cubicspline})
        if (s == name(i)) return i;
    throw InvalidArgument(fn + ": translation_interp = '" + s + "' is not a mode; valid: 'linear', 'step', " +
                          "'cubicspline'");
}

/// Tangents of one channel: both given (and required) in cubicspline, none otherwise.
void tangentArgs(const std::string& fn, bool cubic, const char* mode, const char* in, const char* out,
                 const py::object& a, const py::object& b, const char* shape) {
    if (cubic && (a.is_none() || b.is_none()))
        throw InvalidArgument(fn + ": " + mode + "='cubicspline' needs " + in + " and " + out + ", " + shape + " each");
    if (!cubic && (!a.is_none() || !b.is_none()))
        throw InvalidArgument(fn + ": " + in + " and " + out + " are used only with " + mode + "='cubicspline'");
}

void sameRows(const std::string& fn, const In& a, const In& b, const char* what) {
    if (a.single || b.single || a.n != b.n)
        throw InvalidArgument(fn + ": " + a.name + " and " + b.name + " must have one row per " + what + " (" +
                              std::to_string(b.single ? 1 : b.n) + " rows), got " + std::to_string(a.single ? 1 : a.n));
}

}  // namespace

void bindRigidTracks(py::module_& m) {
    m.def(
        "sample_rigid_tracks",
        [](const py::object& keyOffsets, const py::object& keyTimes, const py::object& keys,
           const py::object& translationOffsets, const py::object& translationTimes, const py::object& translations,
           const py::object& queryOffsets, const py::object& queryTimes, const std::string& interp,
           const std::string& translationInterp, const py::object& extrapolate, const py::object& inTangents,
           const py::object& outTangents, const py::object& tIn, const py::object& tOut, const py::object& ctx) {
            const std::string fn = "sample_rigid_tracks";
            lastCall() = {};
            RigidTrackOptions opt;
            opt.rotation = parseInterp(fn, interp);
            opt.translation = parseTranslationInterp(fn, translationInterp);
            if (!extrapolate.is_none()) {
                if (!py::isinstance<py::str>(extrapolate))
                    throw InvalidArgument(fn + ": extrapolate must be 'error', 'clamp', 'extend' or None");
                opt.extrapolate = parseExtrapolate(fn, extrapolate.cast<std::string>());
            }
            const bool rc = opt.rotation == Interp::cubicspline, tc = opt.translation == TranslationInterp::cubicspline;
            tangentArgs(fn, rc, "interp", "in_tangents", "out_tangents", inTangents, outTangents, "(K, 4)");
            tangentArgs(fn, tc, "translation_interp", "translation_in_tangents", "translation_out_tangents", tIn, tOut,
                        "(L, 3)");
            auto c = resolve(ctx);
            In kt = inputDouble(keyTimes, fn, "key_times");
            In k = input(keys, fn, "keys", Item::quat);
            In tt = inputDouble(translationTimes, fn, "translation_times");
            In tv = input(translations, fn, "translations", Item::vec3);
            In qt = inputDouble(queryTimes, fn, "query_times");
            sameRows(fn, k, kt, "key time");
            sameRows(fn, tv, tt, "translation time");
            In ri, ro, ti, to;
            if (rc) {
                ri = input(inTangents, fn, "in_tangents", Item::quat);
                ro = input(outTangents, fn, "out_tangents", Item::quat);
                sameRows(fn, ri, k, "key");
                sameRows(fn, ro, k, "key");
            }
            if (tc) {
                ti = input(tIn, fn, "translation_in_tangents", Item::vec3);
                to = input(tOut, fn, "translation_out_tangents", Item::vec3);
                sameRows(fn, ti, tv, "translation");
                sameRows(fn, to, tv, "translation");
            }
            auto koff = offsetsInput(keyOffsets, fn, "key_offsets", kt.n);
            auto toff = offsetsInput(translationOffsets, fn, "translation_offsets", tt.n);
            auto qoff = offsetsInput(queryOffsets, fn, "query_offsets", qt.n);
            if (koff.size() != qoff.size() || toff.size() != qoff.size())
                throw InvalidArgument(fn + ": key_offsets, translation_offsets and query_offsets have " +
                                      std::to_string(koff.size() - 1) + ", " + std::to_string(toff.size() - 1) +
                                      " and " + std::to_string(qoff.size() - 1) + " tracks; they must be the same");
            py::array out = output(false, qt.n, {7});
            Pose* o = outPtr<Pose>(out);
            {
                NoGil nogil;
                checkQuats(k, fn);
                checkFinite(tv, fn);
                for (const In* i : {&ri, &ro, &ti, &to})
                    if (i->ptr) checkFinite(*i, fn);
                RigidTracks tracks{{koff, kt.span<double>(), k.span<Quat>()},
                                   {toff, tt.span<double>(), tv.span<Vec3>()}};
                if (rc) {
                    tracks.rotation.inTangents = ri.span<Quat>();
                    tracks.rotation.outTangents = ro.span<Quat>();
                }
                if (tc) {
                    tracks.translation.inTangents = ti.span<Vec3>();
                    tracks.translation.outTangents = to.span<Vec3>();
                }
                if (c->cpu()) cpu::sampleRigidTracks<float>(tracks, qoff, qt.span<double>(), {o, qt.n}, opt);
                else gpu::sampleRigidTracks(c->gpu(), tracks, qoff, qt.span<double>(), {o, qt.n}, opt);
            }
            return out;
        },
        py::arg("key_offsets"), py::arg("key_times"), py::arg("keys"), py::arg("translation_offsets"),
        py::arg("translation_times"), py::arg("translations"), py::arg("query_offsets"), py::arg("query_times"),
        py::kw_only(), py::arg("interp") = "slerp", py::arg("translation_interp") = "linear",
        py::arg("extrapolate") = py::none(), py::arg("in_tangents") = py::none(), py::arg("out_tangents") = py::none(),
        py::arg("translation_in_tangents") = py::none(), py::arg("translation_out_tangents") = py::none(),
        py::arg("ctx") = py::none(),
        R"doc(Rigid-motion keyframe tracks (glTF TRS rotation and translation) sampled into poses, many tracks per call.

T tracks, two channels in CSR layout with their own key times: rotations key_offsets (T + 1,),
key_times (K,), keys (K, 4) as for sample_tracks; translations translation_offsets (T + 1,),
translation_times (L,), translations (L, 3); query_offsets (T + 1,) and query_times (Q,) shared.
Returns (Q, 7) float32 poses x, y, z, w, tx, ty, tz (the rotation normalised).

interp: the rotation mode as sample_tracks ('slerp', 'nlerp', 'step', 'cubicspline' with
in_tangents / out_tangents (K, 4)). translation_interp: 'linear' (default, glTF LINEAR), 'step',
'cubicspline' (glTF CUBICSPLINE: Hermite cubic with translation_in_tangents / translation_out_tangents
(L, 3), scaled by the key interval; not normalised). extrapolate: 'error' (default; ValueError naming
the channel, track, query and time), 'clamp' (end keys), 'extend' (rotation as sample_tracks; the
translation's end interval continued as a line, step holds the end key), for both channels.
A one-key track is constant. Semantics: quatvk/rigid_tracks.hpp.)doc");
}

}  // namespace quatvk::py_bind
