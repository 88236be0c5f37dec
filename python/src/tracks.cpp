// Keyframe tracks (quatvk/tracks.hpp) from Python: sample_tracks with every interpolation and
// extrapolation mode, and the rotation splines (fit_rotation_splines, sample_rotation_splines; the
// RotationSplines class). Inputs are checked and the library is called without the GIL; range errors
// (TrackRangeError) and structural errors (InvalidArgument) become ValueError with the library's
// message, which names the track, the key or query index and the time.
#include <pybind11/stl.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "bind.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/slerp.hpp"
#include "quatvk/tracks.hpp"

namespace quatvk::py_bind {

namespace {

template <class E, std::size_t N>
E parseName(const std::string& fn, const char* arg, const std::string& s, const E (&all)[N]) {
    std::string valid;
    for (E e : all) {
        if (s == name(e)) return e;
        valid += std::string(valid.empty() ? "" : ", ") + "'" + name(e) + "'";
    }
    throw InvalidArgument(fn + ": " + arg + " = '" + s + "' is not a mode; valid: " + valid);
}

/// The extrapolate= argument: a mode name (str) or None (= error).
Extrapolate extrapolateArg(const std::string& fn, const py::object& o) {
    if (o.is_none()) return Extrapolate::error;
    if (!py::isinstance<py::str>(o))
        throw InvalidArgument(fn + ": extrapolate must be 'error', 'clamp', 'extend' or None");
    return parseExtrapolate(fn, o.cast<std::string>());
}

/// (K, 4) keys of any numeric dtype as float64 (the fit runs in double on the host), checked finite
/// and non-zero (the fit normalises them).
py::array_t<double> keysDouble(const py::handle& obj, const std::string& fn) {
    auto a = py::array_t<double>(convertArray(obj, py::dtype::of<double>(), fn, "keys"));
    if (a.ndim() != 2 || a.shape(1) != 4) {
        std::string shape = "(";
        for (py::ssize_t i = 0; i < a.ndim(); ++i) shape += (i ? ", " : "") + std::to_string(a.shape(i));
        throw InvalidArgument(fn + ": keys must have shape (K, 4), got " + shape + (a.ndim() == 1 ? ",)" : ")"));
    }
    const double* d = a.data();
    for (py::ssize_t i = 0; i < a.shape(0); ++i) {
        const double* q = d + 4 * i;
        double n2 = 0;
        bool finite = true;
        for (int c = 0; c < 4; ++c) {
            finite = finite && std::isfinite(q[c]);
            n2 += q[c] * q[c];
        }
        if (!finite || !(n2 > 0))
            throw InvalidArgument(fn + ": keys[" + std::to_string(i) + "] = [" + std::to_string(q[0]) + ", " +
                                  std::to_string(q[1]) + ", " + std::to_string(q[2]) + ", " + std::to_string(q[3]) +
                                  "]: " + (finite ? "a zero quaternion is not a rotation" : "NaN or infinity"));
    }
    return a;
}

void checkSameCount(const std::string& fn, const char* a, std::size_t na, const char* b, std::size_t nb) {
    if (na != nb)
        throw InvalidArgument(fn + ": " + a + " has " + std::to_string(na) + " rows and " + b + " " +
                              std::to_string(nb));
}

void checkSameTracks(const std::string& fn, std::size_t keyTracks, std::size_t queryTracks) {
    if (keyTracks != queryTracks)
        throw InvalidArgument(fn + ": key_offsets has " + std::to_string(keyTracks) + " tracks and query_offsets " +
                              std::to_string(queryTracks));
}

using SplinesPtr = std::shared_ptr<const RotationSplines>;

py::array_t<double> copyOut(const double* d, std::vector<py::ssize_t> shape) {
    py::array_t<double> a(shape);
    std::copy(d, d + a.size(), a.mutable_data());
    return a;
}

}  // namespace

Interp parseInterp(const std::string& fn, const std::string& s) {
    static const Interp all[] = {Interp::slerp, Interp::nlerp, Interp::step, Interp::cubicspline};
    return parseName(fn, "interp", s, all);
}

Extrapolate parseExtrapolate(const std::string& fn, const std::string& s) {
    static const Extrapolate all[] = {Extrapolate::error, Extrapolate::clamp, Extrapolate::extend};
    return parseName(fn, "extrapolate", s, all);
}

void bindTracks(py::module_& m) {
    m.def(
        "sample_tracks",
        [](const py::object& keyOffsets, const py::object& keyTimes, const py::object& keys,
           const py::object& queryOffsets, const py::object& queryTimes, const py::object& clamp,
           const std::string& interp, const py::object& extrapolate, const py::object& inTangents,
           const py::object& outTangents, const py::object& ctx, bool checked) {
            const std::string fn = "sample_tracks";
            lastCall() = {};
            TrackOptions opt;
            opt.interp = parseInterp(fn, interp);
            opt.extrapolate = extrapolateArg(fn, extrapolate);
            if (!clamp.is_none()) {
                // A bool (numpy's too), as scipy's flags: clamp="yes" is a TypeError, not a failed cast.
                if (!py::isinstance<py::bool_>(clamp) &&
                    !py::isinstance(clamp, py::module_::import("numpy").attr("bool_")))
                    throw py::type_error(fn + ": clamp must be a bool or None, not " +
                                         std::string(py::str(py::type::of(clamp).attr("__name__"))));
                const bool c = clamp.cast<bool>();
                if (!extrapolate.is_none() && c != (opt.extrapolate == Extrapolate::clamp))
                    throw InvalidArgument(fn + ": clamp=" + (c ? "True" : "False") + " contradicts extrapolate='" +
                                          name(opt.extrapolate) +
                                          "' (clamp=True is extrapolate='clamp'; give one of them)");
                if (c) opt.extrapolate = Extrapolate::clamp;
            }
            const bool cubic = opt.interp == Interp::cubicspline;
            if (cubic && (inTangents.is_none() || outTangents.is_none()))
                throw InvalidArgument(
                    fn + ": interp='cubicspline' needs in_tangents and out_tangents, (K, 4) each like keys");
            if (!cubic && (!inTangents.is_none() || !outTangents.is_none()))
                throw InvalidArgument(fn +
                                      ": in_tangents and out_tangents are used only with interp='cubicspline', not '" +
                                      name(opt.interp) + "'");
            auto c = resolve(ctx);
            In kt = inputDouble(keyTimes, fn, "key_times");
            In k = input(keys, fn, "keys", Item::quat);
            In qt = inputDouble(queryTimes, fn, "query_times");
            if (k.single) throw InvalidArgument(fn + ": keys must have shape (K, 4)");
            checkSameCount(fn, "keys", k.n, "key_times", kt.n);
            In ti, to;
            if (cubic) {
                ti = input(inTangents, fn, "in_tangents", Item::quat);
                to = input(outTangents, fn, "out_tangents", Item::quat);
                if (ti.single || ti.n != k.n || to.single || to.n != k.n)
                    throw InvalidArgument(fn + ": in_tangents and out_tangents must have the keys' shape (" +
                                          std::to_string(k.n) + ", 4), got " + std::to_string(ti.single ? 1 : ti.n) +
                                          " and " + std::to_string(to.single ? 1 : to.n) + " rows");
            }
            auto koff = offsetsInput(keyOffsets, fn, "key_offsets", kt.n);
            auto qoff = offsetsInput(queryOffsets, fn, "query_offsets", qt.n);
            checkSameTracks(fn, koff.size() - 1, qoff.size() - 1);
            py::array out = output(false, qt.n, {4});
            Quat* o = outPtr<Quat>(out);
            {
                NoGil nogil;
                if (!checked) checkQuats(k, fn);
                if (cubic) {
                    checkFinite(ti, fn);
                    checkFinite(to, fn);
                }
                KeyframeTracks tracks{koff, kt.span<double>(), k.span<Quat>()};
                if (cubic) {
                    tracks.inTangents = ti.span<Quat>();
                    tracks.outTangents = to.span<Quat>();
                }
                if (c->cpu()) cpu::sampleTracks<float>(tracks, qoff, qt.span<double>(), {o, qt.n}, opt);
                else gpu::sampleTracks(c->gpu(), tracks, qoff, qt.span<double>(), {o, qt.n}, opt);
            }
            return out;
        },
        py::arg("key_offsets"), py::arg("key_times"), py::arg("keys"), py::arg("query_offsets"), py::arg("query_times"),
        py::arg("clamp") = py::none(), py::kw_only(), py::arg("interp") = "slerp", py::arg("extrapolate") = py::none(),
        py::arg("in_tangents") = py::none(), py::arg("out_tangents") = py::none(), py::arg("ctx") = py::none(),
        py::arg("_checked") = false,
        R"doc(Keyframe tracks sampled by SLERP, NLERP, STEP or glTF CUBICSPLINE (many tracks in one call).

T tracks in CSR layout: key_offsets (T + 1,) integers from 0 to K; key_times (K,) strictly
increasing within each track; keys (K, 4); query_offsets (T + 1,) from 0 to Q; query_times (Q,).
Returns (Q, 4) float32: query i of track j interpolates the keys around its time (the result is
normalised; keys need not be unit). A track of one key is constant.

interp: 'slerp' (default; scipy's Slerp, glTF LINEAR), 'nlerp', 'step' (glTF STEP: the key at or
before t), 'cubicspline' (glTF CUBICSPLINE: Hermite cubic on the components with in_tangents and
out_tangents, (K, 4) each like keys, then normalised; required in this mode only).
extrapolate (a query outside its track's key range): 'error' (default: ValueError naming the
track, query and time), 'clamp' (the end key), 'extend' (the end interval's SLERP continued at
constant angular velocity; for step the end key). clamp=True is extrapolate='clamp' (kept from
the first API); giving both in contradiction raises ValueError. A NaN time is always an error.
Times are float64 (the library's time type: long takes keep their precision); keys and
tangents are read in place if float32 C-contiguous. Semantics: docs/guide/tracks.md. _checked=True
(internal: keys are quatvk.Rotation's own quaternions, already checked) skips the value scan of keys.)doc");

    py::class_<RotationSplines, std::shared_ptr<RotationSplines>>(m, "RotationSplines", R"doc(
Rotation splines fitted to T keyframe tracks by fit_rotation_splines (scipy's RotationSpline,
batched; fitted on the host in double). Read-only views of the fit: key_offsets (T + 1,),
times (K,), keys (K, 4) (normalised, float64), coeffs (K - T, 3, 3): per segment the cubic's
c3, c2, c1 (rotation vector r(tau) = ((c3 tau + c2) tau + c1) tau after the segment's first key).
Sample it with sample_rotation_splines.)doc")
        .def_property_readonly("tracks", &RotationSplines::tracks)
        .def_property_readonly("key_offsets",
                               [](const RotationSplines& s) {
                                   py::array_t<std::int64_t> a(py::ssize_t(s.keyOffsets.size()));
                                   std::copy(s.keyOffsets.begin(), s.keyOffsets.end(), a.mutable_data());
                                   return a;
                               })
        .def_property_readonly(
            "times", [](const RotationSplines& s) { return copyOut(s.times.data(), {py::ssize_t(s.times.size())}); })
        .def_property_readonly("keys",
                               [](const RotationSplines& s) {
                                   return copyOut(&s.keys.data()->x, {py::ssize_t(s.keys.size()), 4});
                               })
        .def_property_readonly("coeffs",
                               [](const RotationSplines& s) {
                                   return copyOut(&s.coeffs.data()->x, {py::ssize_t(s.coeffs.size() / 3), 3, 3});
                               })
        .def("__repr__", [](const RotationSplines& s) {
            return "quatvk.RotationSplines(tracks=" + std::to_string(s.tracks()) +
                   ", keys=" + std::to_string(s.keys.size()) + ")";
        });

    m.def(
        "fit_rotation_splines",
        [](const py::object& keyOffsets, const py::object& keyTimes, const py::object& keys, const py::object& ctx) {
            const std::string fn = "fit_rotation_splines";
            lastCall() = {};
            if (!ctx.is_none()) resolve(ctx);  // type check only: the fit always runs on the host
            In kt = inputDouble(keyTimes, fn, "key_times");
            auto k = keysDouble(keys, fn);
            checkSameCount(fn, "keys", std::size_t(k.shape(0)), "key_times", kt.n);
            auto koff = offsetsInput(keyOffsets, fn, "key_offsets", kt.n);
            auto s = std::make_shared<RotationSplines>();
            {
                NoGil nogil;
                KeyframeTracksd tracks{koff, kt.span<double>(), {reinterpret_cast<const Quatd*>(k.data()), kt.n}};
                *s = cpu::fitRotationSplines<double>(tracks);
            }
            return s;
        },
        py::arg("key_offsets"), py::arg("key_times"), py::arg("keys"), py::kw_only(), py::arg("ctx") = py::none(),
        R"doc(Fits a rotation spline to every track (scipy.spatial.transform.RotationSpline, batched).

key_offsets (T + 1,), key_times (K,), keys (K, 4) as for sample_tracks; every track needs at least
two keys at strictly increasing times. The fit runs on the host in double (keys of any dtype are
converted to float64) and gives a RotationSplines, sampled by sample_rotation_splines. Bad input
(one-key track, times not increasing, zero or NaN key) raises ValueError naming track and key.
ctx is accepted as by every function (type-checked) but not used: the fit runs on the host.)doc");

    m.def(
        "sample_rotation_splines",
        [](const SplinesPtr& s, const py::object& queryOffsets, const py::object& queryTimes, int order,
           const py::object& extrapolate, const py::object& ctx) -> py::object {
            const std::string fn = "sample_rotation_splines";
            lastCall() = {};
            if (order < 0 || order > 2)
                throw InvalidArgument(fn + ": order must be 0, 1 or 2, got " + std::to_string(order));
            const Extrapolate ex = extrapolateArg(fn, extrapolate);
            auto c = resolve(ctx);
            In qt = inputDouble(queryTimes, fn, "query_times");
            auto qoff = offsetsInput(queryOffsets, fn, "query_offsets", qt.n);
            checkSameTracks(fn, s->tracks(), qoff.size() - 1);
            const auto n = py::ssize_t(qt.n);
            py::tuple res(order + 1);
            if (c->cpu()) {
                py::array_t<double> q({n, py::ssize_t(4)}), r({n, py::ssize_t(3)}), a({n, py::ssize_t(3)});
                std::span<Quatd> qs{reinterpret_cast<Quatd*>(q.mutable_data()), qt.n};
                std::span<Vec3d> rs, as;
                if (order >= 1) rs = {reinterpret_cast<Vec3d*>(r.mutable_data()), qt.n};
                if (order >= 2) as = {reinterpret_cast<Vec3d*>(a.mutable_data()), qt.n};
                {
                    NoGil nogil;
                    cpu::sampleRotationSplines(*s, qoff, qt.span<double>(), qs, rs, as, ex);
                }
                res[0] = q;
                if (order >= 1) res[1] = r;
                if (order >= 2) res[2] = a;
            } else {
                py::array_t<float> q({n, py::ssize_t(4)}), r({n, py::ssize_t(3)}), a({n, py::ssize_t(3)});
                std::span<Quat> qs{reinterpret_cast<Quat*>(q.mutable_data()), qt.n};
                std::span<Vec3> rs, as;
                if (order >= 1) rs = {reinterpret_cast<Vec3*>(r.mutable_data()), qt.n};
                if (order >= 2) as = {reinterpret_cast<Vec3*>(a.mutable_data()), qt.n};
                {
                    NoGil nogil;
                    gpu::sampleRotationSplines(c->gpu(), *s, qoff, qt.span<double>(), qs, rs, as, ex);
                }
                res[0] = q;
                if (order >= 1) res[1] = r;
                if (order >= 2) res[2] = a;
            }
            if (order == 0) return res[0];
            return res;
        },
        py::arg("splines"), py::arg("query_offsets"), py::arg("query_times"), py::arg("order") = 0, py::kw_only(),
        py::arg("extrapolate") = py::none(), py::arg("ctx") = py::none(),
        R"doc(Samples fitted rotation splines (see fit_rotation_splines) at many query times.

query_offsets (T + 1,) from 0 to Q, query_times (Q,) float64 (any order). order=0 returns the
rotations (Q, 4); order=1 the tuple (rotations, angular rates (Q, 3) rad/s); order=2 the tuple
(rotations, rates, angular accelerations (Q, 3) rad/s^2), as scipy's spline(t, 0/1/2).
extrapolate: 'error' (default: ValueError naming track, query and time), 'clamp' (the end key,
zero rate and acceleration), 'extend' (scipy's behaviour: the end segment's cubic continued,
in double, up to 65,536 end intervals past the ends; farther out ValueError).
On a Vulkan context the sampling runs on the GPU in float32 (float32 outputs); on
Context("cpu") it is the library's double reference (float64 outputs).)doc");
}

}  // namespace quatvk::py_bind
