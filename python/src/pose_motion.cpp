// quatvk.pose_sclerp, pose_pow, pose_mean: screw motion and the rigid mean (quatvk/pose_motion.hpp).
// Poses (7,) or (N, 7) of any float dtype (float32 C-contiguous read in place), t a number or (N,);
// float32 results. Non-finite values and zero quaternions raise ValueError naming the row.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "bind.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/pose_motion.hpp"

namespace quatvk::py_bind {

namespace {

/// A float32 C-contiguous view of poses (7,) or (N, 7).
struct Poses {
    py::array arr;
    const Pose* ptr = nullptr;
    std::size_t n = 0;
    bool single = false;
    std::span<const Pose> span() const { return {ptr, n}; }
};

Poses poses(const py::object& obj, const std::string& fn, const std::string& name) {
    Poses r;
    r.arr = convertArray(obj, py::dtype::of<float>(), fn, name);
    const auto nd = r.arr.ndim();
    if (!((nd == 1 || nd == 2) && r.arr.shape(nd - 1) == 7)) {
        std::string s = "(";
        for (py::ssize_t d = 0; d < nd; ++d) s += (d ? ", " : "") + std::to_string(r.arr.shape(d));
        throw InvalidArgument(fn + ": " + name + " must have shape (7,) or (N, 7), got " + s + (nd == 1 ? ",)" : ")"));
    }
    r.single = nd == 1;
    r.n = r.single ? 1 : std::size_t(r.arr.shape(0));
    r.ptr = static_cast<const Pose*>(r.arr.data());
    lastCall().pointers.push_back(reinterpret_cast<std::uintptr_t>(r.ptr));
    return r;
}

/// Every value finite and a non-zero quaternion (ValueError naming the row).
void checkPoses(const Poses& p, const std::string& fn, const std::string& name) {
    for (std::size_t i = 0; i < p.n; ++i) {
        const float* f = &p.ptr[i].q.x;
        bool finite = true, zero = f[0] == 0 && f[1] == 0 && f[2] == 0 && f[3] == 0;
        for (int c = 0; c < 7; ++c) finite = finite && std::isfinite(f[c]);
        if (finite && !zero) continue;
        std::string row = "[";
        char b[32];
        for (int c = 0; c < 7; ++c) {
            std::snprintf(b, sizeof b, "%s%.9g", c ? ", " : "", double(f[c]));
            row += b;
        }
        throw InvalidArgument(
            fn + ": " + (p.single ? name : name + "[" + std::to_string(i) + "]") + " = " + row + "]" +
            (finite ? ": the quaternion (x, y, z, w) is zero; it is not a rotation" : " has a non-finite value"));
    }
}

/// The library's InvalidArgument ("quatvk::op: t[2] ...") as "fn: t[2] ...".
template <class F> void relabel(const std::string& fn, F&& f) {
    try {
        f();
    } catch (const InvalidArgument& e) {
        std::string m = e.what();
        const auto k = m.find(": ");
        throw InvalidArgument(fn + ": " + (k == std::string::npos ? m : m.substr(k + 2)));
    }
}

std::size_t sizeOf(const std::string& fn, std::initializer_list<std::pair<const char*, std::size_t>> args) {
    std::size_t n = 1;
    for (auto [name, k] : args)
        if (k != 1) {
            if (n != 1 && k != n)
                throw InvalidArgument(fn + ": " + name + " has " + std::to_string(k) + " items, expected " +
                                      std::to_string(n) + " or one");
            n = k;
        }
    for (auto [name, k] : args)
        if (k != 1 && k != n) throw InvalidArgument(fn + ": " + name + " has " + std::to_string(k) + " items");
    return n;
}

}  // namespace

void bindPoseMotion(py::module_& m) {
    auto kw = [] { return py::arg("ctx") = py::none(); };

    m.def(
        "pose_sclerp",
        [](const py::object& a, const py::object& b, const py::object& t, const py::object& ctx) {
            const char* fn = "pose_sclerp";
            lastCall() = {};
            auto c = resolve(ctx);
            Poses pa = poses(a, fn, "a"), pb = poses(b, fn, "b");
            In tt = input(t, fn, "t", Item::scalar);
            const std::size_t n = sizeOf(fn, {{"a", pa.n}, {"b", pb.n}, {"t", tt.n}});
            py::array out = output(pa.single && pb.single && tt.single, n, {7});
            {
                NoGil nogil;
                checkPoses(pa, fn, "a");
                checkPoses(pb, fn, "b");
                std::span<Pose> o(outPtr<Pose>(out), n);
                relabel(fn, [&] {
                    if (c->cpu()) cpu::poseSclerp<float>(pa.span(), pb.span(), tt.span<float>(), o);
                    else gpu::poseSclerp(c->gpu(), pa.span(), pb.span(), tt.span<float>(), o);
                });
            }
            return out;
        },
        py::arg("a"), py::arg("b"), py::arg("t"), py::kw_only(), kw(),
        R"doc(Screw linear interpolation a o (a^-1 o b)^t of poses (7,) or (N, 7) (x, y, z, w, tx, ty, tz), t a
number or (N,); a, b and t each one item or N. The power is scipy's RigidTransform power (exp(t log),
the relative rotation's angle in [0, pi]: the shortest way, q and -q alike). t = 0 gives a, t = 1 gives
b (float32 rounding); t outside [0, 1] extrapolates the screw; |t| <= 65536 and finite, else
ValueError naming the index. Returns float32 poses, unit quaternions with w >= 0. NaN/infinity or a
zero quaternion raise ValueError naming the row.)doc");

    m.def(
        "pose_pow",
        [](const py::object& pose, const py::object& t, const py::object& ctx) {
            const char* fn = "pose_pow";
            lastCall() = {};
            auto c = resolve(ctx);
            Poses p = poses(pose, fn, "pose");
            In tt = input(t, fn, "t", Item::scalar);
            const std::size_t n = sizeOf(fn, {{"pose", p.n}, {"t", tt.n}});
            py::array out = output(p.single && tt.single, n, {7});
            {
                NoGil nogil;
                checkPoses(p, fn, "pose");
                std::span<Pose> o(outPtr<Pose>(out), n);
                relabel(fn, [&] {
                    if (c->cpu()) cpu::posePow<float>(p.span(), tt.span<float>(), o);
                    else gpu::posePow(c->gpu(), p.span(), tt.span<float>(), o);
                });
            }
            return out;
        },
        py::arg("pose"), py::arg("t"), py::kw_only(), kw(),
        R"doc(Fractional powers T^t of poses (7,) or (N, 7), t a number or (N,): from_exp_coords(t *
as_exp_coords(T)) as scipy's RigidTransform ** t (= pose_sclerp(identity, T, t)). Limits as pose_sclerp.)doc");

    m.def(
        "pose_mean",
        [](const py::object& pose, const py::object& weights, const py::object& ctx) {
            const char* fn = "pose_mean";
            lastCall() = {};
            auto c = resolve(ctx);
            Poses p = poses(pose, fn, "pose");
            if (p.single) throw InvalidArgument("pose_mean: pose must have shape (N, 7)");
            In w;
            if (!weights.is_none()) {
                w = input(weights, fn, "weights", Item::scalar);
                if (w.single || w.n != p.n)
                    throw InvalidArgument("pose_mean: weights must have shape (" + std::to_string(p.n) + ",)");
            }
            PoseMeanResult r;
            {
                NoGil nogil;
                checkPoses(p, fn, "pose");
                if (w.ptr) checkWeights(w, fn);
                const std::span<const float> ws = w.ptr ? w.span<float>() : std::span<const float>();
                r = c->cpu() ? cpu::poseMean<float>(p.span(), ws) : gpu::poseMean(c->gpu(), p.span(), ws);
            }
            py::array_t<double> out(7);
            double* o = out.mutable_data();
            const double v[7] = {r.pose.q.x, r.pose.q.y, r.pose.q.z, r.pose.q.w, r.pose.t.x, r.pose.t.y, r.pose.t.z};
            for (int k = 0; k < 7; ++k) o[k] = v[k];
            py::dict d;
            d["pose"] = out;
            d["eigenvalues"] = py::array_t<double>(4, r.rotation.eigenvalues);
            d["weight"] = r.rotation.weight;
            d["flags"] = r.rotation.flags;
            return d;
        },
        py::arg("pose"), py::arg("weights") = py::none(), py::kw_only(), kw(),
        R"doc(The weighted mean of poses (N, 7), scipy's RigidTransform.mean: the rotation Markley's mean (as
quatvk.mean: w >= 0, q and -q alike), the translation sum(w t) / sum(w) in double. weights: None or
(N,), finite and >= 0. Returns a dict: pose (7,) float64, eigenvalues (4,) and weight of the
rotation mean, flags (AlignResult's bits; a flagged bad weight or no pose: the identity).)doc");
}

}  // namespace quatvk::py_bind
