// The element-wise bench cases, one per catalog row with bench = 1 (catalog/elementwise.def): the
// rows with inputs and glm baselines of their own below, any other unary row from generic inputs of
// its item types, checked against its catalog tolerance and metric with cpu_ref as the baseline.
#include <cmath>
#include <memory>
#include <optional>
#include <stdexcept>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "catalog/catalog.hpp"
#include "catalog/metric.hpp"
#include "lib/cases.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/pose.hpp"
#include "quatvk/tolerances.hpp"

namespace quatvk::bench {
namespace {

/// The cases with inputs and baselines of their own (none: op has no such case).
std::optional<Case> ownCase(const std::string& op, Context& ctx, std::size_t n) {
    const double bpi = bytesPerItem(op);
    if (op == "normalize") {
        Rng r{11};
        std::vector<Quat> q(n);
        for (auto& e : q) {
            Quat u = unit(r);
            float s = float(0.5 + 2 * r.u());
            e = {u.x * s, u.y * s, u.z * s, u.w * s};
        }
        Case c = unaryCase<Quat, Quat>(
            ctx, std::move(q), bpi,
            [](Context& cx, std::span<const Quat> i, std::span<Quat> o) { gpu::normalize(cx, i, o); },
            [](std::span<const Quat> i, std::span<Quat> o) { cpu::normalize<float>(i, o); },
            [](const std::vector<Quat>& in, const std::vector<std::size_t>& idx) {
                auto qd = gather(in, idx, [](const Quat& x) { return D(x); });
                std::vector<Quatd> o(qd.size());
                cpu::normalize<double>(qd, o);
                return o;
            },
            [](const Quat& g, const Quatd& rf) { return compare::quat(g, rf, false); }, kQuatTol,
            "quaternion components");
        auto* p = static_cast<Unary<Quat, Quat>*>(c.keep.get());
        auto gq = std::make_shared<std::vector<glm::quat>>(), go = std::make_shared<std::vector<glm::quat>>(n);
        for (auto& e : p->in) gq->push_back(G(e));
        c.baselines.push_back({"glm", [gq, go] {
                                   for (std::size_t i = 0; i < gq->size(); ++i) (*go)[i] = glm::normalize((*gq)[i]);
                               }});
        c.baselines.push_back({"plain_loop", [p] {
                                   for (std::size_t i = 0; i < p->in.size(); ++i) {
                                       const Quat& e = p->in[i];
                                       float k = 1.0f / std::sqrt(e.x * e.x + e.y * e.y + e.z * e.z + e.w * e.w);
                                       p->cout[i] = {e.x * k, e.y * k, e.z * k, e.w * k};
                                   }
                               }});
        return c;
    }
    if (op == "to_matrix") {
        Case c = unaryCase<Quat, Mat3>(
            ctx, quats(n, 12), bpi,
            [](Context& cx, std::span<const Quat> i, std::span<Mat3> o) { gpu::toMatrix(cx, i, o); },
            [](std::span<const Quat> i, std::span<Mat3> o) { cpu::toMatrix<float>(i, o); },
            [](const std::vector<Quat>& in, const std::vector<std::size_t>& idx) {
                auto qd = gather(in, idx, [](const Quat& x) { return D(x); });
                std::vector<Mat3d> o(qd.size());
                cpu::toMatrix<double>(qd, o);
                return o;
            },
            [](const Mat3& g, const Mat3d& rf) { return compare::matrix(g, rf); }, kMatrixTol, "matrix entries");
        auto* p = static_cast<Unary<Quat, Mat3>*>(c.keep.get());
        auto gq = std::make_shared<std::vector<glm::quat>>();
        auto go = std::make_shared<std::vector<glm::mat3>>(n);
        for (auto& e : p->in) gq->push_back(G(e));
        c.baselines.push_back({"glm", [gq, go] {
                                   for (std::size_t i = 0; i < gq->size(); ++i) (*go)[i] = glm::mat3_cast((*gq)[i]);
                               }});
        return c;
    }
    if (op == "from_matrix") {
        std::vector<Quat> q = quats(n, 13);
        std::vector<Mat3> m(n);
        cpu::toMatrix<float>(q, m);
        auto gm = std::make_shared<std::vector<glm::mat3>>();
        gm->reserve(n);
        for (auto& e : m) {  // glm is column-major: column c, row k
            glm::mat3 g;
            for (int col = 0; col < 3; ++col)
                for (int k = 0; k < 3; ++k) g[col][k] = e.m[3 * k + col];
            gm->push_back(g);
        }
        Case c = unaryCase<Mat3, Quat>(
            ctx, std::move(m), bpi,
            [](Context& cx, std::span<const Mat3> i, std::span<Quat> o) { gpu::fromMatrix(cx, i, o); },
            [](std::span<const Mat3> i, std::span<Quat> o) { cpu::fromMatrix<float>(i, o); },
            [](const std::vector<Mat3>& in, const std::vector<std::size_t>& idx) {
                auto md = gather(in, idx, [](const Mat3& x) { return D(x); });
                std::vector<Quatd> o(md.size());
                cpu::fromMatrix<double>(md, o);
                return o;
            },
            [](const Quat& g, const Quatd& rf) { return compare::quat(g, rf, true); }, kQuatTol,
            "quaternion components");
        auto go = std::make_shared<std::vector<glm::quat>>(n);
        c.baselines.push_back({"glm", [gm, go] {
                                   for (std::size_t i = 0; i < gm->size(); ++i) (*go)[i] = glm::quat_cast((*gm)[i]);
                               }});
        return c;
    }
    if (op == "to_rotvec" || op == "to_euler") {
        const bool rv = op == "to_rotvec";
        Case c = rv ? unaryCase<Quat, Vec3>(
                          ctx, quats(n, 14), bpi,
                          [](Context& cx, std::span<const Quat> i, std::span<Vec3> o) { gpu::toRotvec(cx, i, o); },
                          [](std::span<const Quat> i, std::span<Vec3> o) { cpu::toRotvec<float>(i, o); },
                          [](const std::vector<Quat>& in, const std::vector<std::size_t>& idx) {
                              auto qd = gather(in, idx, [](const Quat& x) { return D(x); });
                              std::vector<Vec3d> o(qd.size());
                              cpu::toRotvec<double>(qd, o);
                              return o;
                          },
                          [](const Vec3& g, const Vec3d& rf) { return compare::rotvec(g, rf); }, kAngleTol,
                          "rotation vectors")
                    : unaryCase<Quat, Vec3>(
                          ctx, quats(n, 15), bpi,
                          [](Context& cx, std::span<const Quat> i, std::span<Vec3> o) { gpu::toEuler(cx, i, kSeq, o); },
                          [](std::span<const Quat> i, std::span<Vec3> o) { cpu::toEuler<float>(i, kSeq, o); },
                          [](const std::vector<Quat>& in, const std::vector<std::size_t>& idx) {
                              auto qd = gather(in, idx, [](const Quat& x) { return D(x); });
                              std::vector<Vec3d> o(qd.size());
                              std::vector<std::uint8_t> gl(qd.size());
                              cpu::toEuler<double>(qd, kSeq, o, gl);
                              for (std::size_t k = 0; k < gl.size(); ++k)
                                  if (gl[k]) o[k] = {NAN, NAN, NAN};  // gimbal lock: compared by rotation below
                              return o;
                          },
                          [](const Vec3& g, const Vec3d& rf) {
                              // Random inputs are never within 1e-6 rad of gimbal lock; a NaN here fails.
                              return compare::euler(g, false, rf, false, kSeq);
                          },
                          kAngleTol, "Euler angles (xyz)");
        auto* p = static_cast<Unary<Quat, Vec3>*>(c.keep.get());
        auto gq = std::make_shared<std::vector<glm::quat>>();
        auto go = std::make_shared<std::vector<glm::vec3>>(n);
        for (auto& e : p->in) gq->push_back(G(e));
        if (rv)
            c.baselines.push_back({"glm", [gq, go] {
                                       for (std::size_t i = 0; i < gq->size(); ++i) {
                                           const glm::quat& q = (*gq)[i];
                                           (*go)[i] = glm::axis(q) * glm::angle(q);
                                       }
                                   }});
        else
            c.baselines.push_back({"glm", [gq, go] {  // glm's own angle convention (pitch, yaw, roll)
                                       for (std::size_t i = 0; i < gq->size(); ++i)
                                           (*go)[i] = glm::eulerAngles((*gq)[i]);
                                   }});
        return c;
    }
    if (op == "from_rotvec" || op == "from_euler") {
        const bool rv = op == "from_rotvec";
        Rng r{16};
        std::vector<Vec3> v(n);
        for (auto& e : v) {
            if (rv) {  // |v| < pi
                Vec3d a{r.s(), r.s(), r.s()};
                e = {float(1.8 * a.x), float(1.8 * a.y), float(1.8 * a.z)};
            } else {
                e = {float(3.1 * r.s()), float(1.5 * r.s()), float(3.1 * r.s())};
            }
        }
        auto err = [](const Quat& g, const Quatd& rf) { return compare::quat(g, rf, true); };
        Case c =
            rv ? unaryCase<Vec3, Quat>(
                     ctx, std::move(v), bpi,
                     [](Context& cx, std::span<const Vec3> i, std::span<Quat> o) { gpu::fromRotvec(cx, i, o); },
                     [](std::span<const Vec3> i, std::span<Quat> o) { cpu::fromRotvec<float>(i, o); },
                     [](const std::vector<Vec3>& in, const std::vector<std::size_t>& idx) {
                         auto vd = gather(in, idx, [](const Vec3& x) { return D(x); });
                         std::vector<Quatd> o(vd.size());
                         cpu::fromRotvec<double>(vd, o);
                         return o;
                     },
                     err, kQuatTol, "quaternion components")
               : unaryCase<Vec3, Quat>(
                     ctx, std::move(v), bpi,
                     [](Context& cx, std::span<const Vec3> i, std::span<Quat> o) { gpu::fromEuler(cx, i, kSeq, o); },
                     [](std::span<const Vec3> i, std::span<Quat> o) { cpu::fromEuler<float>(i, kSeq, o); },
                     [](const std::vector<Vec3>& in, const std::vector<std::size_t>& idx) {
                         auto vd = gather(in, idx, [](const Vec3& x) { return D(x); });
                         std::vector<Quatd> o(vd.size());
                         cpu::fromEuler<double>(vd, kSeq, o);
                         return o;
                     },
                     err, kQuatTol, "quaternion components");
        auto* p = static_cast<Unary<Vec3, Quat>*>(c.keep.get());
        auto gv = std::make_shared<std::vector<glm::vec3>>();
        auto go = std::make_shared<std::vector<glm::quat>>(n);
        for (auto& e : p->in) gv->push_back(glm::vec3(e.x, e.y, e.z));
        if (rv)
            c.baselines.push_back({"glm", [gv, go] {
                                       for (std::size_t i = 0; i < gv->size(); ++i) {
                                           const glm::vec3& a = (*gv)[i];
                                           float len = glm::length(a);
                                           (*go)[i] = len > 0 ? glm::angleAxis(len, a / len) : glm::quat(1, 0, 0, 0);
                                       }
                                   }});
        else
            c.baselines.push_back({"glm", [gv, go] {  // glm's own convention (pitch, yaw, roll)
                                       for (std::size_t i = 0; i < gv->size(); ++i) (*go)[i] = glm::quat((*gv)[i]);
                                   }});
        return c;
    }
    if (op == "multiply" || op == "rotate") {
        struct Dt {
            std::vector<Quat> a, b, out, cout;
            std::vector<Vec3> p, pout, pcout;
            std::vector<glm::quat> ga, gb, gout;
            std::vector<glm::vec3> gp, gpout;
        };
        auto d = std::make_shared<Dt>();
        Dt* p = d.get();
        Rng r{17};
        d->a = quats(n, 18);
        for (auto& e : d->a) d->ga.push_back(G(e));
        Case c;
        c.keep = d;
        c.items = double(n);
        c.bytes = bpi * double(n);
        if (op == "rotate") {
            d->p.resize(n);
            for (auto& e : d->p) e = {float(10 * r.s()), float(10 * r.s()), float(10 * r.s())};
            for (auto& e : d->p) d->gp.push_back(glm::vec3(e.x, e.y, e.z));
            d->pout.resize(n), d->pcout.resize(n), d->gpout.resize(n);
            c.gpu = [p, &ctx] { gpu::rotate(ctx, p->a, p->p, p->pout); };
            c.check = [p, g = c.gpu] {
                g();
                auto idx = sampleIdx(p->a.size());
                auto qd = gather(p->a, idx, [](const Quat& x) { return D(x); });
                auto pd = gather(p->p, idx, [](const Vec3& x) { return D(x); });
                std::vector<Vec3d> o(idx.size());
                cpu::rotate<double>(qd, pd, o);
                return worstOf(
                    p->pout, idx, o, [](const Vec3& x, const Vec3d& y) { return compare::point(x, y); }, kPointRelTol,
                    "rotated points (relative)");
            };
            c.baselines.push_back({"cpu_ref", [p] { cpu::rotate<float>(p->a, p->p, p->pcout); }});
            c.baselines.push_back({"glm", [p] {
                                       for (std::size_t i = 0; i < p->ga.size(); ++i) p->gpout[i] = p->ga[i] * p->gp[i];
                                   }});
            return c;
        }
        d->b = quats(n, 19);
        for (auto& e : d->b) d->gb.push_back(G(e));
        d->out.resize(n), d->cout.resize(n), d->gout.resize(n);
        {  // multiply
            c.gpu = [p, &ctx] { gpu::multiply(ctx, p->a, p->b, p->out); };
            c.check = [p, g = c.gpu] {
                g();
                auto idx = sampleIdx(p->a.size());
                auto ad = gather(p->a, idx, [](const Quat& x) { return D(x); });
                auto bd = gather(p->b, idx, [](const Quat& x) { return D(x); });
                std::vector<Quatd> o(idx.size());
                cpu::multiply<double>(ad, bd, o);
                return worstOf(
                    p->out, idx, o, [](const Quat& x, const Quatd& y) { return compare::quat(x, y, false); }, kQuatTol,
                    "quaternion components");
            };
            c.baselines.push_back({"cpu_ref", [p] { cpu::multiply<float>(p->a, p->b, p->cout); }});
            c.baselines.push_back({"glm", [p] {
                                       for (std::size_t i = 0; i < p->ga.size(); ++i) p->gout[i] = p->ga[i] * p->gb[i];
                                   }});
            return c;
        }
    }
    return std::nullopt;
}

// ---- generic cases of unary rows -------------------------------------------------------------------
template <class T> struct Dbl;
template <template <class> class X> struct Dbl<X<float>> { using type = X<double>; };
template <class T> using DblT = typename Dbl<T>::type;

template <class T> std::vector<T> genericInputs(std::size_t n);
template <> std::vector<Quat> genericInputs<Quat>(std::size_t n) { return quats(n, 21); }
template <> std::vector<Vec3> genericInputs<Vec3>(std::size_t n) {
    Rng r{22};
    std::vector<Vec3> v(n);
    for (auto& e : v) e = {float(1.8 * r.s()), float(1.8 * r.s()), float(1.8 * r.s())};  // |v| < pi
    return v;
}
template <> std::vector<Mat3> genericInputs<Mat3>(std::size_t n) {
    std::vector<Quat> q = quats(n, 23);
    std::vector<Mat3> m(n);
    cpu::toMatrix<float>(q, m);
    return m;
}
template <> std::vector<AxisAngle> genericInputs<AxisAngle>(std::size_t n) {
    std::vector<Quat> q = quats(n, 24);
    std::vector<AxisAngle> a(n);
    cpu::toAxisAngle<float>(q, a);
    return a;
}

// Rigid transforms (quatvk/pose.hpp): random unit rotations with translations in [-10, 10]^3.
template <> std::vector<Pose> genericInputs<Pose>(std::size_t n) {
    std::vector<Quat> q = quats(n, 25);
    Rng r{26};
    std::vector<Pose> p(n);
    for (std::size_t i = 0; i < n; ++i) p[i] = {q[i], {float(10 * r.s()), float(10 * r.s()), float(10 * r.s())}};
    return p;
}
template <> std::vector<Mat4> genericInputs<Mat4>(std::size_t n) {
    std::vector<Mat4> m(n);
    cpu::poseToMatrix4<float>(genericInputs<Pose>(n), m);
    return m;
}
template <> std::vector<ExpCoords> genericInputs<ExpCoords>(std::size_t n) {
    std::vector<ExpCoords> e(n);
    cpu::poseToExpCoords<float>(genericInputs<Pose>(n), e);
    return e;
}
template <> std::vector<DualQuat> genericInputs<DualQuat>(std::size_t n) {
    std::vector<DualQuat> d(n);
    cpu::poseToDualQuat<float>(genericInputs<Pose>(n), d);
    return d;
}
using bench::D;  // the item types' overloads of common.hpp beside these
Posed D(const Pose& p) { return {bench::D(p.q), bench::D(p.t)}; }
Mat4d D(const Mat4& m) {
    Mat4d d;
    for (int k = 0; k < 16; ++k) d.m[k] = m.m[k];
    return d;
}
ExpCoordsd D(const ExpCoords& e) { return {bench::D(e.rotvec), bench::D(e.v)}; }
DualQuatd D(const DualQuat& d) { return {bench::D(d.real), bench::D(d.dual)}; }

using catalog::errorOf;

const char* whatOf(catalog::Metric m) {
    switch (m) {
        case catalog::Metric::quat:
        case catalog::Metric::quat_w: return "quaternion components";
        case catalog::Metric::matrix: return "matrix entries";
        case catalog::Metric::rotvec: return "rotation vectors";
        case catalog::Metric::axis_angle: return "axis-angle";
        case catalog::Metric::euler: return "Euler angles (xyz)";
        case catalog::Metric::point: return "rotated points (relative)";
        case catalog::Metric::mrp: return "MRP components";
        case catalog::Metric::pose: return "poses (translation relative)";
        case catalog::Metric::matrix4: return "4x4 matrix entries (translation relative)";
        case catalog::Metric::exp_coords: return "exponential coordinates";
        case catalog::Metric::dual_quat: return "dual quaternion components";
    }
    return "values";
}

template <class In, class Out, class GF, class CF, class RF>
Case genericCase(const catalog::Entry& e, Context& ctx, std::size_t n, GF g, CF cf, RF rf) {
    auto ref = [rf](const std::vector<In>& in, const std::vector<std::size_t>& idx) {
        auto d = gather(in, idx, [](const In& x) { return D(x); });
        std::vector<DblT<Out>> o(d.size());
        rf(std::span<const DblT<In>>(d), std::span<DblT<Out>>(o));
        return o;
    };
    auto err = [m = e.metric](const Out& got, const DblT<Out>& r) { return errorOf(m, got, r); };
    return unaryCase<In, Out>(ctx, genericInputs<In>(n), e.bytesPerItem(), g, cf, ref, err, e.tolerance,
                              whatOf(e.metric));
}

Case genericCase(const catalog::Entry& e, Context& ctx, std::size_t n) {
#define QVK_BENCH_unary(api, In, Out)                                                                    \
    case catalog::Op::api:                                                                               \
        return genericCase<In, Out>(                                                                     \
            e, ctx, n, [](Context& cx, std::span<const In> i, std::span<Out> o) { gpu::api(cx, i, o); }, \
            [](std::span<const In> i, std::span<Out> o) { cpu::api<float>(i, o); },                      \
            [](std::span<const DblT<In>> i, std::span<DblT<Out>> o) { cpu::api<double>(i, o); });
#define QVK_BENCH_unary_angles QVK_BENCH_unary
#define QVK_BENCH_multiply(api, In, Out)
#define QVK_BENCH_rotate(api, In, Out)
#define QVK_BENCH_to_euler(api, In, Out)
#define QVK_BENCH_from_euler(api, In, Out)
#define QVK_ELEMENTWISE(ID, api, snake, form, In, In2, Out, ...) QVK_BENCH_##form(api, In, Out)
    switch (e.op) {
#include "catalog/elementwise.def"
        default: break;
    }
#undef QVK_BENCH_unary
#undef QVK_BENCH_unary_angles
#undef QVK_BENCH_multiply
#undef QVK_BENCH_rotate
#undef QVK_BENCH_to_euler
#undef QVK_BENCH_from_euler
    throw std::invalid_argument(std::string("bench: no case for '") + e.snake +
                                "' (a row of this form needs its inputs in bench/lib/cases_elementwise.cpp)");
}

}  // namespace

std::vector<std::string> elementwiseOps() {
    std::vector<std::string> v;
    for (const catalog::Entry& e : catalog::kElementwise)
        if (e.bench) v.push_back(e.snake);
    return v;
}

bool elementwiseCase(const std::string& op, Context& ctx, std::size_t n, Case& out) {
    const catalog::Entry* e = catalog::find(op);
    if (!e || !e->bench) return false;
    if (std::optional<Case> c = ownCase(op, ctx, n)) out = std::move(*c);
    else if (!poseCase(op, ctx, n, out)) out = genericCase(*e, ctx, n);
    return true;
}

}  // namespace quatvk::bench
