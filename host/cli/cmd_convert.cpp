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
#include "compose_rigid.hpp"
#include "convert_kinds.hpp"
#include "paired_chunks.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/pose.hpp"
#include "quatvk/tolerances.hpp"

namespace quatvk::cli {
namespace {

/// Reads the input of `kind` (angles converted to radians), checking what rotations require.
void readInputs(const Table& t, const KindInfo& kind, bool degrees, Inputs& in) {
    in.q = {};
    in.m = {};
    in.v = {};
    in.a = {};
    kind.read(t, degrees, in);
}

/// The conversion on the CPU reference in precision T: float (--device cpu) or double (--check's reference).
template <class T>
Outputs<T> convertCpu(const Inputs& in, const KindInfo& from, const KindInfo& to, const EulerSeq& seq) {
    std::vector<QuatT<T>> q;
    Outputs<T> out;
    if (from.rigid) {  // rigid transforms: through poses
        std::vector<PoseT<T>> p;
        if constexpr (std::is_same_v<T, float>) {
            from.toPoseF(in, p);
            to.fromPoseF(p, out);
        } else {
            from.toPoseD(in, p);
            to.fromPoseD(p, out);
        }
        return out;
    }
    if constexpr (std::is_same_v<T, float>) {
        from.toQuatF(in, seq, q);
        to.fromQuatF(q, seq, out);
    } else {
        from.toQuatD(in, seq, q);
        to.fromQuatD(q, seq, out);
    }
    return out;
}

Outputs<float> convertGpu(Context& ctx, const Inputs& in, const KindInfo& from, const KindInfo& to,
                          const EulerSeq& seq) {
    Outputs<float> out;
    if (from.rigid) {  // rigid transforms: through poses
        OutVec<Pose> p;
        from.toPoseGpu(ctx, in, p);
        to.fromPoseGpu(ctx, p, out);
        return out;
    }
    // Quaternions to another kind: converted as they are, with no normalising pass. Each gives the
    // rotation of q/|q|, and the same result for q and -q (toMatrix: every term is a product of two
    // components; toRotvec, toAxisAngle, toEuler: the w >= 0 representative, bit for bit the same
    // angles for -q).
    if (from.quaternion && !to.quaternion) {
        to.fromQuatGpu(ctx, in.q, seq, out);
        return out;
    }
    OutVec<Quat> q;
    from.toQuatGpu(ctx, in, seq, q);
    if (to.quaternion) out.q = std::move(q);
    else to.fromQuatGpu(ctx, q, seq, out);
    return out;
}

}  // namespace

int cmdConvert(const std::vector<std::string>& argv) {
    auto specs = withCommon({
        {"from", 0, true, "input kind: " + kindNames(", ", ", "), "KIND"},
        {"to", 0, true, "output kind: " + kindNames(", ", ", "), "KIND"},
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
                   "lock the third angle is 0 and a warning counts the rows. Rigid transforms convert among\n"
                   "themselves: pose (x,y,z,w,tx,ty,tz: p' = R p + t), matrix4 (16, row-major, last row 0 0 0 1),\n"
                   "exp (rotation vector, then J_l^-1 t) and dualquat (real x,y,z,w, then dual x,y,z,w)."))
        return kOk;
    Args args(argv, specs);
    const KindInfo& from = parseKind(args.required("from"), "from");
    const KindInfo& to = parseKind(args.required("to"), "to");
    if (from.rigid != to.rigid)
        throw UsageError(std::string("--from ") + from.name + " --to " + to.name +
                         ": rigid transforms (pose, matrix4, exp, dualquat) convert only among themselves");
    EulerSeq seq;
    if (from.euler || to.euler) seq = EulerSeq::parse(args.required("seq"));
    else if (args.flag("seq")) throw UsageError("--seq is only used with --from euler or --to euler");
    bool degrees = args.flag("degrees");
    if (degrees && from.degrees == Degrees::none && to.degrees == Degrees::none)
        throw UsageError("--degrees is only used with Euler angles, rotation vectors or axis-angle (--from or --to)");
    const bool anyMatrix = args.flag("any-matrix");
    if (anyMatrix && std::string(from.name) != "matrix")
        throw UsageError("--any-matrix is only used with --from matrix");
    Backend be(args);

    const std::string outPath = args.value("output", "-");
    TableReader reader(args.value("input", "-"), {{from.columns()}, false, false, from.description, true});
    // Chunk after chunk (bounded memory) into a file; one pass where the output is a stream, or
    // a .npy whose row count is only known at the end of a CSV input.
    const bool npyOut = TableWriter::isNpy(outPath);
    std::size_t chunk = streamChunkRows();
    if (!streamableOutput(outPath) || (npyOut && !reader.totalRows())) chunk = std::numeric_limits<std::size_t>::max();
    std::optional<Checker> checker;
    if (be.check()) checker.emplace(to.checkWhat, to.tolerance());
    std::unique_ptr<TableWriter> writer;
    Table t;
    Inputs in;
    in.anyMatrix = anyMatrix;
    std::vector<float> flat;
    std::size_t locked = 0;
    std::string firstLocked;
    while (reader.next(t, chunk)) {
        readInputs(t, from, degrees, in);
        Outputs<float> out = be.cpu() ? convertCpu<float>(in, from, to, seq) : convertGpu(be.ctx(), in, from, to, seq);
        if (checker) checkRows(to, out, convertCpu<double>(in, from, to, seq), seq, t.source, *checker, t.firstRow);
        for (std::size_t i = 0; i < out.gimbal.size(); ++i)
            if (out.gimbal[i] && !locked++) firstLocked = t.where(i);
        const std::span<const float> values = flatten(to, out, degrees, flat);
        if (!writer) {
            std::optional<std::size_t> rows;
            if (npyOut) rows = reader.totalRows() ? *reader.totalRows() : t.rows;
            writer = std::make_unique<TableWriter>(outPath, to.columns(), rows);
        }
        writer->append(values);
    }
    if (checker) checker->finish(be.ranOn());
    if (locked)
        std::fprintf(stderr, "quatvk convert: warning: %zu row(s) at gimbal lock (third angle set to 0), first at %s\n",
                     locked, firstLocked.c_str());
    if (!writer) writer = std::make_unique<TableWriter>(outPath, to.columns(), std::optional<std::size_t>(0));
    writer->commit();
    return kOk;
}

int cmdCompose(const std::vector<std::string>& argv) {
    auto specs = withCommon({
        {"a", 'a', true, "quaternions a (x,y,z,w), one row or one per row of b (--kind: rows of that kind)", "A"},
        {"b", 'b', true, "quaternions b (x,y,z,w), one row or one per row of a (--kind: rows of that kind)", "B"},
        {"kind", 0, true, "quat (default), or a rigid transform: pose, matrix4, exp, dualquat", "KIND"},
        {"output", 'o', true, "output file (.csv or .npy; '-' or none = stdout)", "OUT"},
    });
    if (handleHelp(argv, "quatvk compose [--kind quat|pose|matrix4|exp|dualquat] -a A -b B [-o OUT]", specs,
                   "Hamilton products a*b: the rotation that applies b first, then a. A file of one\n"
                   "row is used for every row of the other. Products are not renormalised.\n"
                   "--kind pose|matrix4|exp|dualquat: rigid composition a*b (b applied first:\n"
                   "p' = R_a (R_b p + t_b) + t_a), rows in and out as quatvk convert reads and writes that kind:\n"
                   "pose (x,y,z,w,tx,ty,tz), matrix4 (16, row-major), exp (rotation vector, then J_l^-1 t),\n"
                   "dualquat (real x,y,z,w, then dual x,y,z,w); input quaternions are normalised."))
        return kOk;
    Args args(argv, specs);
    std::string pa = args.required("a"), pb = args.required("b");
    if ((pa == "-" || pa.empty()) && (pb == "-" || pb.empty())) throw UsageError("-a and -b cannot both be stdin");
    const KindInfo& kind = parseKind(args.value("kind", "quat"), "kind");
    if (!kind.rigid && !kind.quaternion)
        throw UsageError(std::string("--kind ") + kind.name +
                         ": compose takes quat or a rigid transform (pose, matrix4, exp, dualquat)");
    Backend be(args);
    const std::string outPath = args.value("output", "-");
    if (kind.rigid) return composeRigid(be, kind, pa, pb, outPath);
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
        {"pose", 0, true, "poses (x,y,z,w,tx,ty,tz) instead of --quat: p' = R p + t", "POSE"},
        {"points", 'p', true, "points (x,y,z)", "P"},
        {"output", 'o', true, "output file (.csv or .npy; '-' or none = stdout)", "OUT"},
    });
    if (handleHelp(argv, "quatvk rotate (--quat Q | --pose POSE) --points P [-o OUT]", specs,
                   "Rotated points p' = q p q* (q normalised first), one row x,y,z per point; with --pose\n"
                   "the rigid transforms p' = R p + t of poses x,y,z,w,tx,ty,tz."))
        return kOk;
    Args args(argv, specs);
    const bool posed = args.flag("pose");
    if (posed == args.flag("quat")) throw UsageError("give one of --quat and --pose");
    std::string pq = posed ? args.required("pose") : args.required("quat"), pp = args.required("points");
    const char* qopt = posed ? "--pose" : "--quat";
    if ((pq == "-" || pq.empty()) && (pp == "-" || pp.empty()))
        throw UsageError(std::string(qopt) + " and --points cannot both be stdin");
    Backend be(args);
    const std::string outPath = args.value("output", "-");
    TableReader rq(pq, posed ? ReadSpec{{7}, false, false, "poses (x,y,z,w,tx,ty,tz)", true}
                             : ReadSpec{{4}, false, false, "quaternions (x,y,z,w)", true});
    TableReader rp(pp, {{3}, false, true, "points (x,y,z)", true});
    const bool npyOut = TableWriter::isNpy(outPath);
    std::size_t chunk = streamChunkRows();
    if (!streamableOutput(outPath) || (npyOut && !pairedRows(rq, rp))) chunk = std::numeric_limits<std::size_t>::max();
    auto mismatch = [&](std::size_t nq, std::size_t np) {
        return rq.source() + " has " + std::to_string(nq) + " rows and " + rp.source() + " has " + std::to_string(np) +
               (posed ? "; give one pose, or one per point" : "; give one quaternion, or one per point");
    };
    std::optional<Checker> checker;
    if (be.check()) checker.emplace("points (relative)", kPointRelTol);
    std::unique_ptr<TableWriter> writer;
    std::vector<float> f;
    pairedChunks(rq, rp, chunk, false, mismatch, [&](const Table& tq, const Table& tp, bool, bool) {
        std::vector<Quat> qs;
        std::vector<Vec3> ps;
        std::vector<Pose> poses;
        const std::span<const Quat> q = posed ? std::span<const Quat>() : quatsView(tq, qs);
        if (posed) {
            poses.resize(tq.rows);
            for (std::size_t r = 0; r < tq.rows; ++r) {
                float v[7];
                for (std::size_t c = 0; c < 7; ++c) v[c] = float(tq.at(r, c));
                if (v[0] == 0 && v[1] == 0 && v[2] == 0 && v[3] == 0)
                    throw InputError(tq.where(r) +
                                     ": the quaternion (x,y,z,w) of the pose is zero; it is not a rotation");
                poses[r] = {{v[0], v[1], v[2], v[3]}, {v[4], v[5], v[6]}};
            }
        }
        const std::span<const Vec3> p = vec3View(tp, ps);
        std::vector<Vec3> out(p.size());
        if (posed && be.cpu()) cpu::poseApply<float>(poses, p, out);
        else if (posed) gpu::poseApply(be.ctx(), poses, p, out);
        else if (be.cpu()) cpu::rotate<float>(q, p, out);
        else gpu::rotate(be.ctx(), q, p, out);
        if (checker) {
            std::vector<Vec3d> ref(p.size());
            if (posed) {
                std::vector<Posed> pd(poses.size());
                for (std::size_t i = 0; i < poses.size(); ++i)
                    pd[i] = {{poses[i].q.x, poses[i].q.y, poses[i].q.z, poses[i].q.w},
                             {poses[i].t.x, poses[i].t.y, poses[i].t.z}};
                cpu::poseApply<double>(pd, cast<double>(p), ref);
            } else {
                cpu::rotate<double>(cast<double>(q), cast<double>(p), ref);
            }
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
