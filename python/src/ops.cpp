// Element-wise operations, conversions and SLERP/NLERP (keyframe tracks: tracks.cpp). Each function: inputs as
// spans (in place for float32 C-contiguous arrays), the value checks and the library call without
// the GIL, one fresh float32 output array written by the library.
#include <pybind11/stl.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "bind.hpp"
#include "catalog/catalog.hpp"
#include "quatvk/any_matrix.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/slerp.hpp"

namespace quatvk::py_bind {

namespace {

/// One library call on the GPU (quatvk::gpu, Context first) or the CPU reference (quatvk::cpu<float>).
#define QVK_CALL(c, fn, ...)                                   \
    do {                                                       \
        if ((c)->cpu()) ::quatvk::cpu::fn<float>(__VA_ARGS__); \
        else ::quatvk::gpu::fn((c)->gpu(), __VA_ARGS__);       \
    } while (0)

void begin() { lastCall() = {}; }

/// The float32 results of finite inputs are finite or an error: a row with a NaN or an infinity
/// (only a result beyond float32's 3.4e38 can give one: the inputs were checked) is evaluated again
/// in double on the host (the CPU reference); where that, rounded, fits float32 (the device's
/// float32 intermediates overflowed, not the result) it replaces the row, else OverflowError names
/// the row and its inputs. The GPU and the CPU reference refuse the same rows. The scan is one pass
/// over the output; the rows are looked at only where it finds one.
template <class R, int N> bool finiteRow(const R& r) {
    const float* f = &r.x;
    bool ok = true;
    for (int c = 0; c < N; ++c) ok = ok && std::isfinite(f[c]);
    return ok;
}

template <int N> std::string row(const float* f) {
    std::string s = "[";
    char b[32];
    for (int c = 0; c < N; ++c) {
        std::snprintf(b, sizeof b, "%s%.9g", c ? ", " : "", double(f[c]));
        s += b;
    }
    return s + "]";
}

/// One pass over rows of N floats: whether some value is NaN or infinite (exponent bits all
/// ones), and whether some row has every value zero or subnormal (exponent bits all zero).
struct RowScan {
    bool nonFinite = false, tinyRow = false;
};
template <int N> RowScan scanRows(const float* f, std::size_t rows) {
    RowScan s;
    for (std::size_t r = 0; r < rows; ++r) {
        std::uint32_t any = 0;
        for (int c = 0; c < N; ++c) {
            std::uint32_t u;
            std::memcpy(&u, f + N * r + c, 4);
            u &= 0x7f800000u;
            any |= u;
            s.nonFinite |= u == 0x7f800000u;
        }
        s.tinyRow |= any == 0;
    }
    return s;
}

/// Products of finite, non-zero inputs: beyond float32 (OverflowError unless double fits, see
/// above) or below its normal range, zero or subnormal in every component (|a| |b| < ~1.2e-38:
/// no digits or only some left; ValueError naming the row, as the quatvk tool refuses them).
void checkProducts(const char* fn, const In& ia, const In& ib, std::span<Quat> out) {
    const RowScan scan = scanRows<4>(&out.data()->x, out.size());
    if (scan.tinyRow) {
        for (std::size_t i = 0; i < out.size(); ++i) {
            if (!scanRows<4>(&out[i].x, 1).tinyRow) continue;
            const Quat& a = ia.at<Quat>(ia.n == 1 ? 0 : i);
            const Quat& b = ib.at<Quat>(ib.n == 1 ? 0 : i);
            throw InvalidArgument(std::string(fn) + ": row " + std::to_string(i) +
                                  ": the product of a = " + row<4>(&a.x) + " and b = " + row<4>(&b.x) +
                                  " underflows float32 (|a| |b| below 1.2e-38); " + "normalise the inputs");
        }
    }
    if (!scan.nonFinite) return;
    for (std::size_t i = 0; i < out.size(); ++i) {
        if (finiteRow<Quat, 4>(out[i])) continue;
        const Quat& a = ia.at<Quat>(ia.n == 1 ? 0 : i);
        const Quat& b = ib.at<Quat>(ib.n == 1 ? 0 : i);
        const Quatd ad{a.x, a.y, a.z, a.w}, bd{b.x, b.y, b.z, b.w};
        Quatd pd;
        cpu::multiply<double>({&ad, 1}, {&bd, 1}, {&pd, 1});
        const Quat p{float(pd.x), float(pd.y), float(pd.z), float(pd.w)};
        if (finiteRow<Quat, 4>(p)) {
            out[i] = p;
            continue;
        }
        throw std::overflow_error(std::string(fn) + ": row " + std::to_string(i) +
                                  ": the product of a = " + row<4>(&a.x) + " and b = " + row<4>(&b.x) +
                                  " overflows float32 (|a| |b| beyond 3.4e38)");
    }
}

void checkRotated(const char* fn, const In& iq, std::span<const Vec3> p, std::span<Vec3> out) {
    if (!scanRows<3>(&out.data()->x, out.size()).nonFinite) return;
    for (std::size_t i = 0; i < out.size(); ++i) {
        if (finiteRow<Vec3, 3>(out[i])) continue;
        const Quat& q = iq.at<Quat>(iq.n == 1 ? 0 : i);
        const Quatd qd{q.x, q.y, q.z, q.w};
        const Vec3d pd{p[i].x, p[i].y, p[i].z};
        Vec3d rd;
        cpu::rotate<double>({&qd, 1}, {&pd, 1}, {&rd, 1});
        const Vec3 r{float(rd.x), float(rd.y), float(rd.z)};
        if (finiteRow<Vec3, 3>(r)) {
            out[i] = r;
            continue;
        }
        throw std::overflow_error(std::string(fn) + ": row " + std::to_string(i) +
                                  ": the rotated point of q = " + row<4>(&q.x) + " and point " + row<3>(&p[i].x) +
                                  " overflows float32 (a coordinate beyond 3.4e38)");
    }
}

constexpr double kDeg = std::numbers::pi / 180.0;

/// A float32 copy of `in` in radians, from degrees: every value reduced modulo 360 in double and
/// scaled (Euler angles), or each row's length (rotation vectors): quatvk::radiansFromDegrees,
/// rotvecRadiansFromDegrees. 100000.5 degrees gives its rotation within float32 rounding (the
/// plain float(x * pi / 180) was 1.3e-5 rad off).
In toRadians(const In& in, bool rotvec) {
    py::array_t<float> a(std::vector<py::ssize_t>(in.arr.shape(), in.arr.shape() + in.arr.ndim()));
    const float* s = static_cast<const float*>(in.ptr);
    float* d = a.mutable_data();
    if (rotvec) {
        for (py::ssize_t i = 0; i + 2 < in.arr.size(); i += 3) {
            const Vec3 v = rotvecRadiansFromDegrees(s[i], s[i + 1], s[i + 2]);
            d[i] = v.x, d[i + 1] = v.y, d[i + 2] = v.z;
        }
    } else {
        for (py::ssize_t i = 0; i < in.arr.size(); ++i) d[i] = radiansFromDegrees(s[i]);
    }
    In r = in;
    r.arr = a;
    r.ptr = a.data();
    r.finite = false;  // checked again on the converted values
    lastCall().converted++;
    lastCall().pointers.back() = reinterpret_cast<std::uintptr_t>(r.ptr);
    return r;
}

using Unary = void (*)(const std::shared_ptr<QvkContext>&, std::span<const Quat>, std::span<Quat>);

py::array quatUnary(const char* fn, const py::object& q, const py::object& ctx, Unary op) {
    begin();
    auto c = resolve(ctx);
    In a = input(q, fn, "q", Item::quat);
    py::array out = output(a.single, a.n, {4});
    Quat* o = outPtr<Quat>(out);
    {
        NoGil nogil;
        checkQuats(a, fn);
        op(c, a.span<Quat>(), {o, a.n});
    }
    return out;
}

const char* kQuatNote =
    "\n\nq: (4,) or (N, 4) quaternions x, y, z, w (scalar last). float32 C-contiguous arrays are read in"
    "\nplace (no copy); any other array (float64, non-contiguous) is converted to float32 once."
    "\nReturns a new float32 array. Raises ValueError for a wrong shape, NaN/infinity or a zero quaternion.";

/// The Python function of a unary catalog row that has none of its own above: quaternions to
/// quaternions (q: (4,) or (N, 4)). A row of other item types needs its function in bindOps.
template <class In, class Out, class F> void bindUnaryRow(py::module_& m, const char* snake, const char* api, F f) {
    if (py::hasattr(m, snake)) return;
    if constexpr (std::is_same_v<In, Quat> && std::is_same_v<Out, Quat>) {
        m.def(
            snake, [snake, f](const py::object& q, const py::object& ctx) { return quatUnary(snake, q, ctx, f); },
            py::arg("q"), py::kw_only(), py::arg("ctx") = py::none(),
            (std::string("quatvk::gpu::") + api + " (quaternions in, quaternions out)." + kQuatNote).c_str());
    } else {
        throw std::logic_error(std::string("quatvk: the element-wise operation '") + snake +
                               "' has no Python function (python/src/ops.cpp)");
    }
}

}  // namespace

void bindOps(py::module_& m) {
    auto kw = [] { return py::arg("ctx") = py::none(); };

    // ELEMENTWISE = {name: item shape of the output}, one entry per row of the catalog
    // (host/src/catalog/elementwise.def); quatvk.dask builds its helpers from it. Axis-angle items
    // are 4 values (x, y, z, angle), as quatvk.dask packs to_axis_angle's (axis, angle).
    py::dict table;
    for (const catalog::Entry& e : catalog::kElementwise) {
        switch (e.out) {
            case catalog::Item::mat3: table[e.snake] = py::make_tuple(3, 3); break;
            case catalog::Item::mat4: table[e.snake] = py::make_tuple(4, 4); break;
            case catalog::Item::vec3: table[e.snake] = py::make_tuple(3); break;
            default: table[e.snake] = py::make_tuple(catalog::floats(e.out)); break;
        }
    }
    m.attr("ELEMENTWISE") = table;

    m.def(
        "normalize",
        [](const py::object& q, const py::object& ctx) {
            return quatUnary("normalize", q, ctx,
                             [](const std::shared_ptr<QvkContext>& c, std::span<const Quat> a, std::span<Quat> o) {
                                 QVK_CALL(c, normalize, a, o);
                             });
        },
        py::arg("q"), py::kw_only(), kw(), (std::string("q / |q| (the sign is kept).") + kQuatNote).c_str());
    m.def(
        "conjugate",
        [](const py::object& q, const py::object& ctx) {
            return quatUnary("conjugate", q, ctx,
                             [](const std::shared_ptr<QvkContext>& c, std::span<const Quat> a, std::span<Quat> o) {
                                 QVK_CALL(c, conjugate, a, o);
                             });
        },
        py::arg("q"), py::kw_only(), kw(), (std::string("(-x, -y, -z, w).") + kQuatNote).c_str());
    m.def(
        "inverse",
        [](const py::object& q, const py::object& ctx) {
            return quatUnary("inverse", q, ctx,
                             [](const std::shared_ptr<QvkContext>& c, std::span<const Quat> a, std::span<Quat> o) {
                                 QVK_CALL(c, inverse, a, o);
                             });
        },
        py::arg("q"), py::kw_only(), kw(), (std::string("conj(q) / |q|^2 (Hamilton).") + kQuatNote).c_str());

    m.def(
        "multiply",
        [](const py::object& a, const py::object& b, const py::object& ctx) {
            const char* fn = "multiply";
            begin();
            auto c = resolve(ctx);
            In ia = input(a, fn, "a", Item::quat), ib = input(b, fn, "b", Item::quat);
            const std::size_t n = broadcast(fn, {&ia, &ib});
            py::array out = output(ia.single && ib.single, n, {4});
            Quat* o = outPtr<Quat>(out);
            {
                NoGil nogil;
                checkQuats(ia, fn);
                checkQuats(ib, fn);
                QVK_CALL(c, multiply, ia.span<Quat>(), ib.span<Quat>(), std::span<Quat>(o, n));
                checkProducts(fn, ia, ib, std::span<Quat>(o, n));
            }
            return out;
        },
        py::arg("a"), py::arg("b"), py::kw_only(), kw(), R"doc(Hamilton products a * b (b applied first, then a).

a, b: (4,) or (N, 4), x, y, z, w; either may be a single quaternion (broadcast to the other).
The result is unbatched (4,) when both are. float32 C-contiguous inputs are read in place;
others are converted once. Raises ValueError on shapes that do not broadcast, NaN, zero norm;
OverflowError naming the row where a product exceeds float32 (|a| |b| beyond 3.4e38).)doc");

    m.def(
        "rotate",
        [](const py::object& q, const py::object& points, const py::object& ctx) {
            const char* fn = "rotate";
            begin();
            auto c = resolve(ctx);
            In iq = input(q, fn, "q", Item::quat), ip = input(points, fn, "points", Item::vec3);
            const std::size_t n = broadcast(fn, {&iq, &ip});
            py::array out = output(iq.single && ip.single, n, {3});
            Vec3* o = outPtr<Vec3>(out);
            {
                NoGil nogil;
                checkQuats(iq, fn);
                checkFinite(ip, fn);
                std::vector<Vec3> rep;  // one point for many rotations: repeated (a copy)
                std::span<const Vec3> p = ip.span<Vec3>();
                if (ip.n == 1 && n != 1) {
                    rep.assign(n, ip.at<Vec3>(0));
                    p = rep;
                }
                QVK_CALL(c, rotate, iq.span<Quat>(), p, std::span<Vec3>(o, n));
                checkRotated(fn, iq, p, std::span<Vec3>(o, n));
            }
            return out;
        },
        py::arg("q"), py::arg("points"), py::kw_only(), kw(),
        R"doc(Rotated points p' = q p q* (= R(q) p, column vectors), q normalised first.

q: (4,) or (N, 4); points: (3,) or (N, 3). One quaternion for all points, one per point, or
one point for N quaternions (that point is repeated: a copy). float32 C-contiguous inputs are
read in place, others converted once. Raises OverflowError naming the row where a rotated
coordinate exceeds float32 (3.4e38).)doc");

    m.def(
        "to_matrix",
        [](const py::object& q, const py::object& ctx) {
            const char* fn = "to_matrix";
            begin();
            auto c = resolve(ctx);
            In a = input(q, fn, "q", Item::quat);
            py::array out = output(a.single, a.n, {3, 3});
            Mat3* o = outPtr<Mat3>(out);
            {
                NoGil nogil;
                checkQuats(a, fn);
                QVK_CALL(c, toMatrix, a.span<Quat>(), std::span<Mat3>(o, a.n));
            }
            return out;
        },
        py::arg("q"), py::kw_only(), kw(),
        (std::string("Rotation matrices R(q / |q|): (3, 3) or (N, 3, 3), column vectors (p' = R p).") + kQuatNote)
            .c_str());

    m.def(
        "from_matrix",
        [](const py::object& mats, bool anyMatrix, const py::object& ctx) {
            const char* fn = "from_matrix";
            begin();
            auto c = resolve(ctx);
            In a = input(mats, fn, "matrix", Item::mat3);
            py::array out = output(a.single, a.n, {4});
            Quat* o = outPtr<Quat>(out);
            {
                NoGil nogil;
                if (anyMatrix) {
                    checkFinite(a, fn);
                    QVK_CALL(c, fromAnyMatrix, a.span<Mat3>(), std::span<Quat>(o, a.n));
                } else {
                    checkMatrices(a, fn);
                    QVK_CALL(c, fromMatrix, a.span<Mat3>(), std::span<Quat>(o, a.n));
                }
            }
            return out;
        },
        py::arg("matrix"), py::kw_only(), py::arg("any_matrix") = false, kw(),
        R"doc(Quaternions (canonical sign, w >= 0) of rotation matrices.

matrix: (3, 3) or (N, 3, 3), column vectors. Shepperd's branch on the largest of trace and
diagonal, then normalised: a slightly non-orthogonal matrix gives a nearby rotation. Raises
ValueError for NaN, det <= 0 (a reflection) or |R^T R - I| > 0.05 (not a rotation).
any_matrix=True: any finite matrix is accepted and gives scipy's rotation (scipy 1.10's
from_matrix: the first largest of m00, m11, m22 and the trace picks the formula, the result is
normalised; e.g. the zero matrix gives (1, 0, 0, 0)); only NaN or infinite entries raise.)doc");

