// quatvk.to_mrp / quatvk.from_mrp: modified Rodrigues parameters (the catalog rows toMrp, fromMrp).
#include <string>

#include "bind.hpp"
#include "common/parallel.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/ops.hpp"

namespace quatvk::py_bind {

namespace {
constexpr std::size_t kSignPassParallel = std::size_t(1) << 16;  // rows: from here on the host's cores
}  // namespace

void bindMrp(py::module_& m) {
    auto call = [](const std::shared_ptr<QvkContext>& c, auto gpuFn, auto cpuFn) {
        if (c->cpu()) cpuFn();
        else gpuFn(c->gpu());
    };
    m.def(
        "to_mrp",
        [call](const py::object& q, bool scipySign, const py::object& ctx, bool checked) {
            const char* fn = "to_mrp";
            lastCall() = {};
            auto c = resolve(ctx);
            In a = input(q, fn, "q", Item::quat);
            py::array out = output(a.single, a.n, {3});
            const std::span<Vec3> o(outPtr<Vec3>(out), a.n);
            {
                NoGil nogil;
                if (!checked) checkQuats(a, fn);
                call(
                    c, [&](Context& g) { gpu::toMrp(g, a.span<Quat>(), o); },
                    [&] { cpu::toMrp<float>(a.span<Quat>(), o); });
                if (scipySign) {  // at w == 0 exactly: xyz as stored (scipy's as_mrp), not the canonical pick
                    const Quat* in = a.span<Quat>().data();
                    detail::parallelFor(a.n, kSignPassParallel, [&](std::size_t b, std::size_t e) {
                        for (std::size_t i = b; i < e; ++i) {
                            const Quat& qi = in[i];
                            if (qi.w != 0) continue;
                            const double along = double(o[i].x) * qi.x + double(o[i].y) * qi.y + double(o[i].z) * qi.z;
                            if (along < 0) o[i] = {-o[i].x, -o[i].y, -o[i].z};
                        }
                    });
                }
            }
            return out;
        },
        py::arg("q"), py::kw_only(), py::arg("scipy_sign") = false, py::arg("ctx") = py::none(),
        py::arg("_checked") = false,
        R"doc(Modified Rodrigues parameters p = axis * tan(angle / 4) of quaternions q (4,) or (N, 4): (3,) or (N, 3).

The parameters with |p| <= 1 (scipy's as_mrp), of the canonical sign (w >= 0): xyz / (1 + w) of
the unit quaternion; at 180 degrees (w = 0) |p| = 1, and of p and -p (the same rotation) the one
whose first non-zero component is positive. Raises ValueError for NaN/infinity or a zero
quaternion. float32 C-contiguous input is read in place. scipy_sign=True: at exactly 180 degrees
(w == 0) the sign of xyz as stored (scipy's as_mrp) instead of the canonical pick.
_checked=True (internal: quatvk.Rotation's own quaternions, already checked) skips the value scan.)doc");
    m.def(
        "from_mrp",
        [call](const py::object& p, bool scipySign, const py::object& ctx) {
            const char* fn = "from_mrp";
            lastCall() = {};
            auto c = resolve(ctx);
            In a = input(p, fn, "mrp", Item::vec3);
            py::array out = output(a.single, a.n, {4});
            const std::span<Quat> o(outPtr<Quat>(out), a.n);
            {
                NoGil nogil;
                checkFinite(a, fn);
                call(
                    c, [&](Context& g) { gpu::fromMrp(g, a.span<Vec3>(), o); },
                    [&] { cpu::fromMrp<float>(a.span<Vec3>(), o); });
                if (scipySign) {  // xyz along p (w < 0 beyond 180 degrees), as scipy's from_mrp
                    const Vec3* in = a.span<Vec3>().data();
                    detail::parallelFor(a.n, kSignPassParallel, [&](std::size_t b, std::size_t e) {
                        for (std::size_t i = b; i < e; ++i) {
                            const Vec3& pi = in[i];
                            const double along = double(o[i].x) * pi.x + double(o[i].y) * pi.y + double(o[i].z) * pi.z;
                            const double pp = double(pi.x) * pi.x + double(pi.y) * pi.y + double(pi.z) * pi.z;
                            // xyz of a huge |p| may round to 0: then scipy's w = -1
                            if (along < 0 || (along == 0 && pp > 1)) o[i] = {-o[i].x, -o[i].y, -o[i].z, -o[i].w};
                        }
                    });
                }
            }
            return out;
        },
        py::arg("mrp"), py::kw_only(), py::arg("scipy_sign") = false, py::arg("ctx") = py::none(),
        R"doc(Quaternions (w >= 0) of modified Rodrigues parameters mrp (3,) or (N, 3): (4,) or (N, 4).

(2p, 1 - |p|^2) / (1 + |p|^2) (scipy's from_mrp), then the canonical sign. Any finite p: |p| > 1
is a rotation beyond 180 degrees (scipy's from_mrp then gives w < 0; quatvk.Rotation.from_mrp
keeps scipy's sign). Raises ValueError for NaN or infinity, naming the row. float32 C-contiguous
input is read in place. scipy_sign=True: scipy's sign instead (xyz along p: w < 0 for |p| > 1).)doc");
}

}  // namespace quatvk::py_bind
