// Robust alignment (quatvk/align_robust.hpp) for Python: the private _align_robust and
// _align_groups_robust behind quatvk.align / quatvk.align_groups with robust= (python/quatvk/_align_robust.py).
#include <pybind11/stl.h>

#include <cstring>
#include <optional>

#include "bind.hpp"
#include "quatvk/align_robust.hpp"

namespace quatvk::py_bind {

namespace {

/// AlignResult plus the per-point outputs of a robust fit.
struct RobustAlignResult : AlignResult {
    py::array_t<bool> inliers;
    py::array_t<double> weights;
    double threshold = 0;
};

RobustOptions robustOptions(const char* fn, const std::string& loss, const py::object& threshold, int maxIterations) {
    RobustOptions o;
    try {
        o.loss = robustLossFromName(loss.c_str());
    } catch (const InvalidArgument& e) {
        throw InvalidArgument(std::string(fn) + ": " + e.what());
    }
    if (o.loss == RobustLoss::none)
        throw InvalidArgument(std::string(fn) + ": robust must be None, 'huber', 'cauchy', 'geman_mcclure' or 'tls'");
    if (!threshold.is_none()) {
        double t = 0;
        try {
            t = threshold.cast<double>();
        } catch (const py::cast_error&) {
            throw InvalidArgument(std::string(fn) + ": threshold must be a number or None");
        }
        if (!(std::isfinite(t) && t > 0))
            throw InvalidArgument(std::string(fn) + ": threshold must be finite and > 0, got " + std::to_string(t));
        o.threshold = t;
    }
    o.maxIterations = maxIterations;
    return o;
}

/// The thresholds actually used, per group: the given one, else the MAD estimate is not returned by
/// the library; NaN then.
double thresholdOf(const RobustOptions& o) { return o.threshold ? *o.threshold : std::nan(""); }

}  // namespace

void bindAlignRobust(py::module_& m) {
    py::class_<RobustAlignResult, AlignResult>(m, "RobustAlignResult",
                                               "Result of quatvk.align(..., robust=...): an AlignResult plus "
                                               "inliers (bool per point) and weights (final IRLS weights)")
        .def_readonly("inliers", &RobustAlignResult::inliers, "residual norm under the final fit <= threshold")
        .def_readonly("weights", &RobustAlignResult::weights, "the final IRLS weights w0 psi(r)/r, float64")
        .def_readonly("threshold", &RobustAlignResult::threshold, "the threshold given (NaN: estimated)");
    // As the other result classes (module.cpp): no instance without its C++ object.
    m.attr("RobustAlignResult").attr("__new__") = py::staticmethod(py::cpp_function(
        [](const py::args&, const py::kwargs&) -> py::object {
            throw py::type_error(
                "quatvk.RobustAlignResult objects cannot be created directly; they are returned by "
                "quatvk.align(..., robust=...)");
        },
        py::name("__new__")));

    m.def(
        "_align_robust",
        [](const py::object& src, const py::object& dst, const py::object& weights, bool scale,
           const std::string& robust, const py::object& threshold, int maxIterations, const py::object& ctx) {
            const char* fn = "align";
            lastCall() = {};
            const RobustOptions ro = robustOptions(fn, robust, threshold, maxIterations);
            auto c = resolve(ctx);
            AlignPoints p = alignPoints(fn, src, dst, weights);
            AlignOptions o;
            o.scale = scale;
            RobustAlignResult r;
            std::vector<double> w(p.src.n);
            std::vector<std::uint8_t> in(p.src.n);
            {
                NoGil nogil;
                checkPoints(p, fn);
                std::span<const float> ws = p.weighted ? p.w.span<float>() : std::span<const float>();
                AlignResult a =
                    c->cpu() ? cpu::alignRobust<float>(p.src.span<Vec3>(), p.dst.span<Vec3>(), ws, o, ro, w, in)
                             : gpu::alignRobust(c->gpu(), p.src.span<Vec3>(), p.dst.span<Vec3>(), ws, o, ro, w, in);
                static_cast<AlignResult&>(r) = a;
            }
            if (r.flags & kAlignRobustFailed)
                throw InvalidArgument(std::string(fn) + ": no robust fit of " + std::to_string(p.src.n) + " points: " +
                                      (p.src.n < 3 ? "fewer than 3 points"
                                       : (r.flags & (kAlignNonFinite | kAlignBadWeight))
                                           ? "the total weight is not positive"
                                           : "every point was rejected (threshold too small?)"));
            r.inliers = py::array_t<bool>(py::ssize_t(p.src.n));
            r.weights = py::array_t<double>(py::ssize_t(p.src.n));
            for (std::size_t i = 0; i < p.src.n; ++i) r.inliers.mutable_data()[i] = in[i] != 0;
            if (p.src.n) std::memcpy(r.weights.mutable_data(), w.data(), sizeof(double) * p.src.n);
            r.threshold = thresholdOf(ro);
            return r;
        },
        py::arg("src"), py::arg("dst"), py::arg("weights"), py::arg("scale"), py::arg("robust"), py::arg("threshold"),
        py::arg("max_iterations"), py::arg("ctx"));

    m.def(
        "_align_groups_robust",
        [](const py::object& src, const py::object& dst, const py::object& offsets, const py::object& weights,
           bool scale, const std::string& robust, const py::object& threshold, int maxIterations,
           const py::object& ctx) {
            const char* fn = "align_groups";
            lastCall() = {};
            const RobustOptions ro = robustOptions(fn, robust, threshold, maxIterations);
            auto c = resolve(ctx);
            AlignPoints p = alignPoints(fn, src, dst, weights);
            auto off = offsetsInput(offsets, fn, "offsets", p.src.n);
            const std::size_t g = off.size() - 1;
            AlignOptions o;
            o.scale = scale;
            std::vector<AlignResult> res(g);
            std::vector<double> w(p.src.n);
            std::vector<std::uint8_t> in(p.src.n);
            {
                NoGil nogil;
                checkPoints(p, fn);
                std::span<const float> ws = p.weighted ? p.w.span<float>() : std::span<const float>();
                if (c->cpu())
                    cpu::alignGroupsRobust<float>(p.src.span<Vec3>(), p.dst.span<Vec3>(), off, res, ws, o, ro, w, in);
                else
                    gpu::alignGroupsRobust(c->gpu(), p.src.span<Vec3>(), p.dst.span<Vec3>(), off, res, ws, o, ro, w,
                                           in);
            }
            py::dict d = alignGroupsDict(res);
            py::array_t<bool> inl(py::ssize_t(p.src.n));
            py::array_t<double> wts(py::ssize_t(p.src.n));
            for (std::size_t i = 0; i < p.src.n; ++i) inl.mutable_data()[i] = in[i] != 0;
            if (p.src.n) std::memcpy(wts.mutable_data(), w.data(), sizeof(double) * p.src.n);
            d["inliers"] = inl;
            d["weights"] = wts;
            return d;
        },
        py::arg("src"), py::arg("dst"), py::arg("offsets"), py::arg("weights"), py::arg("scale"), py::arg("robust"),
        py::arg("threshold"), py::arg("max_iterations"), py::arg("ctx"));
}

}  // namespace quatvk::py_bind