    m.def(
        "to_rotvec",
        [](const py::object& q, bool degrees, const py::object& ctx) {
            const char* fn = "to_rotvec";
            begin();
            auto c = resolve(ctx);
            In a = input(q, fn, "q", Item::quat);
            py::array out = output(a.single, a.n, {3});
            Vec3* o = outPtr<Vec3>(out);
            {
                NoGil nogil;
                checkQuats(a, fn);
                QVK_CALL(c, toRotvec, a.span<Quat>(), std::span<Vec3>(o, a.n));
                if (degrees) scaleInPlace(out, 1 / kDeg);
            }
            return out;
        },
        py::arg("q"), py::arg("degrees") = false, py::kw_only(), kw(),
        (std::string("Rotation vectors (axis * angle, angle in [0, pi]; degrees if degrees=True): (3,) or (N, 3).") +
         kQuatNote)
            .c_str());

    m.def(
        "from_rotvec",
        [](const py::object& v, bool degrees, const py::object& ctx) {
            const char* fn = "from_rotvec";
            begin();
            auto c = resolve(ctx);
            In a = input(v, fn, "rotvec", Item::vec3);
            if (degrees) a = toRadians(a, true);
            py::array out = output(a.single, a.n, {4});
            Quat* o = outPtr<Quat>(out);
            {
                NoGil nogil;
                checkFinite(a, fn);
                QVK_CALL(c, fromRotvec, a.span<Vec3>(), std::span<Quat>(o, a.n));
            }
            return out;
        },
        py::arg("rotvec"), py::arg("degrees") = false, py::kw_only(), kw(),
        R"doc(Quaternions (w >= 0) of rotation vectors (3,) or (N, 3) (radians; degrees=True: degrees, converted in a copy).

float32 C-contiguous input is read in place (radians), others converted once.)doc");

