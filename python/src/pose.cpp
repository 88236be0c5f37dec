// quatvk.pose_*: rigid transforms (quatvk/pose.hpp; the catalog rows poseApply .. poseFromDualQuat).
// Arrays of any float dtype (float32 C-contiguous read in place), items (7,) poses, (3,) points,
// (4, 4) matrices, (6,) exponential coordinates, (8,) dual quaternions, one item or (N, ...); the
// results are float32. Non-finite values and zero quaternions raise ValueError naming the row.
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "bind.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/pose.hpp"

namespace quatvk::py_bind {

namespace {

/// A float32 C-contiguous view of `obj` with items of shape `item`: (item) or (N, item).
struct Rows {
    py::array arr;
    const float* ptr = nullptr;
    std::size_t n = 0;
    bool single = false;
    std::size_t width = 0;
    template <class T> std::span<const T> span() const { return {reinterpret_cast<const T*>(ptr), n}; }
};

std::string shapeOf(const py::array& a) {
    std::string s = "(";
    for (py::ssize_t d = 0; d < a.ndim(); ++d) s += (d ? ", " : "") + std::to_string(a.shape(d));
    return s + (a.ndim() == 1 ? ",)" : ")");
}

Rows rows(const py::object& obj, const std::string& fn, const std::string& name, std::vector<py::ssize_t> item) {
    Rows r;
    r.arr = convertArray(obj, py::dtype::of<float>(), fn, name);
    const auto nd = std::size_t(r.arr.ndim());
    bool ok = nd == item.size() || nd == item.size() + 1;
    for (std::size_t k = 0; ok && k < item.size(); ++k) ok = r.arr.shape(py::ssize_t(nd - item.size() + k)) == item[k];
    if (!ok) {
        std::string want = "(";
        for (std::size_t k = 0; k < item.size(); ++k) want += (k ? ", " : "") + std::to_string(item[k]);
        want += item.size() == 1 ? ",)" : ")";
        throw InvalidArgument(fn + ": " + name + " must have shape " + want + " or (N, " + want.substr(1) + ", got " +
                              shapeOf(r.arr));
    }
    r.single = nd == item.size();
    r.n = r.single ? 1 : std::size_t(r.arr.shape(0));
    r.width = 1;
    for (auto d : item) r.width *= std::size_t(d);
    r.ptr = static_cast<const float*>(r.arr.data());
    lastCall().pointers.push_back(reinterpret_cast<std::uintptr_t>(r.ptr));
    return r;
}

std::string rowText(const float* f, std::size_t w) {
    std::string s = "[";
    char b[32];
    for (std::size_t c = 0; c < w; ++c) {
        std::snprintf(b, sizeof b, "%s%.9g", c ? ", " : "", double(f[c]));
        s += b;
    }
    return s + "]";
}
std::string where(const Rows& r, const std::string& name, std::size_t i) {
    return r.single ? name : name + "[" + std::to_string(i) + "]";
}

/// Every value finite; for poses (quat = true) also a non-zero quaternion. ValueError names the row.
void checkRows(const Rows& r, const std::string& fn, const std::string& name, bool quat) {
    for (std::size_t i = 0; i < r.n; ++i) {
        const float* f = r.ptr + r.width * i;
        for (std::size_t c = 0; c < r.width; ++c)
            if (!std::isfinite(f[c]))
                throw InvalidArgument(fn + ": " + where(r, name, i) + " = " + rowText(f, r.width) +
                                      " has a non-finite value");
        if (quat && f[0] == 0 && f[1] == 0 && f[2] == 0 && f[3] == 0)
            throw InvalidArgument(fn + ": " + where(r, name, i) + " = " + rowText(f, r.width) +
                                  ": the quaternion (x, y, z, w) is zero; it is not a rotation");
    }
}

/// The library's InvalidArgument ("quatvk::op: `m[2]` ...") as "fn: m[2] ..." (the Python names).
template <class F> void relabel(const std::string& fn, F&& f) {
    try {
        f();
    } catch (const InvalidArgument& e) {
        std::string m = e.what();
        const auto k = m.find(": ");
        m = k == std::string::npos ? m : m.substr(k + 2);
        std::string clean;
        for (char ch : m)
            if (ch != '`') clean += ch;
        throw InvalidArgument(fn + ": " + clean);
    }
}

/// Broadcast of two inputs with N or one items.
std::size_t pair(const std::string& fn, const Rows& a, const char* an, const Rows& b, const char* bn) {
    if (a.n == b.n || a.n == 1) return b.n;
    if (b.n == 1) return a.n;
    throw InvalidArgument(fn + ": " + an + " has " + std::to_string(a.n) + " items and " + bn + " has " +
                          std::to_string(b.n) + "; expected the same number or one");
}

/// Swaps scalar-first and scalar-last order of both quaternions of each 8-value row, in place.
void swapDual(float* f, std::size_t n, bool toScalarLast) {
    for (std::size_t i = 0; i < 2 * n; ++i) {
        float* q = f + 4 * i;
        const float a = q[0], b = q[1], c = q[2], d = q[3];
        if (toScalarLast) q[0] = b, q[1] = c, q[2] = d, q[3] = a;  // w x y z -> x y z w
        else q[0] = d, q[1] = a, q[2] = b, q[3] = c;               // x y z w -> w x y z
    }
}

#define QVK_POSE_CALL(c, fn, ...)                              \
    do {                                                       \
        if ((c)->cpu()) ::quatvk::cpu::fn<float>(__VA_ARGS__); \
        else ::quatvk::gpu::fn((c)->gpu(), __VA_ARGS__);       \
    } while (0)

const char* kPoseNote = R"doc(

A pose is (x, y, z, w, tx, ty, tz): the rotation's quaternion (scalar last; used as q/|q|) and the
translation; it maps p to R p + t. Any float dtype (float32 C-contiguous input is read in place);
float32 results. NaN/infinity or a zero quaternion raise ValueError naming the row.)doc";

}  // namespace

