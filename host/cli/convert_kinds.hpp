// The kinds of rows `quatvk convert` reads and writes (--from / --to): one KindInfo row per kind
// in kKinds (convert_kinds.cpp). Each row says how the kind is spelt, read, converted to
// quaternions and back (GPU, CPU float32, CPU double), checked and written; the numbers per row,
// the --check tolerance and its metric come from the element-wise catalog rows of its conversions
// (host/src/catalog/elementwise.def). Adding a kind is adding a row.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "catalog/catalog.hpp"
#include "commands.hpp"
#include "quatvk/pose.hpp"
#include "quatvk/types.hpp"

namespace quatvk::cli {

/// The rows of float32 items in precision T (the CPU reference's input in float or double).
template <class T> std::vector<QuatT<T>> cast(std::span<const Quat> q) {
    std::vector<QuatT<T>> o(q.size());
    for (std::size_t i = 0; i < q.size(); ++i) o[i] = {T(q[i].x), T(q[i].y), T(q[i].z), T(q[i].w)};
    return o;
}
template <class T> std::vector<Vec3T<T>> cast(std::span<const Vec3> v) {
    std::vector<Vec3T<T>> o(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) o[i] = {T(v[i].x), T(v[i].y), T(v[i].z)};
    return o;
}
template <class T> std::vector<Mat3T<T>> cast(std::span<const Mat3> m) {
    std::vector<Mat3T<T>> o(m.size());
    for (std::size_t i = 0; i < m.size(); ++i)
        for (int k = 0; k < 9; ++k) o[i].m[k] = T(m[i].m[k]);
    return o;
}
template <class T> std::vector<AxisAngleT<T>> cast(std::span<const AxisAngle> a) {
    std::vector<AxisAngleT<T>> o(a.size());
    for (std::size_t i = 0; i < a.size(); ++i) o[i] = {T(a[i].x), T(a[i].y), T(a[i].z), T(a[i].angle)};
    return o;
}

/// One chunk's input: views of the table's float32 rows where they can be used as they are (a
/// float32 .npy: the mapped file itself, imported by the device with no copy), else the copies
/// in the *s vectors. The kind's item type decides which view is used.
struct Inputs {
    std::span<const Quat> q;
    std::span<const Mat3> m;
    std::span<const Vec3> v;  // rotvec, euler (radians), mrp
    std::span<const AxisAngle> a;
    std::vector<Quat> qs;
    std::vector<Mat3> ms;
    std::vector<Vec3> vs;
    std::vector<AxisAngle> as;
    /// The rigid-transform kinds (pose, matrix4, exp, dualquat): their rows, read as copies.
    std::vector<Pose> ps;
    std::vector<Mat4> m4s;
    std::vector<ExpCoords> es;
    std::vector<DualQuat> ds;
    /// --any-matrix: matrices are not checked for being rotations; fromAnyMatrix (scipy's rotation of any matrix)
    bool anyMatrix = false;
};

/// An allocator whose resize() leaves new elements default-initialised (for these trivial types:
/// not written), so an output vector is not zero-filled before the device or the CPU path
/// overwrites every element of it.
template <class T> struct NoInit : std::allocator<T> {
    template <class U> struct rebind { using other = NoInit<U>; };
    NoInit() = default;
    template <class U> NoInit(const NoInit<U>&) noexcept {}
    template <class U> void construct(U* p) noexcept(std::is_nothrow_default_constructible_v<U>) {
        ::new (static_cast<void*>(p)) U;
    }
    template <class U, class... A> void construct(U* p, A&&... a) {
        ::new (static_cast<void*>(p)) U(std::forward<A>(a)...);
    }
};
template <class T> using OutVec = std::vector<T, NoInit<T>>;

/// Everything that comes out of a conversion (the vector of the kind's item type is used; gimbal
/// only by euler).
template <class T> struct Outputs {
    OutVec<QuatT<T>> q;
    OutVec<Mat3T<T>> m;
    OutVec<Vec3T<T>> v;
    OutVec<AxisAngleT<T>> a;
    OutVec<std::uint8_t> gimbal;
    OutVec<PoseT<T>> pose;
    OutVec<Mat4T<T>> m4;
    OutVec<ExpCoordsT<T>> e;
    OutVec<DualQuatT<T>> d;
};

/// How --degrees applies to a kind: not at all, to every number of a row, to a rotation vector
/// (its length reduced modulo 360 degrees first), or to the last number of a row (axis-angle).
enum class Degrees : std::uint8_t { none, each, rotvec, last };

/// One kind of `quatvk convert`.
struct KindInfo {
    const char* name;         ///< as --from / --to spell it
    const char* description;  ///< what its rows are, for the input's error messages
    const char* checkWhat;    ///< what --check measures, for its report
    catalog::Op toQuat;       ///< the catalog row kind -> quaternions (quat: normalize)
    catalog::Op fromQuat;     ///< the catalog row quaternions -> kind (quat: normalize)
    catalog::Metric metric;   ///< the --check measure (the fromQuat row's, but quat: canonical sign)
    Degrees degrees;
    bool quaternion;  ///< the quat kind itself: the others convert its rows as they are
    bool euler;       ///< takes --seq (and reports gimbal lock)
    /// The chunk's rows into `in` (angles in radians), checking what the kind requires.
    void (*read)(const Table& t, bool degrees, Inputs& in);
    void (*toQuatGpu)(Context& ctx, const Inputs& in, const EulerSeq& seq, OutVec<Quat>& q);
    /// On the CPU reference, in precision float (--device cpu) or double (--check).
    void (*toQuatF)(const Inputs& in, const EulerSeq& seq, std::vector<Quat>& q);
    void (*toQuatD)(const Inputs& in, const EulerSeq& seq, std::vector<Quatd>& q);
    void (*fromQuatGpu)(Context& ctx, std::span<const Quat> q, const EulerSeq& seq, Outputs<float>& out);
    void (*fromQuatF)(std::span<const Quat> q, const EulerSeq& seq, Outputs<float>& out);
    void (*fromQuatD)(std::span<const Quatd> q, const EulerSeq& seq, Outputs<double>& out);
    /// A rigid-transform kind: converted through poses (the *Pose* functions; the *Quat* ones are
    /// null), only to and from the other rigid-transform kinds. toQuat / fromQuat name its catalog
    /// rows kind -> pose and pose -> kind.
    bool rigid = false;
    void (*toPoseGpu)(Context& ctx, const Inputs& in, OutVec<Pose>& p) = nullptr;
    void (*toPoseF)(const Inputs& in, std::vector<Pose>& p) = nullptr;
    void (*toPoseD)(const Inputs& in, std::vector<Posed>& p) = nullptr;
    void (*fromPoseGpu)(Context& ctx, std::span<const Pose> p, Outputs<float>& out) = nullptr;
    void (*fromPoseF)(std::span<const Pose> p, Outputs<float>& out) = nullptr;
    void (*fromPoseD)(std::span<const Posed> p, Outputs<double>& out) = nullptr;

    /// Numbers per row (the item type of its catalog conversion from quaternions).
    std::size_t columns() const { return catalog::floats(catalog::entry(fromQuat).out); }
    /// The --check tolerance (the bound of that catalog row).
    double tolerance() const { return catalog::entry(fromQuat).tolerance; }
    catalog::Item item() const { return catalog::entry(fromQuat).out; }
};

/// Every kind, in the order the help lists them.
std::span<const KindInfo> kinds();
/// The kind named s; UsageError naming the option and the kinds otherwise.
const KindInfo& parseKind(const std::string& s, const char* opt);
/// "quat, matrix, ..." (sep between names, last before the final name).
std::string kindNames(const char* sep, const char* last);

/// Adds one chunk's --check errors of kind k to `c`; `base` is the index of the chunk's first row.
void checkRows(const KindInfo& k, const Outputs<float>& got, const Outputs<double>& ref, const EulerSeq& seq,
               const std::string& source, Checker& c, std::size_t base);
/// The rows of `o` as floats: a view of o itself where the values go out as they are, else
/// converted (radians to degrees) into `f`.
std::span<const float> flatten(const KindInfo& k, const Outputs<float>& o, bool degrees, std::vector<float>& f);

}  // namespace quatvk::cli