    m.def(
        "to_axis_angle",
        [](const py::object& q, const py::object& ctx) {
            const char* fn = "to_axis_angle";
            begin();
            auto c = resolve(ctx);
            In a = input(q, fn, "q", Item::quat);
            py::array out = output(a.single, a.n, {4});
            AxisAngle* o = outPtr<AxisAngle>(out);
            {
                NoGil nogil;
                checkQuats(a, fn);
                QVK_CALL(c, toAxisAngle, a.span<Quat>(), std::span<AxisAngle>(o, a.n));
            }
            py::object ell = py::module_::import("builtins").attr("Ellipsis");
            py::object axis = out[py::make_tuple(ell, py::slice(0, 3, 1))];
            py::object angle = out[py::make_tuple(ell, py::int_(3))];
            return py::make_tuple(axis, angle);
        },
        py::arg("q"), py::kw_only(), kw(),
        (std::string("(axis, angle): unit axes (3,) or (N, 3) and angles in [0, pi] () or (N,); the identity's axis is "
                     "(1, 0, 0).\n"
                     "Both are views of one float32 (N, 4) array [x, y, z, angle] written by the library.") +
         kQuatNote)
            .c_str());

    m.def(
        "from_axis_angle",
        [](const py::object& axis, const py::object& angle, const py::object& ctx) {
            const char* fn = "from_axis_angle";
            begin();
            auto c = resolve(ctx);
            In a;
            if (angle.is_none()) {
                a = input(axis, fn, "axis_angle", Item::axisAngle);
            } else {
                In ax = input(axis, fn, "axis", Item::vec3), an = input(angle, fn, "angle", Item::scalar);
                const std::size_t n = broadcast(fn, {&ax, &an});
                py::array_t<float> packed(std::vector<py::ssize_t>{py::ssize_t(n), 4});
                float* d = packed.mutable_data();
                for (std::size_t i = 0; i < n; ++i) {
                    const float* v = &ax.at<float>(3 * (ax.n == 1 ? 0 : i));
                    d[4 * i] = v[0], d[4 * i + 1] = v[1], d[4 * i + 2] = v[2];
                    d[4 * i + 3] = an.at<float>(an.n == 1 ? 0 : i);
                }
                a.arr = packed;
                a.ptr = packed.data();
                a.n = n;
                a.single = ax.single && an.single;
                a.name = "(axis, angle)";  // messages name the pair: "(axis, angle)[i] = (x, y, z, angle)"
                lastCall().converted++;
                lastCall().pointers = {reinterpret_cast<std::uintptr_t>(a.ptr)};
            }
            py::array out = output(a.single, a.n, {4});
            Quat* o = outPtr<Quat>(out);
            {
                NoGil nogil;
                checkFinite(a, fn);
                QVK_CALL(c, fromAxisAngle, a.span<AxisAngle>(), std::span<Quat>(o, a.n));
            }
            return out;
        },
        py::arg("axis"), py::arg("angle") = py::none(), py::kw_only(), kw(),
        R"doc(Quaternions (w >= 0) of axis-angle pairs.

from_axis_angle(axis_angle): (4,) or (N, 4) rows [x, y, z, angle], read in place if float32
C-contiguous. from_axis_angle(axis, angle): axes (3,) / (N, 3) and angles () / (N,), packed
into one array (a copy). The axis need not be unit (it is normalised); a zero axis gives the
identity. Angles in radians.)doc");

