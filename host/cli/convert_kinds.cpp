// The kinds of `quatvk convert`: the table kKinds (convert_kinds.hpp says what a row holds).
#include "convert_kinds.hpp"

#include <cstdint>
#include <numbers>

#include "catalog/metric.hpp"
#include "quatvk/any_matrix.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/ops.hpp"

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
        case catalog::Item::none: break;
    }
    return {};
}

}  // namespace quatvk::cli
