// to_davenport: Davenport angles about three given axes (quatvk/davenport.hpp), on the GPU or the
// CPU reference.
#include <cmath>
#include <numbers>
#include <string>

#include "bind.hpp"
#include "quatvk/davenport.hpp"

namespace quatvk::py_bind {

namespace {

DavenportAxes axesArg(const char* fn, const py::object& axes, const std::string& order) {
    DavenportAxes a;
    if (order == "e" || order == "extrinsic") a.intrinsic = false;
    else if (order == "i" || order == "intrinsic") a.intrinsic = true;
    else
        throw InvalidArgument(std::string(fn) +
                              ": order should be 'e'/'extrinsic' for extrinsic sequences or "
                              "'i'/'intrinsic' for intrinsic sequences, got " +
                              order);
    py::array arr = convertArray(axes, py::dtype::of<double>(), fn, "axes");
    if (arr.ndim() != 2 || arr.shape(0) != 3 || arr.shape(1) != 3)
        throw InvalidArgument(std::string(fn) + ": axes must have shape (3, 3), three axes of length 3");
    const double* d = static_cast<const double*>(arr.data());
    for (int i = 0; i < 3; ++i) a.axis[i] = {d[3 * i], d[3 * i + 1], d[3 * i + 2]};
    return a;
}

}  // namespace

void bindDavenport(py::module_& m) {
    m.def(
        "to_davenport",
        [](const py::object& q, const py::object& axes, const std::string& order, bool degrees, const py::object& ctx,
           bool checked) {
            const char* fn = "to_davenport";
            lastCall() = {};
            auto c = resolve(ctx);
            const DavenportAxes ax = axesArg(fn, axes, order);
            In a = input(q, fn, "q", Item::quat);
            py::array out = output(a.single, a.n, {3});
            py::array_t<bool> gimbal = gimbalOutput(a);
            Vec3* o = outPtr<Vec3>(out);
            auto* g = reinterpret_cast<std::uint8_t*>(gimbal.mutable_data());
            {
                NoGil nogil;
                if (!checked) checkQuats(a, fn);
                const std::span<Vec3> os(o, a.n);
                const std::span<std::uint8_t> gs(g, a.n);
                if (c->cpu()) cpu::toDavenport<float>(a.span<Quat>(), ax, os, gs);
                else gpu::toDavenport(c->gpu(), a.span<Quat>(), ax, os, gs);
                if (degrees) scaleInPlace(out, 180.0 / std::numbers::pi);
            }
            return py::make_tuple(out, gimbal);
        },
        py::arg("q"), py::arg("axes"), py::arg("order") = "extrinsic", py::arg("degrees") = false, py::kw_only(),
        py::arg("ctx") = py::none(), py::arg("_checked") = false,
        "(angles, gimbal): Davenport angles (3,) or (N, 3) of the rotations q about the axes (3, 3) (any length,\n"
        "axes[1] orthogonal to axes[0] and axes[2]), order 'e'/'extrinsic' or 'i'/'intrinsic', and bool gimbal-lock\n"
        "flags () or (N,). Ranges: first and third angle in [-pi, pi], second in [-lambda, pi - lambda] (lambda: the\n"
        "angle between axes[0] and axes[2]). At gimbal lock the third angle is 0 and the flag is set (scipy's rule).\n"
        "For basis axes the angles are to_euler's of the matching sequence.\n"
        "_checked=True (internal: quatvk.Rotation's own quaternions, already checked) skips the value scan.");
}

}  // namespace quatvk::py_bind