    m.def(
        "to_euler",
        [](const py::object& q, const std::string& seq, bool degrees, const py::object& ctx) {
            const char* fn = "to_euler";
            begin();
            auto c = resolve(ctx);
            const EulerSeq s = seqArg(fn, seq);
            In a = input(q, fn, "q", Item::quat);
            py::array out = output(a.single, a.n, {3});
            py::array_t<bool> gimbal = gimbalOutput(a);
            Vec3* o = outPtr<Vec3>(out);
            auto* g = reinterpret_cast<std::uint8_t*>(gimbal.mutable_data());
            {
                NoGil nogil;
                checkQuats(a, fn);
                QVK_CALL(c, toEuler, a.span<Quat>(), s, std::span<Vec3>(o, a.n), std::span<std::uint8_t>(g, a.n));
                if (degrees) scaleInPlace(out, 1 / kDeg);
            }
            return py::make_tuple(out, gimbal);
        },
        py::arg("q"), py::arg("seq"), py::arg("degrees") = false, py::kw_only(), kw(),
        (std::string(
             "(angles, gimbal): Euler angles (3,) or (N, 3) in the sequence seq, scipy's names and ranges (lower case\n"
             "extrinsic 'xyz', upper case intrinsic 'XYZ'), and bool gimbal-lock flags () or (N,). At gimbal lock\n"
             "(middle angle within 1e-6 rad of its lock value) the third angle is 0 and the flag is set.") +
         kQuatNote)
            .c_str());

