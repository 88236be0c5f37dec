// Horn's alignment and Markley's mean: one problem (AlignResult / MeanResult objects) and ragged
// groups (dicts of arrays). The library finishes every problem in double: results are float64.
#include <pybind11/stl.h>

#include <cstring>

#include "bind.hpp"
#include "quatvk/align.hpp"

namespace quatvk::py_bind {

namespace {

#define QVK_CALL_R(c, fn, ...) \
    ((c)->cpu() ? ::quatvk::cpu::fn<float>(__VA_ARGS__) : ::quatvk::gpu::fn((c)->gpu(), __VA_ARGS__))
#define QVK_CALL_V(c, fn, ...)                                 \
    do {                                                       \
        if ((c)->cpu()) ::quatvk::cpu::fn<float>(__VA_ARGS__); \
        else ::quatvk::gpu::fn((c)->gpu(), __VA_ARGS__);       \
    } while (0)

py::array_t<double> vec(const double* v, py::ssize_t n) {
    py::array_t<double> a(n);
    std::memcpy(a.mutable_data(), v, sizeof(double) * std::size_t(n));
    return a;
}

}  // namespace

AlignPoints alignPoints(const char* fn, const py::object& src, const py::object& dst, const py::object& weights) {
    AlignPoints p;
    p.src = input(src, fn, "src", Item::vec3);
    p.dst = input(dst, fn, "dst", Item::vec3);
    if (p.src.single || p.dst.single) throw InvalidArgument(std::string(fn) + ": src and dst must have shape (N, 3)");
    if (p.src.n != p.dst.n)
        throw InvalidArgument(std::string(fn) + ": src has " + std::to_string(p.src.n) + " points and dst " +
                              std::to_string(p.dst.n));
    if (!weights.is_none()) {
        p.w = input(weights, fn, "weights", Item::scalar);
        if (p.w.single || p.w.n != p.src.n)
            throw InvalidArgument(std::string(fn) + ": weights must have shape (" + std::to_string(p.src.n) +
                                  ",), one per point");
        p.weighted = true;
    }
    return p;
}

void checkPoints(const AlignPoints& p, const char* fn) {
    checkFinite(p.src, fn);
    checkFinite(p.dst, fn);
    if (p.weighted) checkWeights(p.w, fn);
}

py::dict alignGroupsDict(std::span<const AlignResult> res) {
    const auto G = py::ssize_t(res.size());
    py::array_t<double> q({G, py::ssize_t(4)}), t({G, py::ssize_t(3)}), s(G), rmsd(G);
    py::array_t<double> cov({G, py::ssize_t(6), py::ssize_t(6)});
    py::array_t<std::uint32_t> flags(G);
    double *pq = q.mutable_data(), *pt = t.mutable_data(), *ps = s.mutable_data(), *pr = rmsd.mutable_data();
    double* pc = cov.mutable_data();
    std::uint32_t* pf = flags.mutable_data();
    for (std::size_t i = 0; i < res.size(); ++i) {
        const AlignResult& r = res[i];
        std::memcpy(pc + 36 * i, r.covariance, sizeof r.covariance);
        pq[4 * i] = r.q.x, pq[4 * i + 1] = r.q.y, pq[4 * i + 2] = r.q.z, pq[4 * i + 3] = r.q.w;
        pt[3 * i] = r.translation.x, pt[3 * i + 1] = r.translation.y, pt[3 * i + 2] = r.translation.z;
        ps[i] = r.scale, pr[i] = r.rmsd, pf[i] = r.flags;
    }
    py::dict d;
    d["quat"] = q;
    d["translation"] = t;
    d["scale"] = s;
    d["rmsd"] = rmsd;
    d["flags"] = flags;
    d["covariance"] = cov;
    return d;
}

void bindAlign(py::module_& m) {
    auto kw = [] { return py::arg("ctx") = py::none(); };

    py::class_<AlignResult>(m, "AlignResult", "Result of quatvk.align: dst ~ scale * R(quat) src + translation.")
        .def_property_readonly(
            "quat", [](const AlignResult& r) { return vec(&r.q.x, 4); }, "unit quaternion x, y, z, w (w >= 0), float64")
        .def_property_readonly(
            "matrix",
            [](const AlignResult& r) {
                py::array_t<double> a = vec(r.matrix.m, 9);
                return a.reshape({3, 3});
            },
            "R(quat), (3, 3), column vectors")
        .def_property_readonly("translation", [](const AlignResult& r) { return vec(&r.translation.x, 3); })
        .def_readonly("scale", &AlignResult::scale, "1 unless scale=True")
        .def_readonly("rmsd", &AlignResult::rmsd, "sqrt(sum w |dst - (s R src + t)|^2 / sum w)")
        .def_property_readonly(
            "eigenvalues", [](const AlignResult& r) { return vec(r.eigenvalues, 4); },
            "of Horn's 4x4 matrix, descending")
        .def_property_readonly(
            "covariance",
            [](const AlignResult& r) {
                py::array_t<double> a = vec(r.covariance, 36);
                return a.reshape({6, 6});
            },
            "first-order covariance (6, 6) of (dtheta, dt): b = (I + [dtheta]x) s R a + t + dt; NaN if not formed")
        .def_readonly("weight", &AlignResult::weight, "sum of the weights (the point count without)")
        .def_readonly("flags", &AlignResult::flags,
                      "bits: 1 fewer than 3 distinct points, 2 degenerate (not unique), 4 total weight <= 0, "
                      "16 no covariance (singular information, no other flag)")
        .def("__repr__", [](const AlignResult& r) {
            return "AlignResult(quat=[" + std::to_string(r.q.x) + ", " + std::to_string(r.q.y) + ", " +
                   std::to_string(r.q.z) + ", " + std::to_string(r.q.w) + "], rmsd=" + std::to_string(r.rmsd) +
                   ", flags=" + std::to_string(r.flags) + ")";
        });
    py::class_<MeanResult>(m, "MeanResult", "Result of quatvk.mean")
        .def_property_readonly(
            "quat", [](const MeanResult& r) { return vec(&r.q.x, 4); },
            "the mean rotation, x, y, z, w (w >= 0), float64")
        .def_property_readonly("eigenvalues", [](const MeanResult& r) { return vec(r.eigenvalues, 4); })
        .def_readonly("weight", &MeanResult::weight)
        .def_readonly("flags", &MeanResult::flags,
                      "bits: 1 no quaternion, 2 not unique (e.g. +90 and -90 degrees about one axis)")
        .def("__repr__", [](const MeanResult& r) {
            return "MeanResult(quat=[" + std::to_string(r.q.x) + ", " + std::to_string(r.q.y) + ", " +
                   std::to_string(r.q.z) + ", " + std::to_string(r.q.w) + "], flags=" + std::to_string(r.flags) + ")";
        });

    m.def(
        "align",
        [](const py::object& src, const py::object& dst, const py::object& weights, bool scale, const py::object& ctx) {
            const char* fn = "align";
            lastCall() = {};
            auto c = resolve(ctx);
            AlignPoints p = alignPoints(fn, src, dst, weights);
            AlignOptions o;
            o.scale = scale;
            AlignResult r;
            {
                NoGil nogil;
                checkPoints(p, fn);
                std::span<const float> w = p.weighted ? p.w.span<float>() : std::span<const float>();
                r = QVK_CALL_R(c, align, p.src.span<Vec3>(), p.dst.span<Vec3>(), w, o);
            }
            return r;
        },
        py::arg("src"), py::arg("dst"), py::arg("weights") = py::none(), py::arg("scale") = false, py::kw_only(), kw(),
        R"doc(Horn's absolute orientation: the rotation R (never a reflection), translation t and scale s
(1 unless scale=True) minimising sum w |dst - (s R src + t)|^2.

src, dst: (N, 3); weights: None or (N,) >= 0. Returns an AlignResult (quat, matrix,
translation, scale, rmsd, eigenvalues, weight, flags; float64: the library finishes in double).
Degenerate problems are flagged, not raised. float32 C-contiguous inputs are read in place.
Raises ValueError for shapes, NaN/infinity, negative weights.)doc");

    m.def(
        "align_groups",
        [](const py::object& src, const py::object& dst, const py::object& offsets, const py::object& weights,
           bool scale, const py::object& ctx) {
            const char* fn = "align_groups";
            lastCall() = {};
            auto c = resolve(ctx);
            AlignPoints p = alignPoints(fn, src, dst, weights);
            auto off = offsetsInput(offsets, fn, "offsets", p.src.n);
            const std::size_t g = off.size() - 1;
            AlignOptions o;
            o.scale = scale;
            std::vector<AlignResult> res(g);
            {
                NoGil nogil;
                checkPoints(p, fn);
                std::span<const float> w = p.weighted ? p.w.span<float>() : std::span<const float>();
                QVK_CALL_V(c, alignGroups, p.src.span<Vec3>(), p.dst.span<Vec3>(), off, std::span<AlignResult>(res), w,
                           o);
            }
            return alignGroupsDict(res);
        },
        py::arg("src"), py::arg("dst"), py::arg("offsets"), py::arg("weights") = py::none(), py::arg("scale") = false,
        py::kw_only(), kw(),
        R"doc(Independent alignments of ragged groups in one call: group g is points offsets[g] .. offsets[g+1]-1.

src, dst: (N, 3); offsets: (G + 1,) integers from 0 to N, non-decreasing (empty groups are
flagged); weights: None or (N,). Returns a dict of float64 arrays: quat (G, 4), translation
(G, 3), scale (G,), rmsd (G,), covariance (G, 6, 6) (see AlignResult.covariance), and flags (G,)
uint32. A group's result does not depend on how
the groups are cut into calls (bit for bit).)doc");

    m.def(
        "mean",
        [](const py::object& q, const py::object& weights, const py::object& ctx, bool checked) {
            const char* fn = "mean";
            lastCall() = {};
            auto c = resolve(ctx);
            In a = input(q, fn, "q", Item::quat);
            if (a.single) throw InvalidArgument("mean: q must have shape (N, 4)");
            In w;
            if (!weights.is_none()) {
                w = input(weights, fn, "weights", Item::scalar);
                if (w.single || w.n != a.n)
                    throw InvalidArgument("mean: weights must have shape (" + std::to_string(a.n) + ",)");
            }
            MeanResult r;
            {
                NoGil nogil;
                if (!checked) checkQuats(a, fn);
                if (w.ptr) checkWeights(w, fn);
                r = QVK_CALL_R(c, mean, a.span<Quat>(), w.ptr ? w.span<float>() : std::span<const float>());
            }
            return r;
        },
        py::arg("q"), py::arg("weights") = py::none(), py::kw_only(), kw(), py::arg("_checked") = false,
        R"doc(Markley's mean rotation of q (N, 4) (normalised first; q and -q count the same), optionally
weighted (N,) >= 0. Returns a MeanResult (quat float64 with w >= 0, eigenvalues, weight, flags).
_checked=True (internal: quatvk.Rotation's own quaternions, already checked) skips the value scan.)doc");

    m.def(
        "mean_groups",
        [](const py::object& q, const py::object& offsets, const py::object& weights, const py::object& ctx) {
            const char* fn = "mean_groups";
            lastCall() = {};
            auto c = resolve(ctx);
            In a = input(q, fn, "q", Item::quat);
            if (a.single) throw InvalidArgument("mean_groups: q must have shape (N, 4)");
            auto off = offsetsInput(offsets, fn, "offsets", a.n);
            In w;
            if (!weights.is_none()) {
                w = input(weights, fn, "weights", Item::scalar);
                if (w.single || w.n != a.n)
                    throw InvalidArgument("mean_groups: weights must have shape (" + std::to_string(a.n) + ",)");
            }
            const std::size_t g = off.size() - 1;
            std::vector<MeanResult> res(g);
            {
                NoGil nogil;
                checkQuats(a, fn);
                if (w.ptr) checkWeights(w, fn);
                QVK_CALL_V(c, meanGroups, a.span<Quat>(), off, std::span<MeanResult>(res),
                           w.ptr ? w.span<float>() : std::span<const float>());
            }
            const auto G = py::ssize_t(g);
            py::array_t<double> mq({G, py::ssize_t(4)}), weight(G);
            py::array_t<std::uint32_t> flags(G);
            for (std::size_t i = 0; i < g; ++i) {
                std::memcpy(mq.mutable_data() + 4 * i, &res[i].q.x, 4 * sizeof(double));
                weight.mutable_data()[i] = res[i].weight;
                flags.mutable_data()[i] = res[i].flags;
            }
            py::dict d;
            d["quat"] = mq;
            d["weight"] = weight;
            d["flags"] = flags;
            return d;
        },
        py::arg("q"), py::arg("offsets"), py::arg("weights") = py::none(), py::kw_only(), kw(),
        R"doc(Markley means of ragged groups of q (N, 4) by CSR offsets (G + 1,). Returns a dict of arrays:
quat (G, 4) float64 (w >= 0), weight (G,), flags (G,) uint32.)doc");
}

}  // namespace quatvk::py_bind