void bindPose(py::module_& m) {
    auto kw = [] { return py::arg("ctx") = py::none(); };

    auto apply = [](const char* fn, bool inverse) {
        return [fn, inverse](const py::object& pose, const py::object& points, const py::object& ctx) {
            lastCall() = {};
            auto c = resolve(ctx);
            Rows a = rows(pose, fn, "pose", {7}), p = rows(points, fn, "points", {3});
            const std::size_t n = pair(fn, a, "pose", p, "points");
            if (p.n != n)
                throw InvalidArgument(std::string(fn) + ": one point for " + std::to_string(a.n) +
                                      " poses; give a point per pose");
            py::array out = output(a.single && p.single, n, {3});
            {
                NoGil nogil;
                checkRows(a, fn, "pose", true);
                checkRows(p, fn, "points", false);
                std::span<Vec3> o(outPtr<Vec3>(out), n);
                if (inverse) QVK_POSE_CALL(c, poseApplyInverse, a.span<Pose>(), p.span<Vec3>(), o);
                else QVK_POSE_CALL(c, poseApply, a.span<Pose>(), p.span<Vec3>(), o);
            }
            return out;
        };
    };
    m.def("pose_apply", apply("pose_apply", false), py::arg("pose"), py::arg("points"), py::kw_only(), kw(),
          (std::string("Points (3,) or (N, 3) mapped by poses (7,) or (N, 7): R p + t (one pose for all points, or "
                       "one per point).") +
           kPoseNote)
              .c_str());
    m.def("pose_apply_inverse", apply("pose_apply_inverse", true), py::arg("pose"), py::arg("points"), py::kw_only(),
          kw(),
          (std::string("Points mapped by the inverse transforms: R^T (p - t); shapes as pose_apply.") + kPoseNote)
              .c_str());

    m.def(
        "pose_compose",
        [](const py::object& a, const py::object& b, const py::object& ctx) {
            const char* fn = "pose_compose";
            lastCall() = {};
            auto c = resolve(ctx);
            Rows pa = rows(a, fn, "a", {7}), pb = rows(b, fn, "b", {7});
            const std::size_t n = pair(fn, pa, "a", pb, "b");
            py::array out = output(pa.single && pb.single, n, {7});
            {
                NoGil nogil;
                checkRows(pa, fn, "a", true);
                checkRows(pb, fn, "b", true);
                QVK_POSE_CALL(c, poseCompose, pa.span<Pose>(), pb.span<Pose>(), std::span<Pose>(outPtr<Pose>(out), n));
            }
            return out;
        },
        py::arg("a"), py::arg("b"), py::kw_only(), kw(),
        (std::string("a o b (b first, then a): q = qa qb (not normalised), t = ta + Ra tb; a, b (7,) or (N, 7), "
                     "either may be one pose.") +
         kPoseNote)
            .c_str());

    // One input, one output: (name, input item, output item, input name, quaternion check).
    auto unary = [](const char* fn, const char* argName, std::vector<py::ssize_t> inItem,
                    std::vector<py::ssize_t> outItem, bool poseIn, auto call) {
        return [=](const py::object& x, const py::object& ctx) {
            lastCall() = {};
            auto c = resolve(ctx);
            Rows r = rows(x, fn, argName, inItem);
            py::array out = output(r.single, r.n, outItem);
            {
                NoGil nogil;
                checkRows(r, fn, argName, poseIn);
                relabel(fn, [&] { call(c, r, out); });
            }
            return out;
        };
    };
    using C = std::shared_ptr<QvkContext>;
    m.def("pose_inverse",
          unary("pose_inverse", "pose", {7}, {7}, true,
                [](const C& c, const Rows& r, py::array& o) {
                    QVK_POSE_CALL(c, poseInverse, r.span<Pose>(), std::span<Pose>(outPtr<Pose>(o), r.n));
                }),
          py::arg("pose"), py::kw_only(), kw(),
          (std::string("The inverse transforms (conj(q), -R^T t) of poses (7,) or (N, 7).") + kPoseNote).c_str());
    m.def("pose_to_matrix4",
          unary("pose_to_matrix4", "pose", {7}, {4, 4}, true,
                [](const C& c, const Rows& r, py::array& o) {
                    QVK_POSE_CALL(c, poseToMatrix4, r.span<Pose>(), std::span<Mat4>(outPtr<Mat4>(o), r.n));
                }),
          py::arg("pose"), py::kw_only(), kw(),
          (std::string("Homogeneous matrices [R t; 0 0 0 1] (4, 4) or (N, 4, 4) of poses.") + kPoseNote).c_str());
    m.def("pose_from_matrix4",
          unary("pose_from_matrix4", "matrix", {4, 4}, {7}, false,
                [](const C& c, const Rows& r, py::array& o) {
                    QVK_POSE_CALL(c, poseFromMatrix4, r.span<Mat4>(), std::span<Pose>(outPtr<Pose>(o), r.n));
                }),
          py::arg("matrix"), py::kw_only(), kw(),
          R"doc(Poses (7,) or (N, 7) of homogeneous matrices (4, 4) or (N, 4, 4), row-major, column vectors.

The rotation of the 3x3 part as scipy's from_matrix gives it (the quaternion formula, normalised;
w >= 0), the translation column as it is. ValueError naming the row for a non-finite entry, a last
row other than exactly (0, 0, 0, 1), or a 3x3 part with determinant <= 0.)doc");
    m.def("pose_to_exp_coords",
          unary("pose_to_exp_coords", "pose", {7}, {6}, true,
                [](const C& c, const Rows& r, py::array& o) {
                    QVK_POSE_CALL(c, poseToExpCoords, r.span<Pose>(), std::span<ExpCoords>(outPtr<ExpCoords>(o), r.n));
                }),
          py::arg("pose"), py::kw_only(), kw(),
          (std::string("Exponential coordinates (6,) or (N, 6) of poses, as scipy's RigidTransform.as_exp_coords: the "
                       "rotation vector (angle in [0, pi]), then J_l(rotvec)^-1 t.") +
           kPoseNote)
              .c_str());
    m.def("pose_from_exp_coords",
          unary("pose_from_exp_coords", "exp_coords", {6}, {7}, false,
                [](const C& c, const Rows& r, py::array& o) {
                    QVK_POSE_CALL(c, poseFromExpCoords, r.span<ExpCoords>(), std::span<Pose>(outPtr<Pose>(o), r.n));
                }),
          py::arg("exp_coords"), py::kw_only(), kw(),
          R"doc(Poses (7,) or (N, 7) of exponential coordinates (6,) or (N, 6) (scipy's from_exp_coords): q of
the rotation vector (w >= 0; any angle), t = J_l(rotvec) v.)doc");

    auto toDual = [](const py::object& pose, bool scalarFirst, const py::object& ctx) {
        const char* fn = "pose_to_dual_quat";
        lastCall() = {};
        auto c = resolve(ctx);
        Rows r = rows(pose, fn, "pose", {7});
        py::array out = output(r.single, r.n, {8});
        {
            NoGil nogil;
            checkRows(r, fn, "pose", true);
            QVK_POSE_CALL(c, poseToDualQuat, r.span<Pose>(), std::span<DualQuat>(outPtr<DualQuat>(out), r.n));
            if (scalarFirst) swapDual(outPtr<float>(out), r.n, false);
        }
        return out;
    };
    m.def("pose_to_dual_quat", toDual, py::arg("pose"), py::arg("scalar_first") = false, py::kw_only(), kw(),
          (std::string("Unit dual quaternions (8,) or (N, 8) of poses: the real part q/|q| with w >= 0, then the dual "
                       "part 1/2 (t, 0) q, each x, y, z, w (scalar_first=True: w, x, y, z).") +
           kPoseNote)
              .c_str());
    auto fromDual = [](const py::object& dq, bool scalarFirst, const py::object& ctx) {
        const char* fn = "pose_from_dual_quat";
        lastCall() = {};
        auto c = resolve(ctx);
        Rows r = rows(dq, fn, "dual_quat", {8});
        py::array out = output(r.single, r.n, {7});
        std::vector<DualQuat> swapped;
        {
            NoGil nogil;
            checkRows(r, fn, "dual_quat", false);
            std::span<const DualQuat> in = r.span<DualQuat>();
            if (scalarFirst) {
                swapped.assign(in.begin(), in.end());
                swapDual(reinterpret_cast<float*>(swapped.data()), r.n, true);
                in = swapped;
            }
            relabel(fn, [&] { QVK_POSE_CALL(c, poseFromDualQuat, in, std::span<Pose>(outPtr<Pose>(out), r.n)); });
        }
        return out;
    };
    m.def("pose_from_dual_quat", fromDual, py::arg("dual_quat"), py::arg("scalar_first") = false, py::kw_only(), kw(),
          R"doc(Poses (7,) or (N, 7) of dual quaternions (8,) or (N, 8) of any scale (real part, then dual part;
x, y, z, w each, or w, x, y, z with scalar_first=True): q = r/|r| with w >= 0, t = 2 vec(d conj(r)) / |r|^2.
(r, d) and (-r, -d) give the same pose. ValueError naming the row for a zero real part or a
non-finite value.)doc");
}

#undef QVK_POSE_CALL

}  // namespace quatvk::py_bind