    m.def(
        "from_euler",
        [](const py::object& angles, const std::string& seq, bool degrees, const py::object& ctx) {
            const char* fn = "from_euler";
            begin();
            auto c = resolve(ctx);
            const EulerSeq s = seqArg(fn, seq);
            In a = input(angles, fn, "angles", Item::vec3);
            if (degrees) a = toRadians(a, false);
            py::array out = output(a.single, a.n, {4});
            Quat* o = outPtr<Quat>(out);
            {
                NoGil nogil;
                checkFinite(a, fn);
                QVK_CALL(c, fromEuler, a.span<Vec3>(), s, std::span<Quat>(o, a.n));
            }
            return out;
        },
        py::arg("angles"), py::arg("seq"), py::arg("degrees") = false, py::kw_only(), kw(),
        R"doc(Quaternions (w >= 0) of Euler angles (3,) or (N, 3) in the sequence seq (scipy's names: 'xyz'
extrinsic, R = Rz(c) Ry(b) Rx(a); 'XYZ' intrinsic, R = Rx(a) Ry(b) Rz(c); all 24 sequences of three axes).
Radians unless degrees=True (then converted in a copy). float32 C-contiguous input is read in place.)doc");

    // The unary catalog rows without a function above (none today).
#define QVK_PY_unary(api, snake, In, Out)                                                                     \
    bindUnaryRow<In, Out>(m, #snake, #api,                                                                    \
                          [](const std::shared_ptr<QvkContext>& c, std::span<const In> a, std::span<Out> o) { \
                              QVK_CALL(c, api, a, o);                                                         \
                          });
