// The kinds of `quatvk convert`: the table kKinds (convert_kinds.hpp says what a row holds).
#include "convert_kinds.hpp"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <numbers>

#include "catalog/metric.hpp"
#include "quatvk/any_matrix.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/pose.hpp"

namespace quatvk::cli {
namespace {

using catalog::Op;

// ---- reading -------------------------------------------------------------------------------------

void readQuats(const Table& t, bool, Inputs& in) { in.q = quatsView(t, in.qs); }
void readMatrices(const Table& t, bool, Inputs& in) { in.m = matricesView(t, in.ms, !in.anyMatrix); }

/// Three numbers per row; with --degrees scaled in a copy, reduced modulo 360 degrees in double
/// first (types.hpp): each angle (D = each) or the rotation vector's length (D = rotvec).
template <Degrees D> void readVec3(const Table& t, bool degrees, Inputs& in) {
    in.v = vec3View(t, in.vs);
    if constexpr (D != Degrees::none) {
        if (!degrees) return;
        if (in.vs.empty()) in.vs.assign(in.v.begin(), in.v.end());
        for (auto& v : in.vs)
            v = D == Degrees::rotvec ? rotvecRadiansFromDegrees(v.x, v.y, v.z)
                                     : Vec3{radiansFromDegrees(v.x), radiansFromDegrees(v.y), radiansFromDegrees(v.z)};
        in.v = in.vs;
    }
}

void readAxisAngles(const Table& t, bool degrees, Inputs& in) {
    static_assert(sizeof(AxisAngle) == 4 * sizeof(float) && alignof(AxisAngle) == alignof(float));
    const bool view = !degrees && !t.f32.empty() && t.cols == 4 && t.f32.size() == t.rows * 4 &&
                      reinterpret_cast<std::uintptr_t>(t.f32.data()) % alignof(AxisAngle) == 0;
    in.as.clear();
    if (view) {
        in.a = {reinterpret_cast<const AxisAngle*>(t.f32.data()), t.rows};
    } else {
        in.as.resize(t.rows);
        for (std::size_t r = 0; r < t.rows; ++r)
            in.as[r] = {float(t.at(r, 0)), float(t.at(r, 1)), float(t.at(r, 2)),
                        degrees ? radiansFromDegrees(t.at(r, 3)) : float(t.at(r, 3))};
        in.a = in.as;
    }
    for (std::size_t r = 0; r < in.a.size(); ++r)
        if (in.a[r].x == 0 && in.a[r].y == 0 && in.a[r].z == 0 && in.a[r].angle != 0)
            throw InputError(t.where(r, 0) + ": axis is zero but the angle is not; the rotation is undefined");
}

// ---- the element types ------------------------------------------------------------------------------

/// The input view of item type I.
template <class I> std::span<const I> view(const Inputs& in) {
    if constexpr (std::is_same_v<I, Quat>) return in.q;
    else if constexpr (std::is_same_v<I, Mat3>) return in.m;
    else if constexpr (std::is_same_v<I, Vec3>) return in.v;
    else return in.a;
}
/// The output vector of item type O (in precision T).
template <class O, class T> auto& slot(Outputs<T>& o) {
    if constexpr (std::is_same_v<O, Quat>) return o.q;
    else if constexpr (std::is_same_v<O, Mat3>) return o.m;
    else if constexpr (std::is_same_v<O, Vec3>) return o.v;
    else return o.a;
}

// ---- conversions -------------------------------------------------------------------------------------

/// Quaternions: normalised, with the canonical sign (w >= 0).
void quatToQuatGpu(Context& ctx, const Inputs& in, const EulerSeq&, OutVec<Quat>& q) {
    q.resize(in.q.size());
    gpu::normalize(ctx, in.q, q);
    for (auto& e : q) e = cpu::canonical(e);
}
template <class T> void quatToQuatCpu(const Inputs& in, const EulerSeq&, std::vector<QuatT<T>>& q) {
    auto qq = cast<T>(in.q);
    q.resize(qq.size());
    cpu::normalize<T>(qq, q);
    for (auto& e : q) e = cpu::canonical(e);
}
void quatFromQuatGpu(Context&, std::span<const Quat> q, const EulerSeq&, Outputs<float>& out) {
    out.q.assign(q.begin(), q.end());
}
template <class T> void quatFromQuatCpu(std::span<const QuatT<T>> q, const EulerSeq&, Outputs<T>& out) {
    out.q.assign(q.begin(), q.end());
}

/// The three conversions (GPU, CPU float, CPU double) of a kind whose rows are items I (O) converted
/// to (from) quaternions by the unary catalog operation `api` (gpu::api, cpu::api<T>).
#define QVK_KIND_TO(I, api)                                                \
    [](Context& ctx, const Inputs& in, const EulerSeq&, OutVec<Quat>& q) { \
        q.resize(view<I>(in).size());                                      \
        gpu::api(ctx, view<I>(in), q);                                     \
    },                                                                     \
        [](const Inputs& in, const EulerSeq&, std::vector<Quat>& q) {      \
            auto x = cast<float>(view<I>(in));                             \
            q.resize(x.size());                                            \
            cpu::api<float>(x, q);                                         \
        },                                                                 \
        [](const Inputs& in, const EulerSeq&, std::vector<Quatd>& q) {     \
            auto x = cast<double>(view<I>(in));                            \
            q.resize(x.size());                                            \
            cpu::api<double>(x, q);                                        \
        }
#define QVK_KIND_FROM(O, api)                                                         \
    [](Context& ctx, std::span<const Quat> q, const EulerSeq&, Outputs<float>& out) { \
        slot<O>(out).resize(q.size());                                                \
        gpu::api(ctx, q, slot<O>(out));                                               \
    },                                                                                \
        [](std::span<const Quat> q, const EulerSeq&, Outputs<float>& out) {           \
            slot<O>(out).resize(q.size());                                            \
            cpu::api<float>(q, slot<O>(out));                                         \
        },                                                                            \
        [](std::span<const Quatd> q, const EulerSeq&, Outputs<double>& out) {         \
            slot<O>(out).resize(q.size());                                            \
            cpu::api<double>(q, slot<O>(out));                                        \
        }

void eulerToQuatGpu(Context& ctx, const Inputs& in, const EulerSeq& seq, OutVec<Quat>& q) {
    q.resize(in.v.size());
    gpu::fromEuler(ctx, in.v, seq, q);
}
template <class T> void eulerToQuatCpu(const Inputs& in, const EulerSeq& seq, std::vector<QuatT<T>>& q) {
    auto v = cast<T>(in.v);
    q.resize(v.size());
    cpu::fromEuler<T>(v, seq, q);
}
void eulerFromQuatGpu(Context& ctx, std::span<const Quat> q, const EulerSeq& seq, Outputs<float>& out) {
    out.v.resize(q.size());
    out.gimbal.resize(q.size());
    gpu::toEuler(ctx, q, seq, out.v, out.gimbal);
}
template <class T> void eulerFromQuatCpu(std::span<const QuatT<T>> q, const EulerSeq& seq, Outputs<T>& out) {
    out.v.resize(q.size());
    out.gimbal.resize(q.size());
    cpu::toEuler<T>(q, seq, out.v, out.gimbal);
}

// ---- rigid transforms (through poses) ------------------------------------------------------------------

/// N finite numbers a row into items of N floats; InputError naming the cell otherwise.
template <class I> void readRows(const Table& t, std::vector<I>& out) {
    constexpr std::size_t n = sizeof(I) / sizeof(float);
    out.resize(t.rows);
    for (std::size_t r = 0; r < t.rows; ++r) {
        float f[n];
        for (std::size_t c = 0; c < n; ++c) {
            const double x = t.at(r, c);
            if (!std::isfinite(x)) throw InputError(t.where(r, c) + ": not a finite number");
            f[c] = float(x);
        }
        std::memcpy(&out[r], f, sizeof f);
    }
}
void readPoses(const Table& t, bool, Inputs& in) {
    readRows(t, in.ps);
    for (std::size_t r = 0; r < t.rows; ++r) {
        const Quat& q = in.ps[r].q;
        if (q.x == 0 && q.y == 0 && q.z == 0 && q.w == 0)
            throw InputError(t.where(r) + ": the quaternion (x,y,z,w) of the pose is zero; it is not a rotation");
    }
}
void readMatrices4(const Table& t, bool, Inputs& in) {
    readRows(t, in.m4s);
    for (std::size_t r = 0; r < t.rows; ++r) {
        const float* e = in.m4s[r].m;
        if (!(e[12] == 0 && e[13] == 0 && e[14] == 0 && e[15] == 1))
            throw InputError(t.where(r) + ": the last row of the 4x4 matrix must be 0 0 0 1 (a rigid transform)");
        const double det = double(e[0]) * (double(e[5]) * e[10] - double(e[6]) * e[9]) -
                           double(e[1]) * (double(e[4]) * e[10] - double(e[6]) * e[8]) +
                           double(e[2]) * (double(e[4]) * e[9] - double(e[5]) * e[8]);
        if (!(det > 0)) {
            char b[64];
            std::snprintf(b, sizeof b, "%.9g", det);
            throw InputError(t.where(r) + ": the 3x3 part has determinant " + b +
                             " (<= 0: a reflection or singular, not a rotation)");
        }
    }
}
void readExpCoords(const Table& t, bool, Inputs& in) { readRows(t, in.es); }
void readDualQuats(const Table& t, bool, Inputs& in) {
    readRows(t, in.ds);
    for (std::size_t r = 0; r < t.rows; ++r) {
        const Quat& q = in.ds[r].real;
        if (q.x == 0 && q.y == 0 && q.z == 0 && q.w == 0)
            throw InputError(t.where(r) +
                             ": the real part of the dual quaternion is zero; it is not a rigid transform");
    }
}

/// A pose row as the pivot: its quaternion normalised with the canonical sign (w >= 0), as the
/// quat kind's, in precision T.
template <class T> PoseT<T> pivotPose(const Pose& p) {
    const double n =
        std::sqrt(double(p.q.x) * p.q.x + double(p.q.y) * p.q.y + double(p.q.z) * p.q.z + double(p.q.w) * p.q.w);
    Quatd q{p.q.x / n, p.q.y / n, p.q.z / n, p.q.w / n};
    q = cpu::canonical(q);
    return {{T(q.x), T(q.y), T(q.z), T(q.w)}, {T(p.t.x), T(p.t.y), T(p.t.z)}};
}
template <class T> void poseToPose(const Inputs& in, std::vector<PoseT<T>>& p) {
    p.resize(in.ps.size());
    for (std::size_t i = 0; i < p.size(); ++i) p[i] = pivotPose<T>(in.ps[i]);
}
template <class T> void poseFromPose(std::span<const PoseT<T>> p, Outputs<T>& out) {
    out.pose.assign(p.begin(), p.end());
}

/// The rows of a rigid kind as items of precision T.
template <class T, class I> auto castItems(const std::vector<I>& v) {
    using D = std::conditional_t<std::is_same_v<I, Mat4>, Mat4T<T>,
                                 std::conditional_t<std::is_same_v<I, ExpCoords>, ExpCoordsT<T>, DualQuatT<T>>>;
    constexpr std::size_t n = sizeof(I) / sizeof(float);
    std::vector<D> o(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
        const float* f = reinterpret_cast<const float*>(&v[i]);
        T* d = reinterpret_cast<T*>(&o[i]);
        for (std::size_t c = 0; c < n; ++c) d[c] = T(f[c]);
    }
    return o;
}
template <class I> const std::vector<I>& rows(const Inputs& in) {
    if constexpr (std::is_same_v<I, Mat4>) return in.m4s;
    else if constexpr (std::is_same_v<I, ExpCoords>) return in.es;
    else return in.ds;
}
template <class O, class T> auto& poseSlot(Outputs<T>& o) {
    if constexpr (std::is_same_v<O, Mat4>) return o.m4;
    else if constexpr (std::is_same_v<O, ExpCoords>) return o.e;
    else return o.d;
}
/// The conversions (GPU, CPU float, CPU double) of a rigid kind of items I to poses and back.
#define QVK_RIGID_TO(I, api)                                                      \
    [](Context& ctx, const Inputs& in, OutVec<Pose>& p) {                         \
        p.resize(rows<I>(in).size());                                             \
        gpu::api(ctx, std::span<const I>(rows<I>(in)), std::span<Pose>(p));       \
    },                                                                            \
        [](const Inputs& in, std::vector<Pose>& p) {                              \
            p.resize(rows<I>(in).size());                                         \
            cpu::api<float>(std::span<const I>(rows<I>(in)), std::span<Pose>(p)); \
        },                                                                        \
        [](const Inputs& in, std::vector<Posed>& p) {                             \
            auto x = castItems<double>(rows<I>(in));                              \
            p.resize(x.size());                                                   \
            cpu::api<double>(x, p);                                               \
        }
#define QVK_RIGID_FROM(O, api)                                       \
    [](Context& ctx, std::span<const Pose> p, Outputs<float>& out) { \
        poseSlot<O>(out).resize(p.size());                           \
        gpu::api(ctx, p, poseSlot<O>(out));                          \
    },                                                               \
        [](std::span<const Pose> p, Outputs<float>& out) {           \
            poseSlot<O>(out).resize(p.size());                       \
            cpu::api<float>(p, poseSlot<O>(out));                    \
        },                                                           \
        [](std::span<const Posed> p, Outputs<double>& out) {         \
            poseSlot<O>(out).resize(p.size());                       \
            cpu::api<double>(p, poseSlot<O>(out));                   \
        }
#define QVK_NO_QUAT nullptr, nullptr, nullptr, nullptr, nullptr, nullptr

// clang-format off
/// The kinds. toQuat / fromQuat name the catalog rows whose item types, tolerance and metric the
/// kind has; the conversions call the same operations.
const KindInfo kKinds[] = {
    {"quat", "quaternions (x,y,z,w)", "quaternion components", Op::normalize, Op::normalize,
     catalog::Metric::quat_w,  // the output has the canonical sign, as the fromX rows
     Degrees::none, true, false, readQuats, quatToQuatGpu, quatToQuatCpu<float>, quatToQuatCpu<double>,
     quatFromQuatGpu, quatFromQuatCpu<float>, quatFromQuatCpu<double>},
    {"matrix", "rotation matrices (9 numbers, row-major)", "matrix entries", Op::fromMatrix, Op::toMatrix,
     catalog::entry(Op::toMatrix).metric, Degrees::none, false, false, readMatrices,
     // --any-matrix: scipy's rotation of any finite matrix (quatvk/any_matrix.hpp) instead
     [](Context& ctx, const Inputs& in, const EulerSeq&, OutVec<Quat>& q) {
         q.resize(in.m.size());
         if (in.anyMatrix) gpu::fromAnyMatrix(ctx, in.m, q);
         else gpu::fromMatrix(ctx, in.m, q);
     },
     [](const Inputs& in, const EulerSeq&, std::vector<Quat>& q) {
         auto x = cast<float>(in.m);
         q.resize(x.size());
         if (in.anyMatrix) cpu::fromAnyMatrix<float>(x, q);
         else cpu::fromMatrix<float>(x, q);
     },
     [](const Inputs& in, const EulerSeq&, std::vector<Quatd>& q) {
         auto x = cast<double>(in.m);
         q.resize(x.size());
         if (in.anyMatrix) cpu::fromAnyMatrix<double>(x, q);
         else cpu::fromMatrix<double>(x, q);
     },
     QVK_KIND_FROM(Mat3, toMatrix)},
    {"rotvec", "rotation vectors (x,y,z)", "rotation vectors (rad)", Op::fromRotvec, Op::toRotvec,
     catalog::entry(Op::toRotvec).metric, Degrees::rotvec, false, false, readVec3<Degrees::rotvec>,
     QVK_KIND_TO(Vec3, fromRotvec), QVK_KIND_FROM(Vec3, toRotvec)},
    {"axis-angle", "axis-angle rows (ax,ay,az,angle)", "axis-angle", Op::fromAxisAngle, Op::toAxisAngle,
     catalog::entry(Op::toAxisAngle).metric, Degrees::last, false, false, readAxisAngles,
     QVK_KIND_TO(AxisAngle, fromAxisAngle), QVK_KIND_FROM(AxisAngle, toAxisAngle)},
    {"euler", "Euler angles (3 per row)", "Euler angles (rad)", Op::fromEuler, Op::toEuler,
     catalog::entry(Op::toEuler).metric, Degrees::each, false, true, readVec3<Degrees::each>, eulerToQuatGpu,
     eulerToQuatCpu<float>, eulerToQuatCpu<double>, eulerFromQuatGpu, eulerFromQuatCpu<float>,
     eulerFromQuatCpu<double>},
    {"mrp", "modified Rodrigues parameters (x,y,z)", "MRP components", Op::fromMrp, Op::toMrp,
     catalog::entry(Op::toMrp).metric, Degrees::none, false, false, readVec3<Degrees::none>,
     QVK_KIND_TO(Vec3, fromMrp), QVK_KIND_FROM(Vec3, toMrp)},
    // Rigid transforms (toQuat / fromQuat: the rows kind -> pose and pose -> kind; the pose kind
    // names poseFromMatrix4 for its item type, Pose).
    {"pose", "poses (x,y,z,w,tx,ty,tz)", "pose components", Op::poseFromMatrix4, Op::poseFromMatrix4,
     catalog::Metric::pose, Degrees::none, false, false, readPoses, QVK_NO_QUAT, true,
     [](Context&, const Inputs& in, OutVec<Pose>& p) {
         p.resize(in.ps.size());
         for (std::size_t i = 0; i < p.size(); ++i) p[i] = pivotPose<float>(in.ps[i]);
     },
     poseToPose<float>, poseToPose<double>,
     [](Context&, std::span<const Pose> p, Outputs<float>& out) { out.pose.assign(p.begin(), p.end()); },
     poseFromPose<float>, poseFromPose<double>},
    {"matrix4", "4x4 matrices (16 numbers, row-major, last row 0 0 0 1)", "4x4 matrix entries",
     Op::poseFromMatrix4, Op::poseToMatrix4, catalog::entry(Op::poseToMatrix4).metric, Degrees::none, false, false,
     readMatrices4, QVK_NO_QUAT, true, QVK_RIGID_TO(Mat4, poseFromMatrix4), QVK_RIGID_FROM(Mat4, poseToMatrix4)},
    {"exp", "exponential coordinates (rotation vector, then J_l^-1 t: 6 numbers)", "exponential coordinates",
     Op::poseFromExpCoords, Op::poseToExpCoords, catalog::entry(Op::poseToExpCoords).metric, Degrees::none, false,
     false, readExpCoords, QVK_NO_QUAT, true, QVK_RIGID_TO(ExpCoords, poseFromExpCoords),
     QVK_RIGID_FROM(ExpCoords, poseToExpCoords)},
    {"dualquat", "dual quaternions (real x,y,z,w, then dual x,y,z,w)", "dual quaternion components",
     Op::poseFromDualQuat, Op::poseToDualQuat, catalog::entry(Op::poseToDualQuat).metric, Degrees::none, false, false,
     readDualQuats, QVK_NO_QUAT, true, QVK_RIGID_TO(DualQuat, poseFromDualQuat),
     QVK_RIGID_FROM(DualQuat, poseToDualQuat)},
};
// clang-format on

/// The error of output row i against its reference by the kind's metric.
template <class O>
void addErrors(const KindInfo& k, const OutVec<O>& got, const auto& ref, const std::string& source, Checker& c,
               std::size_t base) {
    for (std::size_t i = 0; i < got.size(); ++i) c.add(catalog::errorOf(k.metric, got[i], ref[i]), base + i, source);
}

}  // namespace

std::span<const KindInfo> kinds() { return kKinds; }

std::string kindNames(const char* sep, const char* last) {
    std::string s;
    const auto all = kinds();
    for (std::size_t i = 0; i < all.size(); ++i)
        s += std::string(i == 0 ? "" : i + 1 == all.size() ? last : sep) + all[i].name;
    return s;
}

const KindInfo& parseKind(const std::string& s, const char* opt) {
    for (const KindInfo& k : kinds())
        if (s == k.name) return k;
    throw UsageError(std::string("--") + opt + ": unknown kind '" + s + "' (expected " + kindNames(", ", " or ") + ")");
}

void checkRows(const KindInfo& k, const Outputs<float>& got, const Outputs<double>& ref, const EulerSeq& seq,
               const std::string& source, Checker& c, std::size_t base) {
    if (k.euler) {
        for (std::size_t i = 0; i < got.v.size(); ++i)
            c.add(compare::euler(got.v[i], got.gimbal[i], ref.v[i], ref.gimbal[i], seq), base + i, source);
        return;
    }
    switch (k.item()) {
        case catalog::Item::quat: addErrors(k, got.q, ref.q, source, c, base); break;
        case catalog::Item::mat3: addErrors(k, got.m, ref.m, source, c, base); break;
        case catalog::Item::vec3: addErrors(k, got.v, ref.v, source, c, base); break;
        case catalog::Item::axis_angle: addErrors(k, got.a, ref.a, source, c, base); break;
        case catalog::Item::pose: addErrors(k, got.pose, ref.pose, source, c, base); break;
        case catalog::Item::mat4: addErrors(k, got.m4, ref.m4, source, c, base); break;
        case catalog::Item::exp_coords: addErrors(k, got.e, ref.e, source, c, base); break;
        case catalog::Item::dual_quat: addErrors(k, got.d, ref.d, source, c, base); break;
        case catalog::Item::none: break;
    }
}

std::span<const float> flatten(const KindInfo& k, const Outputs<float>& o, bool degrees, std::vector<float>& f) {
    auto floats = [](const auto& v, std::size_t per) {
        return std::span<const float>(reinterpret_cast<const float*>(v.data()), v.size() * per);
    };
    static_assert(sizeof(Mat3) == 36 && sizeof(Vec3) == 12 && sizeof(AxisAngle) == 16);
    const bool scale = degrees && k.degrees != Degrees::none;
    const float d = float(180.0 / std::numbers::pi);
    switch (k.item()) {
        case catalog::Item::quat: return floats(o.q, 4);
        case catalog::Item::mat3: return floats(o.m, 9);
        case catalog::Item::vec3:
            if (!scale) return floats(o.v, 3);
            f.clear();
            for (auto& v : o.v) f.insert(f.end(), {v.x * d, v.y * d, v.z * d});
            return f;
        case catalog::Item::axis_angle:
            if (!scale) return floats(o.a, 4);
            f.clear();
            for (auto& a : o.a) f.insert(f.end(), {a.x, a.y, a.z, a.angle * d});
            return f;
        case catalog::Item::pose: return floats(o.pose, 7);
        case catalog::Item::mat4: return floats(o.m4, 16);
        case catalog::Item::exp_coords: return floats(o.e, 6);
        case catalog::Item::dual_quat: return floats(o.d, 8);
        case catalog::Item::none: break;
    }
    return {};
}

}  // namespace quatvk::cli
