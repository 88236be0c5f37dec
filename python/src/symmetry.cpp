// Reduction of rotations by symmetry (quatvk/symmetry.hpp): reduce_rotations, the batched call
// behind quatvk.Rotation.reduce.
#include <pybind11/stl.h>

#include <cstdint>
#include <vector>

#include "bind.hpp"
#include "quatvk/symmetry.hpp"

namespace quatvk::py_bind {

void bindSymmetry(py::module_& m) {
    m.def(
        "reduce_rotations",
        [](const py::object& p, const py::object& left, const py::object& right, const py::object& ctx, bool checked) {
            const std::string fn = "reduce_rotations";
            lastCall() = {};
            auto c = resolve(ctx);
            In a = input(p, fn, "p", Item::quat);
            In l = input(left, fn, "left", Item::quat);
            In r = input(right, fn, "right", Item::quat);
            for (const In* s : {&l, &r})
                if (s->n == 0)
                    throw InvalidArgument(fn + ": " + s->name +
                                          " is empty: at least one rotation is needed (the identity for none)");
            if (l.n > kReduceMaxPairs / r.n)
                throw InvalidArgument(fn + ": left x right has " + std::to_string(l.n) + " x " + std::to_string(r.n) +
                                      " pairs, more than " + std::to_string(kReduceMaxPairs));
            py::array q = output(a.single, a.n, {4});
            std::vector<std::uint32_t> li(a.n), ri(a.n);
            {
                NoGil nogil;
                if (!checked) checkQuats(a, fn);
                checkQuats(l, fn);
                checkQuats(r, fn);
                std::span<Quat> out(outPtr<Quat>(q), a.n);
                if (c->cpu()) cpu::reduceRotations<float>(a.span<Quat>(), l.span<Quat>(), r.span<Quat>(), out, li, ri);
                else gpu::reduceRotations(c->gpu(), a.span<Quat>(), l.span<Quat>(), r.span<Quat>(), out, li, ri);
            }
            std::vector<py::ssize_t> shape;
            if (!a.single) shape.push_back(py::ssize_t(a.n));
            py::array_t<std::int64_t> lo(shape), ro(shape);
            std::int64_t *pl = lo.mutable_data(), *pr = ro.mutable_data();
            for (std::size_t i = 0; i < a.n; ++i) pl[i] = li[i], pr[i] = ri[i];
            return py::make_tuple(q, lo, ro);
        },
        py::arg("p"), py::arg("left"), py::arg("right"), py::kw_only(), py::arg("ctx") = py::none(),
        py::arg("_checked") = false,
        R"doc(Reduction of rotations by symmetry (scipy's Rotation.reduce, batched): for each p, the pair
(left[i], right[j]) maximising |w| of left[i] * p * right[j] (Hamilton product; all normalised first).

p: (4,) or (N, 4); left, right: (4,) or (M, 4), at least one each (pass the identity for none),
at most 2^20 pairs. Returns (q, i, j): q the canonical (w >= 0) unit quaternions of the products,
float32 (4,) or (N, 4); i, j the indices, int64 () or (N,). Ties: the first pair in l-major order
(i * len(right) + j) whose |w| is within 2e-6 of the largest. Raises ValueError for shapes, empty
left or right, NaN, infinite or zero quaternions. _checked=True (internal: p is quatvk.Rotation's own
quaternions, already checked) skips the value scan of p.)doc");
}

}  // namespace quatvk::py_bind