#define QVK_PY_unary_angles(api, snake, In, Out)
#define QVK_PY_multiply(api, snake, In, Out)
#define QVK_PY_rotate(api, snake, In, Out)
#define QVK_PY_to_euler(api, snake, In, Out)
#define QVK_PY_from_euler(api, snake, In, Out)
#define QVK_ELEMENTWISE(ID, api, snake, form, In, In2, Out, ...) QVK_PY_##form(api, snake, In, Out)
#include "catalog/elementwise.def"
#undef QVK_PY_unary
#undef QVK_PY_unary_angles
#undef QVK_PY_multiply
#undef QVK_PY_rotate
#undef QVK_PY_to_euler
#undef QVK_PY_from_euler

    auto interp = [](const char* fn, bool nl) {
        return [fn, nl](const py::object& q0, const py::object& q1, const py::object& t, const py::object& ctx) {
            begin();
            auto c = resolve(ctx);
            In a = input(q0, fn, "q0", Item::quat), b = input(q1, fn, "q1", Item::quat),
               it = input(t, fn, "t", Item::scalar);
            const std::size_t n = broadcast(fn, {&a, &b, &it});
            py::array out = output(a.single && b.single && it.single, n, {4});
            Quat* o = outPtr<Quat>(out);
            {
                NoGil nogil;
                auto checks = [&] {
                    checkQuats(a, fn);
                    checkQuats(b, fn);
                    checkFinite(it, fn);
                };
                auto call = [&] {
                    std::span<Quat> os(o, n);
                    if (nl) QVK_CALL(c, nlerp, a.span<Quat>(), b.span<Quat>(), it.span<float>(), os);
                    else QVK_CALL(c, slerp, a.span<Quat>(), b.span<Quat>(), it.span<float>(), os);
                };
                if (c->cpu()) {  // the CPU reference reports nothing: the checks first, as everywhere
                    lastCall().valueChecks = "before";
                    checks();
                    call();
                } else {
                    // On a device the SLERP / NLERP kernels flag unusable inputs themselves
                    // (Context::lastInputFlag; the flag is a superset of what the checks reject,
                    // shaders/slerp.glsl), so the scan of the inputs runs only where it can find
                    // something: after a call that threw (a bad input is then still reported as
                    // the checks report it, naming its index), was flagged, or did not report
                    // (notReported: an op or path without the flag; never skipped unseen). A
                    // flagged call whose inputs pass the checks returns its result as usual.
                    try {
                        call();
                    } catch (...) {
                        lastCall().valueChecks = "after";
                        checks();
                        throw;
                    }
                    if (c->gpu().lastInputFlag() == InputFlag::clean) {
                        lastCall().valueChecks = "skipped";
                    } else {
                        lastCall().valueChecks = "after";
                        checks();
                    }
                }
            }
            return out;
        };
    };
    const char* interpDoc = R"doc(

