// The validation suite (see validate.hpp): GPU vs the double CPU reference.
#include "quatvk/validate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>
#include <random>
#include <sstream>

#include "catalog/catalog.hpp"
#include "catalog/metric.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/tolerances.hpp"
#include "validate_align.hpp"
#include "validate_pose.hpp"
#include "validate_row.hpp"
#include "validate_slerp.hpp"

namespace quatvk {
namespace {

constexpr double kPi = std::numbers::pi;

std::string fmt(const Quat& q) {
    char b[128];
    std::snprintf(b, sizeof b, "(%.9g, %.9g, %.9g, %.9g)", q.x, q.y, q.z, q.w);
    return b;
}
std::string fmt(const Quatd& q) {
    char b[160];
    std::snprintf(b, sizeof b, "(%.12g, %.12g, %.12g, %.12g)", q.x, q.y, q.z, q.w);
    return b;
}
template <class T> std::string fmt(const Vec3T<T>& v) {
    char b[128];
    std::snprintf(b, sizeof b, "(%.9g, %.9g, %.9g)", double(v.x), double(v.y), double(v.z));
    return b;
}
template <class T> std::string fmt(const AxisAngleT<T>& a) {
    char b[160];
    std::snprintf(b, sizeof b, "(%.9g, %.9g, %.9g; %.9g)", double(a.x), double(a.y), double(a.z), double(a.angle));
    return b;
}
template <class T> std::string fmt(const Mat3T<T>& m) {
    std::ostringstream os;
    os.precision(9);
    os << "[";
    for (int i = 0; i < 9; ++i) os << (i ? (i % 3 ? ", " : "; ") : "") << double(m.m[i]);
    os << "]";
    return os.str();
}

template <class T> Quatd qd(const QuatT<T>& q) { return {double(q.x), double(q.y), double(q.z), double(q.w)}; }
template <class T> Vec3d vd(const Vec3T<T>& v) { return {double(v.x), double(v.y), double(v.z)}; }

/// Inputs: random unit quaternions plus the edge cases every operation must get right.
std::vector<Quat> quatInputs(std::size_t n, std::mt19937_64& rng) {
    std::vector<Quatd> qs;
    auto axisAngle = [](double x, double y, double z, double angle) {
        double s = std::sin(angle / 2) / std::sqrt(x * x + y * y + z * z);
        return Quatd{x * s, y * s, z * s, std::cos(angle / 2)};
    };
    qs.push_back({0, 0, 0, 1});
    qs.push_back({0, 0, 0, -1});
    for (double angle : {kPi, kPi - 1e-6, kPi - 1e-3, 1e-7, 1e-5, 1e-3, 0.1, kPi / 2})
        for (auto ax : {Vec3d{1, 0, 0}, Vec3d{0, 1, 0}, Vec3d{0, 0, 1}, Vec3d{1, 1, 1}, Vec3d{-1, 2, 0.5}}) {
            Quatd q = axisAngle(ax.x, ax.y, ax.z, angle);
            qs.push_back(q);
            qs.push_back({-q.x, -q.y, -q.z, -q.w});
        }
    // Gimbal lock (and near it) for every sequence.
    std::size_t nseq = 0;
    const EulerSeq* seqs = EulerSeq::all(&nseq);
    for (std::size_t s = 0; s < nseq; ++s) {
        double lock = seqs[s].proper() ? 0.0 : kPi / 2;
        double lock2 = seqs[s].proper() ? kPi : -kPi / 2;
        for (double mid : {lock, lock2, lock + (seqs[s].proper() ? 1e-3 : -1e-3)}) {
            Vec3d ang{0.7, mid, -0.4};
            Quatd q;
            cpu::fromEuler<double>(std::span(&ang, 1), seqs[s], std::span(&q, 1));
            qs.push_back(q);
        }
    }
    std::normal_distribution<double> g(0, 1);
    while (qs.size() < n + 100) {
        Quatd q{g(rng), g(rng), g(rng), g(rng)};
        double s = 1 / std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
        qs.push_back({q.x * s, q.y * s, q.z * s, q.w * s});
    }
    std::vector<Quat> out(qs.size());
    for (std::size_t i = 0; i < qs.size(); ++i)
        out[i] = {float(qs[i].x), float(qs[i].y), float(qs[i].z), float(qs[i].w)};
    return out;
}

using Tracker = detail::RowTracker;
Tracker track(const char* op, double tol) { return Tracker(op, tol); }

// ---- the generic row of a unary catalog row (catalog/elementwise.def) without a row of its own ----
template <class T> std::vector<T> itemsFrom(std::span<const Quat> q);
template <> std::vector<Quat> itemsFrom<Quat>(std::span<const Quat> q) { return {q.begin(), q.end()}; }
template <> std::vector<Mat3> itemsFrom<Mat3>(std::span<const Quat> q) {
    std::vector<Mat3> m(q.size());
    cpu::toMatrix<float>(q, m);
    return m;
}
template <> std::vector<Vec3> itemsFrom<Vec3>(std::span<const Quat> q) {
    std::vector<Vec3> v(q.size());
    cpu::toRotvec<float>(q, v);
    return v;
}
template <> std::vector<AxisAngle> itemsFrom<AxisAngle>(std::span<const Quat> q) {
    std::vector<AxisAngle> a(q.size());
    cpu::toAxisAngle<float>(q, a);
    return a;
}
// The rigid transforms' items (validate_pose.cpp): poses of the inputs, and their conversions.
template <> std::vector<Pose> itemsFrom<Pose>(std::span<const Quat> q) { return validationPoses(q); }
template <> std::vector<Mat4> itemsFrom<Mat4>(std::span<const Quat> q) {
    std::vector<Pose> p = validationPoses(q);
    std::vector<Mat4> m(q.size());
    cpu::poseToMatrix4<float>(p, m);
    return m;
}
template <> std::vector<ExpCoords> itemsFrom<ExpCoords>(std::span<const Quat> q) {
    std::vector<Pose> p = validationPoses(q);
    std::vector<ExpCoords> e(q.size());
    cpu::poseToExpCoords<float>(p, e);
    return e;
}
template <> std::vector<DualQuat> itemsFrom<DualQuat>(std::span<const Quat> q) {
    std::vector<Pose> p = validationPoses(q);
    std::vector<DualQuat> d(q.size());
    cpu::poseToDualQuat<float>(p, d);
    return d;
}
template <class T> QuatT<double> toD(const QuatT<T>& q) { return qd(q); }
template <class T> Vec3T<double> toD(const Vec3T<T>& v) { return vd(v); }
template <class T> Mat3T<double> toD(const Mat3T<T>& m) {
    Mat3T<double> d;
    for (int k = 0; k < 9; ++k) d.m[k] = m.m[k];
    return d;
}
template <class T> AxisAngleT<double> toD(const AxisAngleT<T>& a) { return {a.x, a.y, a.z, a.angle}; }

using catalog::errorOf;

/// Whether rows has the row of `api` ("api" or "api (...)").
bool hasRow(const std::vector<ValidationRow>& rows, const std::string& api) {
    for (const auto& r : rows)
        if (r.op == api || r.op.rfind(api + " ", 0) == 0) return true;
    return false;
}

/// The row of catalog entry e from the inputs q converted to its item type, against the double
/// reference, with the catalog's metric and tolerance.
template <class In, class Out, class G, class C>
void genericRow(std::vector<ValidationRow>& rows, const catalog::Entry& e, std::span<const Quat> q, G gpuFn, C cpuFn) {
    using InD = decltype(toD(In{}));
    using OutD = decltype(toD(Out{}));
    const std::vector<In> in = itemsFrom<In>(q);
    const std::size_t n = in.size();
    std::vector<InD> ind(n);
    for (std::size_t i = 0; i < n; ++i) ind[i] = toD(in[i]);
    std::vector<Out> got(n);
    std::vector<OutD> ref(n);
    gpuFn(std::span<const In>(in), std::span<Out>(got));
    cpuFn(std::span<const InD>(ind), std::span<OutD>(ref));
    Tracker t = track(e.api, e.tolerance);
    for (std::size_t i = 0; i < n; ++i)
        t.add(errorOf(e.metric, got[i], ref[i]), i,
              [&] { return "in " + fmt(in[i]) + " gpu " + fmt(got[i]) + " cpu " + fmt(ref[i]); });
    rows.push_back(t.done(n));
}

void genericRows(Context& ctx, std::span<const Quat> q, std::vector<ValidationRow>& rows) {
#define QVK_VALIDATE_unary(api, In, Out)                                                    \
    if (!hasRow(rows, #api))                                                                \
        genericRow<In, Out>(                                                                \
            rows, catalog::entry(catalog::Op::api), q,                                      \
            [&](std::span<const In> i, std::span<Out> o) { gpu::api(ctx, i, o); },          \
            [](std::span<const decltype(toD(In{}))> i, std::span<decltype(toD(Out{}))> o) { \
                cpu::api<double>(i, o);                                                     \
            });
#define QVK_VALIDATE_unary_angles QVK_VALIDATE_unary
#define QVK_VALIDATE_multiply(api, In, Out)
#define QVK_VALIDATE_rotate(api, In, Out)
#define QVK_VALIDATE_to_euler(api, In, Out)
#define QVK_VALIDATE_from_euler(api, In, Out)
#define QVK_ELEMENTWISE(ID, api, snake, form, In, In2, Out, ...) QVK_VALIDATE_##form(api, In, Out)
#include "catalog/elementwise.def"
#undef QVK_VALIDATE_unary
#undef QVK_VALIDATE_unary_angles
#undef QVK_VALIDATE_multiply
#undef QVK_VALIDATE_rotate
#undef QVK_VALIDATE_to_euler
#undef QVK_VALIDATE_from_euler
}

}  // namespace

std::vector<ValidationRow> validate(Context& ctx, const ValidationOptions& opt) {
    std::mt19937_64 rng(opt.seed);
    std::vector<ValidationRow> rows;
    std::vector<Quat> q = quatInputs(opt.n, rng);
    const std::size_t n = q.size();
    std::vector<Quatd> qdv(n);
    for (std::size_t i = 0; i < n; ++i) qdv[i] = qd(q[i]);

    // Non-unit inputs for the algebra (scale in [0.5, 2]).
    std::uniform_real_distribution<double> scale(0.5, 2.0);
    std::vector<Quat> qs(n);
    for (std::size_t i = 0; i < n; ++i) {
        float s = float(scale(rng));
        qs[i] = {q[i].x * s, q[i].y * s, q[i].z * s, q[i].w * s};
    }
    std::vector<Quatd> qsd(n);
    for (std::size_t i = 0; i < n; ++i) qsd[i] = qd(qs[i]);

    std::vector<Quat> gq(n);
    std::vector<Quatd> cq(n);
    auto quatRow = [&](const char* op, std::span<const Quat> in, bool relative, bool canonicalSign) {
        Tracker t = track(op, kQuatTol);
        for (std::size_t i = 0; i < gq.size(); ++i) {
            double mag = relative ? std::max(1.0, std::sqrt(cq[i].x * cq[i].x + cq[i].y * cq[i].y + cq[i].z * cq[i].z +
                                                            cq[i].w * cq[i].w))
                                  : 1.0;
            double e = compare::quat(gq[i], cq[i], canonicalSign) / mag;
            t.add(e, i, [&] {
                return "in " + (in.empty() ? std::string("-") : fmt(in[i])) + " gpu " + fmt(gq[i]) + " cpu " +
                       fmt(cq[i]);
            });
        }
        rows.push_back(t.done(gq.size()));
    };

    // ---- algebra ----
    gpu::normalize(ctx, qs, gq);
    cpu::normalize<double>(qsd, cq);
    quatRow("normalize", qs, false, false);
    gpu::conjugate(ctx, qs, gq);
    cpu::conjugate<double>(qsd, cq);
    quatRow("conjugate", qs, false, false);
    gpu::inverse(ctx, qs, gq);
    cpu::inverse<double>(qsd, cq);
    quatRow("inverse", qs, true, false);
    {
        std::vector<Quat> b(q.rbegin(), q.rend());
        std::vector<Quatd> bd(qdv.rbegin(), qdv.rend());
        gpu::multiply(ctx, q, b, gq);
        cpu::multiply<double>(qdv, bd, cq);
        quatRow("multiply", q, false, false);
        gpu::multiply(ctx, std::span(q).last(1), b, gq);
        cpu::multiply<double>(std::span(qdv).last(1), bd, cq);
        quatRow("multiply (broadcast a)", b, false, false);
    }
    {
        std::uniform_real_distribution<double> u(-10, 10);
        std::vector<Vec3> p(n), gp(n);
        std::vector<Vec3d> pd(n), cp(n);
        for (std::size_t i = 0; i < n; ++i) {
            p[i] = {float(u(rng)), float(u(rng)), float(u(rng))};
            pd[i] = vd(p[i]);
        }
        for (int bc = 0; bc < 2; ++bc) {
            std::span<const Quat> qq = bc ? std::span<const Quat>(q).last(1) : std::span<const Quat>(q);
            std::vector<Quatd> qqd(qq.size());
            for (std::size_t i = 0; i < qq.size(); ++i) qqd[i] = qd(qq[i]);
            gpu::rotate(ctx, qq, p, gp);
            cpu::rotate<double>(qqd, pd, cp);
            Tracker t = track(bc ? "rotate (one q)" : "rotate", kPointRelTol);
            for (std::size_t i = 0; i < n; ++i) {
                double e = compare::point(gp[i], cp[i]);
                t.add(e, i, [&] { return "p " + fmt(p[i]) + " gpu " + fmt(gp[i]) + " cpu " + fmt(cp[i]); });
            }
            rows.push_back(t.done(n));
        }
    }

    // ---- matrices ----
    {
        std::vector<Mat3> gm(n);
        std::vector<Mat3d> cm(n);
        gpu::toMatrix(ctx, qs, gm);
        cpu::toMatrix<double>(qsd, cm);
        Tracker t = track("toMatrix", kMatrixTol);
        for (std::size_t i = 0; i < n; ++i) {
            double e = compare::matrix(gm[i], cm[i]);
            t.add(e, i, [&] { return "q " + fmt(qs[i]) + " gpu " + fmt(gm[i]) + " cpu " + fmt(cm[i]); });
        }
        rows.push_back(t.done(n));
        // fromMatrix on float matrices of the unit inputs (rounded, so not exactly orthogonal).
        std::vector<Mat3> m(n);
        cpu::toMatrix<float>(q, m);
        std::vector<Mat3d> md(n);
        for (std::size_t i = 0; i < n; ++i)
            for (int k = 0; k < 9; ++k) md[i].m[k] = m[i].m[k];
        gpu::fromMatrix(ctx, m, gq);
        cpu::fromMatrix<double>(md, cq);
        Tracker f = track("fromMatrix", kQuatTol);
        for (std::size_t i = 0; i < n; ++i)
            f.add(compare::quat(gq[i], cq[i], true), i,
                  [&] { return "m " + fmt(m[i]) + " gpu " + fmt(gq[i]) + " cpu " + fmt(cq[i]); });
        rows.push_back(f.done(n));
    }

    // ---- rotation vectors and axis-angle ----
    {
        std::vector<Vec3> gv(n);
        std::vector<Vec3d> cv(n);
        gpu::toRotvec(ctx, qs, gv);
        cpu::toRotvec<double>(qsd, cv);
        Tracker t = track("toRotvec", kAngleTol);
        for (std::size_t i = 0; i < n; ++i) {
            double e = compare::rotvec(gv[i], cv[i]);
            t.add(e, i, [&] { return "q " + fmt(qs[i]) + " gpu " + fmt(gv[i]) + " cpu " + fmt(cv[i]); });
        }
        rows.push_back(t.done(n));
        std::vector<Vec3> v(n);
        std::vector<Vec3d> vdv(n);
        std::uniform_real_distribution<double> u(-4, 4);
        for (std::size_t i = 0; i < n; ++i) {
            v[i] = i < n / 2 ? Vec3{float(cv[i].x), float(cv[i].y), float(cv[i].z)}
                             : Vec3{float(u(rng)), float(u(rng)), float(u(rng))};
            vdv[i] = vd(v[i]);
        }
        gpu::fromRotvec(ctx, v, gq);
        cpu::fromRotvec<double>(vdv, cq);
        Tracker f = track("fromRotvec", kQuatTol);
        for (std::size_t i = 0; i < n; ++i)
            f.add(compare::quat(gq[i], cq[i], true), i,
                  [&] { return "v " + fmt(v[i]) + " gpu " + fmt(gq[i]) + " cpu " + fmt(cq[i]); });
        rows.push_back(f.done(n));

        std::vector<AxisAngle> ga(n);
        std::vector<AxisAngled> ca(n);
        gpu::toAxisAngle(ctx, qs, ga);
        cpu::toAxisAngle<double>(qsd, ca);
        Tracker a = track("toAxisAngle", kAngleTol);
        for (std::size_t i = 0; i < n; ++i) {
            double e = compare::axisAngle(ga[i], ca[i]);
            a.add(e, i, [&] { return "q " + fmt(qs[i]) + " gpu " + fmt(ga[i]) + " cpu " + fmt(ca[i]); });
        }
        rows.push_back(a.done(n));
        std::vector<AxisAngle> aa(n);
        std::vector<AxisAngled> aad(n);
        std::uniform_real_distribution<double> ang(-7, 7);
        for (std::size_t i = 0; i < n; ++i) {
            aa[i] = {float(ca[i].x * 2), float(ca[i].y * 2), float(ca[i].z * 2),
                     i % 2 ? float(ca[i].angle) : float(ang(rng))};
            aad[i] = {aa[i].x, aa[i].y, aa[i].z, aa[i].angle};
        }
        gpu::fromAxisAngle(ctx, aa, gq);
        cpu::fromAxisAngle<double>(aad, cq);
        Tracker fa = track("fromAxisAngle", kQuatTol);
        for (std::size_t i = 0; i < n; ++i)
            fa.add(compare::quat(gq[i], cq[i], true), i,
                   [&] { return "a " + fmt(aa[i]) + " gpu " + fmt(gq[i]) + " cpu " + fmt(cq[i]); });
        rows.push_back(fa.done(n));
    }

    // ---- Euler angles, all 24 sequences ----
    {
        std::size_t nseq = 0;
        const EulerSeq* seqs = EulerSeq::all(&nseq);
        Tracker te = track("toEuler (24 sequences)", kAngleTol);
        Tracker tf = track("fromEuler (24 sequences)", kQuatTol);
        std::vector<Vec3> ge(n);
        std::vector<Vec3d> ce(n);
        std::vector<std::uint8_t> gg(n), cg(n);
        for (std::size_t s = 0; s < nseq; ++s) {
            const EulerSeq& seq = seqs[s];
            gpu::toEuler(ctx, q, seq, ge, gg);
            cpu::toEuler<double>(qdv, seq, ce, cg);
            for (std::size_t i = 0; i < n; ++i) {
                double e = compare::euler(ge[i], gg[i], ce[i], cg[i], seq);
                te.add(e, i, [&] {
                    return seq.name() + " q " + fmt(q[i]) + " gpu " + fmt(ge[i]) + (gg[i] ? " (gimbal)" : "") +
                           " cpu " + fmt(ce[i]) + (cg[i] ? " (gimbal)" : "");
                });
            }
            // fromEuler of the reference angles (rounded to float).
            std::vector<Vec3> e(n);
            std::vector<Vec3d> ed(n);
            for (std::size_t i = 0; i < n; ++i) {
                e[i] = {float(ce[i].x), float(ce[i].y), float(ce[i].z)};
                ed[i] = vd(e[i]);
            }
            gpu::fromEuler(ctx, e, seq, gq);
            cpu::fromEuler<double>(ed, seq, cq);
            for (std::size_t i = 0; i < n; ++i)
                tf.add(compare::quat(gq[i], cq[i], true), i, [&] {
                    return seq.name() + " angles " + fmt(e[i]) + " gpu " + fmt(gq[i]) + " cpu " + fmt(cq[i]);
                });
        }
        rows.push_back(te.done(n * nseq));
        rows.push_back(tf.done(n * nseq));
    }
    appendPoseRows(ctx, q, rows);     // poseApply, poseApplyInverse, poseCompose (validate_pose.cpp)
    appendSclerpRows(ctx, q, rows);   // poseSclerp, posePow (validate_pose_motion.cpp)
    genericRows(ctx, qs, rows);       // unary catalog rows without a row above (the pose conversions)
    appendSlerpRows(ctx, opt, rows);  // SLERP, NLERP, keyframe tracks (validate_slerp.cpp)
    appendAlignRows(ctx, opt, rows);  // Horn alignment and rotation means (validate_align.cpp)
    return rows;
}

}  // namespace quatvk
