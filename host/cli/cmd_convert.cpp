// quatvk convert / compose / rotate.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <span>
#include <type_traits>
#include <utility>

#include "commands.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/any_matrix.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/tolerances.hpp"

namespace quatvk::cli {
namespace {

enum class Kind { quat, matrix, rotvec, axisAngle, euler };

Kind parseKind(const std::string& s, const char* opt) {
    if (s == "quat") return Kind::quat;
    if (s == "matrix") return Kind::matrix;
    if (s == "rotvec") return Kind::rotvec;
    if (s == "axis-angle") return Kind::axisAngle;
    if (s == "euler") return Kind::euler;
    throw UsageError(std::string("--") + opt + ": unknown kind '" + s +
                     "' (expected quat, matrix, rotvec, axis-angle or euler)");
}

std::size_t columns(Kind k) {
    switch (k) {
        case Kind::quat: return 4;
        case Kind::matrix: return 9;
        case Kind::rotvec: return 3;
        case Kind::axisAngle: return 4;
        case Kind::euler: return 3;
    }
    return 0;
}

const char* describe(Kind k) {
    switch (k) {
        case Kind::quat: return "quaternions (x,y,z,w)";
        case Kind::matrix: return "rotation matrices (9 numbers, row-major)";
        case Kind::rotvec: return "rotation vectors (x,y,z)";
        case Kind::axisAngle: return "axis-angle rows (ax,ay,az,angle)";
        case Kind::euler: return "Euler angles (3 per row)";
    }
    return "";
}

/// One chunk's input: views of the table's float32 rows where they can be used as they are (a
/// float32 .npy: the mapped file itself, imported by the device with no copy), else the copies
/// in the *s vectors.
struct Inputs {
    std::span<const Quat> q;
    std::span<const Mat3> m;
    std::span<const Vec3> v;  // rotvec or euler (radians)
    std::span<const AxisAngle> a;
    std::vector<Quat> qs;
    std::vector<Mat3> ms;
    std::vector<Vec3> vs;
    std::vector<AxisAngle> as;
    bool anyMatrix = false;  ///< --any-matrix: matrices are not checked, fromAnyMatrix (scipy's rotation of any matrix)
};

/// Reads the input of `kind` (angles converted to radians), checking what rotations require.
void readInputs(const Table& t, Kind kind, bool degrees, bool anyMatrix, Inputs& in) {
    in.q = {};
    in.m = {};
    in.v = {};
    in.a = {};
    in.anyMatrix = anyMatrix;
    switch (kind) {
        case Kind::quat: in.q = quatsView(t, in.qs); break;
        case Kind::matrix: in.m = matricesView(t, in.ms, !anyMatrix); break;
        case Kind::rotvec:
        case Kind::euler:
            in.v = vec3View(t, in.vs);
            if (degrees) {  // scaled in a copy, reduced modulo 360 degrees in double first (types.hpp)
                if (in.vs.empty()) in.vs.assign(in.v.begin(), in.v.end());
                for (auto& v : in.vs)
                    v = kind == Kind::rotvec
                            ? rotvecRadiansFromDegrees(v.x, v.y, v.z)
                            : Vec3{radiansFromDegrees(v.x), radiansFromDegrees(v.y), radiansFromDegrees(v.z)};
                in.v = in.vs;
            }
            break;
        case Kind::axisAngle: {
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
            break;
        }
    }
}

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

/// Everything that comes out of a conversion (one of the vectors is used).
template <class T> struct Outputs {
    OutVec<QuatT<T>> q;
    OutVec<Mat3T<T>> m;
    OutVec<Vec3T<T>> v;
    OutVec<AxisAngleT<T>> a;
    OutVec<std::uint8_t> gimbal;
};

/// The conversion on the CPU reference in precision T (float: --device cpu; double: --check).
template <class T> Outputs<T> convertCpu(const Inputs& in, Kind from, Kind to, const EulerSeq& seq) {
    std::vector<QuatT<T>> q;
    switch (from) {
        case Kind::quat: {
            auto qq = cast<T>(in.q);
            q.resize(qq.size());
            cpu::normalize<T>(qq, q);
            for (auto& e : q) e = cpu::canonical(e);
            break;
        }
        case Kind::matrix: {
            std::vector<Mat3T<T>> m(in.m.size());
            for (std::size_t i = 0; i < m.size(); ++i)
                for (int k = 0; k < 9; ++k) m[i].m[k] = T(in.m[i].m[k]);
            q.resize(m.size());
            if (in.anyMatrix) cpu::fromAnyMatrix<T>(m, q);
            else cpu::fromMatrix<T>(m, q);
            break;
        }
        case Kind::rotvec: {
            auto v = cast<T>(in.v);
            q.resize(v.size());
            cpu::fromRotvec<T>(v, q);
            break;
        }
        case Kind::axisAngle: {
            std::vector<AxisAngleT<T>> a(in.a.size());
            for (std::size_t i = 0; i < a.size(); ++i)
                a[i] = {T(in.a[i].x), T(in.a[i].y), T(in.a[i].z), T(in.a[i].angle)};
            q.resize(a.size());
            cpu::fromAxisAngle<T>(a, q);
            break;
        }
        case Kind::euler: {
            auto v = cast<T>(in.v);
            q.resize(v.size());
            cpu::fromEuler<T>(v, seq, q);
            break;
        }
    }
    Outputs<T> out;
    const std::size_t n = q.size();
    switch (to) {
        case Kind::quat: out.q.assign(q.begin(), q.end()); break;
        case Kind::matrix:
            out.m.resize(n);
            cpu::toMatrix<T>(q, out.m);
            break;
        case Kind::rotvec:
            out.v.resize(n);
            cpu::toRotvec<T>(q, out.v);
            break;
        case Kind::axisAngle:
            out.a.resize(n);
            cpu::toAxisAngle<T>(q, out.a);
            break;
        case Kind::euler:
            out.v.resize(n);
            out.gimbal.resize(n);
            cpu::toEuler<T>(q, seq, out.v, out.gimbal);
            break;
    }
    return out;
}

Outputs<float> convertGpu(Context& ctx, const Inputs& in, Kind from, Kind to, const EulerSeq& seq) {
    Outputs<float> out;
    // Quaternions to matrices, rotation vectors, axis-angle or Euler angles: converted as they
    // are, with no normalising pass. Each gives the rotation of q/|q|, and the same result for q
    // and -q (toMatrix: every term is a product of two components; toRotvec, toAxisAngle, toEuler:
    // the w >= 0 representative, bit for bit the same angles for -q).
    if (from == Kind::quat && to != Kind::quat) {
        const std::size_t n = in.q.size();
        if (to == Kind::matrix) {
            out.m.resize(n);
            gpu::toMatrix(ctx, in.q, out.m);
        } else if (to == Kind::rotvec) {
            out.v.resize(n);
            gpu::toRotvec(ctx, in.q, out.v);
        } else if (to == Kind::axisAngle) {
            out.a.resize(n);
            gpu::toAxisAngle(ctx, in.q, out.a);
        } else {
            out.v.resize(n);
            out.gimbal.resize(n);
            gpu::toEuler(ctx, in.q, seq, out.v, out.gimbal);
        }
        return out;
    }
    OutVec<Quat> q;
    switch (from) {
        case Kind::quat:  // normalised, with the canonical sign (w >= 0)
            q.resize(in.q.size());
            gpu::normalize(ctx, in.q, q);
            for (auto& e : q) e = cpu::canonical(e);
            break;
        case Kind::matrix:
            q.resize(in.m.size());
            if (in.anyMatrix) gpu::fromAnyMatrix(ctx, in.m, q);
            else gpu::fromMatrix(ctx, in.m, q);
            break;
        case Kind::rotvec:
            q.resize(in.v.size());
            gpu::fromRotvec(ctx, in.v, q);
            break;
        case Kind::axisAngle:
            q.resize(in.a.size());
            gpu::fromAxisAngle(ctx, in.a, q);
            break;
        case Kind::euler:
            q.resize(in.v.size());
            gpu::fromEuler(ctx, in.v, seq, q);
            break;
    }
    const std::size_t n = q.size();
    switch (to) {
        case Kind::quat: out.q = std::move(q); break;
        case Kind::matrix:
            out.m.resize(n);
            gpu::toMatrix(ctx, q, out.m);
            break;
        case Kind::rotvec:
            out.v.resize(n);
            gpu::toRotvec(ctx, q, out.v);
            break;
        case Kind::axisAngle:
            out.a.resize(n);
            gpu::toAxisAngle(ctx, q, out.a);
            break;
        case Kind::euler:
            out.v.resize(n);
            out.gimbal.resize(n);
            gpu::toEuler(ctx, q, seq, out.v, out.gimbal);
            break;
    }
    return out;
}

Checker makeChecker(Kind to) {
    switch (to) {
        case Kind::quat: return Checker("quaternion components", kQuatTol);
        case Kind::matrix: return Checker("matrix entries", kMatrixTol);
        case Kind::rotvec: return Checker("rotation vectors (rad)", kAngleTol);
        case Kind::axisAngle: return Checker("axis-angle", kAngleTol);
        case Kind::euler: break;
    }
    return Checker("Euler angles (rad)", kAngleTol);
}

/// Adds one chunk's errors to `c`; `base` is the index of the chunk's first row in the input.
void checkConversion(const Outputs<float>& got, const Outputs<double>& ref, Kind to, const EulerSeq& seq,
                     const std::string& source, Checker& c, std::size_t base) {
    switch (to) {
        case Kind::quat:
            for (std::size_t i = 0; i < got.q.size(); ++i)
                c.add(compare::quat(got.q[i], ref.q[i], true), base + i, source);
            break;
        case Kind::matrix:
            for (std::size_t i = 0; i < got.m.size(); ++i) c.add(compare::matrix(got.m[i], ref.m[i]), base + i, source);
            break;
        case Kind::rotvec:
            for (std::size_t i = 0; i < got.v.size(); ++i) c.add(compare::rotvec(got.v[i], ref.v[i]), base + i, source);
            break;
        case Kind::axisAngle:
            for (std::size_t i = 0; i < got.a.size(); ++i)
                c.add(compare::axisAngle(got.a[i], ref.a[i]), base + i, source);
            break;
        case Kind::euler:
            for (std::size_t i = 0; i < got.v.size(); ++i)
                c.add(compare::euler(got.v[i], got.gimbal[i], ref.v[i], ref.gimbal[i], seq), base + i, source);
            break;
    }
}

/// The rows of `o` as floats: a view of o itself where the values go out as they are
/// (quaternions, matrices, radians), else converted into `f`.
std::span<const float> flatten(const Outputs<float>& o, Kind to, bool degrees, std::vector<float>& f) {
    auto floats = [](const auto& v, std::size_t per) {
        return std::span<const float>(reinterpret_cast<const float*>(v.data()), v.size() * per);
    };
    static_assert(sizeof(Mat3) == 36 && sizeof(Vec3) == 12 && sizeof(AxisAngle) == 16);
    if (to == Kind::quat) return floats(o.q, 4);
    if (to == Kind::matrix) return floats(o.m, 9);
    if (!degrees) return to == Kind::axisAngle ? floats(o.a, 4) : floats(o.v, 3);
    f.clear();
    const float k = float(180.0 / std::numbers::pi);
    switch (to) {
        case Kind::quat:
        case Kind::matrix: break;
        case Kind::rotvec:
        case Kind::euler:
            for (auto& v : o.v) f.insert(f.end(), {v.x * k, v.y * k, v.z * k});
            break;
        case Kind::axisAngle:
            for (auto& a : o.a) f.insert(f.end(), {a.x, a.y, a.z, a.angle * k});
            break;
    }
    return f;
}

/// Two inputs read in step, chunk after chunk (the same number of rows from each; a reader
/// returns fewer than asked only at its end): rows pair up, or an input of a single row (`a`
/// always may be one, `b` when bMayBroadcast) goes with every row of the other. body(a, b, aOne,
/// bOne) gets each pair of chunks. Rows that do not pair up throw InputError(mismatch(rows of a,
/// rows of b)), the totals counted to the end of both inputs.
template <class Mismatch, class Body>
void pairedChunks(TableReader& ra, TableReader& rb, std::size_t chunk, bool bMayBroadcast, const Mismatch& mismatch,
                  const Body& body) {
    const auto ta = ra.totalRows(), tb = rb.totalRows();
    if (ta && tb && *ta != *tb && *ta != 1 && !(bMayBroadcast && *tb == 1)) throw InputError(mismatch(*ta, *tb));
    Table a, b;
    bool ha = ra.next(a, chunk), hb = rb.next(b, chunk);
    auto fail = [&]() {
        std::size_t na = a.firstRow + a.rows, nb = b.firstRow + b.rows;
        Table rest;
        while (ra.next(rest, chunk)) na += rest.rows;
        while (rb.next(rest, chunk)) nb += rest.rows;
        throw InputError(mismatch(na, nb));
    };
    const bool aOne = ha && a.rows == 1 && chunk > 1;  // fewer rows than asked: the whole input
    const bool bOne = bMayBroadcast && hb && b.rows == 1 && chunk > 1;
    if (aOne) {
        for (; hb; hb = rb.next(b, chunk)) body(a, b, true, bOne);
    } else if (bOne) {
        for (; ha; ha = ra.next(a, chunk)) body(a, b, false, true);
    } else {
        while (ha || hb) {
            if (!ha || !hb || a.rows != b.rows) fail();
            body(a, b, false, false);
            ha = ra.next(a, chunk);
            hb = rb.next(b, chunk);
        }
    }
}

/// Rows of a paired output for a .npy header (known when both inputs are .npy).
std::optional<std::size_t> pairedRows(const TableReader& ra, const TableReader& rb) {
    const auto ta = ra.totalRows(), tb = rb.totalRows();
    if (!ta || !tb) return std::nullopt;
    return *ta == 1 ? *tb : *ta;
}

}  // namespace

int cmdConvert(const std::vector<std::string>& argv) {
    auto specs = withCommon({
        {"from", 0, true, "input kind: quat, matrix, rotvec, axis-angle, euler", "KIND"},
        {"to", 0, true, "output kind: quat, matrix, rotvec, axis-angle, euler", "KIND"},
        {"seq", 0, true,
         "Euler sequence as scipy names it: xyz (extrinsic) or XYZ (intrinsic), any of\nthe 12 axis orders (e.g. zxz, "
         "ZYX); required with euler",
         "SEQ"},
        {"degrees", 0, false, "angles (Euler, axis-angle, rotation vectors) in degrees, in and out", ""},
        {"any-matrix", 0, false,
         "with --from matrix: accept any finite matrix and give scipy's rotation of it\n(default: a matrix that is "
         "not a rotation within 0.05 is an error)",
         ""},
        {"input", 'i', true, "input file (.csv or .npy; '-' or none = stdin)", "IN"},
        {"output", 'o', true, "output file (.csv or .npy; '-' or none = stdout)", "OUT"},
    });
    if (handleHelp(argv, "quatvk convert --from KIND --to KIND [--seq SEQ] [--degrees] [--any-matrix] [-i IN] [-o OUT]",
                   specs,
                   "Rows in, rows out, in order. Quaternions are x,y,z,w and come out with w >= 0;\n"
                   "matrices are 9 numbers, row-major (p' = R p). Euler angles follow scipy: first and\n"
                   "third in [-pi, pi], second in [-pi/2, pi/2] (Tait-Bryan) or [0, pi] (proper); at gimbal\n"
                   "lock the third angle is 0 and a warning counts the rows."))
        return kOk;
    Args args(argv, specs);
    Kind from = parseKind(args.required("from"), "from"), to = parseKind(args.required("to"), "to");
    EulerSeq seq;
    if (from == Kind::euler || to == Kind::euler) seq = EulerSeq::parse(args.required("seq"));
    else if (args.flag("seq")) throw UsageError("--seq is only used with --from euler or --to euler");
    bool degrees = args.flag("degrees");
    auto angles = [](Kind k) { return k == Kind::euler || k == Kind::rotvec || k == Kind::axisAngle; };
    if (degrees && !angles(from) && !angles(to))
        throw UsageError("--degrees is only used with Euler angles, rotation vectors or axis-angle (--from or --to)");
    const bool anyMatrix = args.flag("any-matrix");
    if (anyMatrix && from != Kind::matrix) throw UsageError("--any-matrix is only used with --from matrix");
    Backend be(args);

    const std::string outPath = args.value("output", "-");
    TableReader reader(args.value("input", "-"), {{columns(from)}, false, false, describe(from), true});
    // Chunk after chunk (bounded memory) into a file; one pass where the output is a stream, or
    // a .npy whose row count is only known at the end of a CSV input.
    const bool npyOut = TableWriter::isNpy(outPath);
    std::size_t chunk = streamChunkRows();
    if (!streamableOutput(outPath) || (npyOut && !reader.totalRows())) chunk = std::numeric_limits<std::size_t>::max();
    std::optional<Checker> checker;
    if (be.check()) checker.emplace(makeChecker(to));
    std::unique_ptr<TableWriter> writer;
    Table t;
    Inputs in;
    std::vector<float> flat;
    std::size_t locked = 0;
    std::string firstLocked;
    while (reader.next(t, chunk)) {
        readInputs(t, from, degrees, anyMatrix, in);
        Outputs<float> out = be.cpu() ? convertCpu<float>(in, from, to, seq) : convertGpu(be.ctx(), in, from, to, seq);
        if (checker)
            checkConversion(out, convertCpu<double>(in, from, to, seq), to, seq, t.source, *checker, t.firstRow);
        for (std::size_t i = 0; i < out.gimbal.size(); ++i)
            if (out.gimbal[i] && !locked++) firstLocked = t.where(i);
        const std::span<const float> values = flatten(out, to, degrees, flat);
        if (!writer) {
            std::optional<std::size_t> rows;
            if (npyOut) rows = reader.totalRows() ? *reader.totalRows() : t.rows;
            writer = std::make_unique<TableWriter>(outPath, columns(to), rows);
        }
        writer->append(values);
    }
    if (checker) checker->finish(be.ranOn());
    if (locked)
        std::fprintf(stderr, "quatvk convert: warning: %zu row(s) at gimbal lock (third angle set to 0), first at %s\n",
                     locked, firstLocked.c_str());
    if (!writer) writer = std::make_unique<TableWriter>(outPath, columns(to), std::optional<std::size_t>(0));
    writer->commit();
    return kOk;
}

int cmdCompose(const std::vector<std::string>& argv) {
    auto specs = withCommon({
        {"a", 'a', true, "quaternions a (x,y,z,w), one row or one per row of b", "A"},
        {"b", 'b', true, "quaternions b (x,y,z,w), one row or one per row of a", "B"},
        {"output", 'o', true, "output file (.csv or .npy; '-' or none = stdout)", "OUT"},
    });
    if (handleHelp(argv, "quatvk compose -a A -b B [-o OUT]", specs,
                   "Hamilton products a*b: the rotation that applies b first, then a. A file of one\n"
                   "row is used for every row of the other. Products are not renormalised."))
        return kOk;
    Args args(argv, specs);
    std::string pa = args.required("a"), pb = args.required("b");
    if ((pa == "-" || pa.empty()) && (pb == "-" || pb.empty())) throw UsageError("-a and -b cannot both be stdin");
    Backend be(args);
    const std::string outPath = args.value("output", "-");
    TableReader ra(pa, {{4}, false, false, "quaternions (x,y,z,w)", true});
    TableReader rb(pb, {{4}, false, false, "quaternions (x,y,z,w)", true});
    const bool npyOut = TableWriter::isNpy(outPath);
    std::size_t chunk = streamChunkRows();
    if (!streamableOutput(outPath) || (npyOut && !pairedRows(ra, rb))) chunk = std::numeric_limits<std::size_t>::max();
    auto mismatch = [&](std::size_t na, std::size_t nb) {
        return ra.source() + " has " + std::to_string(na) + " rows and " + rb.source() + " has " + std::to_string(nb) +
               "; they must match, or one must have a single row";
    };
    // Products are not renormalised: |a b| = |a| |b|, and float32 rounding grows with it, so
    // the tolerance is relative to max(1, |a b|) (absolute for unit inputs).
    std::optional<Checker> checker;
    if (be.check()) checker.emplace("quaternion components (relative to max(1, |a b|))", kQuatTol);
    std::unique_ptr<TableWriter> writer;
    std::vector<float> f;
    pairedChunks(ra, rb, chunk, true, mismatch, [&](const Table& ta, const Table& tb, bool aOne, bool bOne) {
        std::vector<Quat> as, bs;
        const std::span<const Quat> a = quatsView(ta, as), b = quatsView(tb, bs);
        const std::size_t n = std::max(a.size(), b.size());
        std::vector<Quat> out(n);
        if (be.cpu()) cpu::multiply<float>(a, b, out);
        else gpu::multiply(be.ctx(), a, b, out);
        const Table& lead = (!aOne || bOne) ? ta : tb;  // the input whose rows the output follows
        if (checker) {
            std::vector<Quatd> ref(n);
            cpu::multiply<double>(cast<double>(a), cast<double>(b), ref);
            for (std::size_t i = 0; i < n; ++i) {
                const Quatd& r = ref[i];
                const double scale = std::max(1.0, std::sqrt(r.x * r.x + r.y * r.y + r.z * r.z + r.w * r.w));
                checker->add(compare::quat(out[i], r, false) / scale, lead.firstRow + i, lead.source);
            }
        }
        f.clear();
        for (auto& q : out) f.insert(f.end(), {q.x, q.y, q.z, q.w});
        requireFinite(f, 4, lead, "product", "|a| |b| overflows float32 (3.4e38)");
        requireNormalRows(f, 4, lead, "product", "|a| |b| underflows float32 (1.2e-38)");
        if (!writer)
            writer = std::make_unique<TableWriter>(
                outPath, 4, npyOut ? std::optional<std::size_t>(pairedRows(ra, rb).value_or(n)) : std::nullopt);
        writer->append(f);
    });
    if (checker) checker->finish(be.ranOn());
    if (!writer) writer = std::make_unique<TableWriter>(outPath, 4, std::optional<std::size_t>(0));
    writer->commit();
    return kOk;
}

int cmdRotate(const std::vector<std::string>& argv) {
    auto specs = withCommon({
        {"quat", 'q', true, "quaternions (x,y,z,w): one row for all points, or one per point", "Q"},
        {"points", 'p', true, "points (x,y,z)", "P"},
        {"output", 'o', true, "output file (.csv or .npy; '-' or none = stdout)", "OUT"},
    });
    if (handleHelp(argv, "quatvk rotate --quat Q --points P [-o OUT]", specs,
                   "Rotated points p' = q p q* (q normalised first), one row x,y,z per point."))
        return kOk;
    Args args(argv, specs);
    std::string pq = args.required("quat"), pp = args.required("points");
    if ((pq == "-" || pq.empty()) && (pp == "-" || pp.empty()))
        throw UsageError("--quat and --points cannot both be stdin");
    Backend be(args);
    const std::string outPath = args.value("output", "-");
    TableReader rq(pq, {{4}, false, false, "quaternions (x,y,z,w)", true});
    TableReader rp(pp, {{3}, false, true, "points (x,y,z)", true});
    const bool npyOut = TableWriter::isNpy(outPath);
    std::size_t chunk = streamChunkRows();
    if (!streamableOutput(outPath) || (npyOut && !pairedRows(rq, rp))) chunk = std::numeric_limits<std::size_t>::max();
    auto mismatch = [&](std::size_t nq, std::size_t np) {
        return rq.source() + " has " + std::to_string(nq) + " rows and " + rp.source() + " has " + std::to_string(np) +
               "; give one quaternion, or one per point";
    };
    std::optional<Checker> checker;
    if (be.check()) checker.emplace("points (relative)", kPointRelTol);
    std::unique_ptr<TableWriter> writer;
    std::vector<float> f;
    pairedChunks(rq, rp, chunk, false, mismatch, [&](const Table& tq, const Table& tp, bool, bool) {
        std::vector<Quat> qs;
        std::vector<Vec3> ps;
        const std::span<const Quat> q = quatsView(tq, qs);
        const std::span<const Vec3> p = vec3View(tp, ps);
        std::vector<Vec3> out(p.size());
        if (be.cpu()) cpu::rotate<float>(q, p, out);
        else gpu::rotate(be.ctx(), q, p, out);
        if (checker) {
            std::vector<Vec3d> ref(p.size());
            cpu::rotate<double>(cast<double>(q), cast<double>(p), ref);
            for (std::size_t i = 0; i < p.size(); ++i)
                checker->add(compare::point(out[i], ref[i]), tp.firstRow + i, tp.source);
        }
        f.clear();
        for (auto& v : out) f.insert(f.end(), {v.x, v.y, v.z});
        requireFinite(f, 3, tp, "rotated point", "the point's coordinates overflow float32 (3.4e38) in the rotation");
        if (!writer)
            writer = std::make_unique<TableWriter>(
                outPath, 3, npyOut ? std::optional<std::size_t>(pairedRows(rq, rp).value_or(p.size())) : std::nullopt);
        writer->append(f);
    });
    if (checker) checker->finish(be.ranOn());
    if (!writer) writer = std::make_unique<TableWriter>(outPath, 3, std::optional<std::size_t>(0));
    writer->commit();
    return kOk;
}

}  // namespace quatvk::cli