q0, q1: (4,) or (N, 4); t: scalar or (N,). Each has N elements or one (N pairs with N times,
one pair with N times, one time for N pairs); unbatched (4,) when all three are. Inputs are
normalised; the shortest arc is taken (towards -q1 when dot < 0; at dot = 0 exactly q1 as
given); t outside [0, 1] extrapolates. float32 C-contiguous inputs are read in place.)doc";
    m.def("slerp", interp("slerp", false), py::arg("q0"), py::arg("q1"), py::arg("t"), py::kw_only(), kw(),
          (std::string("Spherical linear interpolation, constant angular speed.") + interpDoc).c_str());
    m.def("nlerp", interp("nlerp", true), py::arg("q0"), py::arg("q1"), py::arg("t"), py::kw_only(), kw(),
          (std::string("Normalised linear interpolation normalize((1 - t) q0 + t q1) (not constant speed; equals slerp "
                       "at t = 0, 0.5, 1).") +
           interpDoc)
              .c_str());

    m.def(
        "_time_cpp",
        [](const std::string& op, const py::object& a, const py::object& b, const py::object& t, int repeats,
           const py::object& ctx) {
            // For bench/bench_python.py: the same library call timed in a C++ loop (no Python in between),
            // seconds per call, to compare with the call from Python.
            auto c = resolve(ctx);
            In qa = input(a, "_time_cpp", "a", Item::quat);
            std::vector<double> times;
            std::vector<Quat> outq(qa.n);
            std::vector<Mat3> outm(qa.n);
            if (op == "slerp") {
                In qb = input(b, "_time_cpp", "b", Item::quat), it = input(t, "_time_cpp", "t", Item::scalar);
                const std::size_t n = broadcast("_time_cpp", {&qa, &qb, &it});
                outq.resize(n);
                NoGil nogil;
                for (int r = 0; r < repeats; ++r) {
                    auto t0 = std::chrono::steady_clock::now();
                    QVK_CALL(c, slerp, qa.span<Quat>(), qb.span<Quat>(), it.span<float>(), std::span<Quat>(outq));
                    times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
                }
            } else if (op == "to_matrix") {
                NoGil nogil;
                for (int r = 0; r < repeats; ++r) {
                    auto t0 = std::chrono::steady_clock::now();
                    QVK_CALL(c, toMatrix, qa.span<Quat>(), std::span<Mat3>(outm));
                    times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
                }
            } else {
                throw py::value_error("_time_cpp: op is 'to_matrix' or 'slerp'");
            }
            return times;
        },
        py::arg("op"), py::arg("a"), py::arg("b") = py::none(), py::arg("t") = py::none(), py::arg("repeats") = 100,
        py::kw_only(), kw());
}

}  // namespace quatvk::py_bind
