// quatvk align / mean: Horn's absolute orientation and the mean of rotations (quatvk/align.hpp).
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "align_common.hpp"
#include "commands.hpp"
#include "quatvk/align.hpp"
#include "quatvk/align_robust.hpp"
#include "quatvk/compare.hpp"

namespace quatvk::cli {
namespace {

const char* kFlagsHelp =
    "flags (an integer bit set; 0 = a sound, unique answer; a flagged problem still gets its best\n"
    "answer):\n"
    "  1  too few points: fewer than 3 distinct source points with positive weight (align), an\n"
    "     empty group (mean)\n"
    "  2  degenerate: coincident or collinear points, zero spread, or an eigenvalue gap too small\n"
    "     for a unique answer (the mean of +90 and -90 degrees about y, say); the rotation given is\n"
    "     the optimal one closest to the identity\n"
    "  4  total weight not positive: identity, zero translation\n"
    "  8  NaN or infinity in the data (never from files: those are rejected)\n"
    " 16  no covariance although no other flag is set (singular information); --json's covariance\n"
    "     is null wherever any flag is set\n"
    " 32  --robust: no robust fit (fewer than 3 points or every point rejected); the plain fit is given\n";

long long groupId(const Table& t, std::size_t r) { return integerId(t, r, "group id"); }

/// Both tables list the same groups, row by row.
void sameGroups(const Table& a, const Table& b) {
    for (std::size_t r = 0; r < a.rows; ++r) {
        long long ia = groupId(a, r), ib = groupId(b, r);
        if (ia != ib)
            throw InputError(b.where(r, 0) + ": group id " + std::to_string(ib) + " differs from " +
                             std::to_string(ia) + " at " + a.where(r, 0) + "; the files must be row-aligned");
    }
}

void sameRows(const Table& a, const Table& b, const char* what) {
    if (a.rows == b.rows) return;
    const Table& longer = a.rows > b.rows ? a : b;
    const Table& shorter = a.rows > b.rows ? b : a;
    throw InputError(b.source + " has " + std::to_string(b.rows) + " rows and " + a.source + " has " +
                     std::to_string(a.rows) + "; " + what + " must be row-aligned (" + longer.where(shorter.rows) +
                     " has no partner)");
}

std::vector<float> readWeights(const std::string& path, const Table& ref) {
    Table tw = readTable(path, {{1}, false, true, "weights (one per row)", false, 0});
    sameRows(ref, tw, "the weights");
    std::vector<float> w = column(tw, 0);
    for (std::size_t r = 0; r < tw.rows; ++r)
        if (w[r] < 0)
            throw InputError(tw.where(r, 0) + ": negative weight " + jsonNum(tw.at(r, 0)) + "; weights must be >= 0");
    return w;
}

}  // namespace

int cmdAlign(const std::vector<std::string>& argv) {
    for (const std::string& a : argv)
        if (a == "--ransac") return cmdAlignRansac(argv);  // cmd_align_ransac.cpp
    auto specs = withCommon({
        {"src", 0, true, "source points a (x,y,z per row; with --groups: id,x,y,z)", "A"},
        {"dst", 0, true, "target points b, row-aligned with A", "B"},
        {"weights", 'w', true, "weights >= 0, one per row (default: all 1)", "W"},
        {"scale", 0, false, "also fit the scale s (Umeyama's least-squares scale)", ""},
        {"groups", 0, false, "a leading integer group id per row: one problem per group (groups contiguous)", ""},
        {"json", 0, false, "JSON instead of CSV: the same fields plus matrix, eigenvalues, weight, group id", ""},
        {"robust", 0, true, "robust loss by IRLS: huber, cauchy, geman_mcclure or tls (default: none)", "LOSS"},
        {"threshold", 0, true, "the robust loss's scale in the data's units (default: from the residuals' MAD)", "T"},
        {"output", 'o', true, "output file ('-' or none = stdout; .npy for NumPy)", "OUT"},
    });
    if (handleHelp(
            argv,
            "quatvk align --src A --dst B [--weights W] [--scale] [--groups] [--robust LOSS [--threshold T]] "
            "[--json] [-o OUT]",
            specs,
            std::string("Finds the rotation q, translation t and scale s (1 unless --scale) that minimise\n"
                        "sum w |b - (s R(q) a + t)|^2 (Horn's closed form with quaternions; never a reflection).\n"
                        "Output: one CSV row per problem (per group, in input order):\n"
                        "  qx,qy,qz,qw,tx,ty,tz,scale,rmsd,flags\n"
                        "with b ~= scale R(q) a + t, qw >= 0, rmsd = sqrt(sum w |b - (s R a + t)|^2 / sum w).\n"
                        "Without --groups A needs at least 3 rows; a group with fewer points is flagged.\n"
                        "--robust: iteratively reweighted least squares of the residual norms (tls: from a Huber\n"
                        "warm start); --json adds each problem's inlier count (residual <= threshold).\n"
                        "With gross outliers: --ransac --threshold T (see quatvk align --ransac --help).\n") +
                kFlagsHelp))
        return kOk;
    Args args(argv, specs);
    std::string pa = args.required("src"), pb = args.required("dst");
    if ((pa == "-" || pa.empty()) && (pb == "-" || pb.empty()))
        throw UsageError("--src and --dst cannot both be stdin");
    const bool grouped = args.flag("groups"), json = args.flag("json");
    if (json && TableWriter::isNpy(args.value("output", "-")))
        throw UsageError("--json writes JSON text: give a .json (or any non-.npy) output name, not '" +
                         args.value("output", "-") + "'");
    AlignOptions options;
    options.scale = args.flag("scale");
    RobustOptions robust;
    if (auto r = args.value("robust")) {
        try {
            robust.loss = robustLossFromName(r->c_str());
        } catch (const InvalidArgument& e) {
            throw UsageError(std::string("--robust: ") + e.what());
        }
    }
    if (auto t = args.value("threshold")) {
        if (robust.loss == RobustLoss::none) throw UsageError("--threshold needs --robust LOSS");
        char* end = nullptr;
        errno = 0;
        const double v = std::strtod(t->c_str(), &end);
        if (t->empty() || *end || errno || !std::isfinite(v) || !(v > 0))
            throw UsageError("--threshold: expected a finite number > 0, got '" + *t + "'");
        robust.threshold = v;
    }
    const bool isRobust = robust.loss != RobustLoss::none;
    Backend be(args);
    const std::size_t c0 = grouped ? 1 : 0;
    const char* what = grouped ? "points (id,x,y,z)" : "points (x,y,z)";
    Table ta = readTable(pa, {{3 + c0}, false, false, what, false, c0});
    Table tb = readTable(pb, {{3 + c0}, false, false, what, false, c0});
    sameRows(ta, tb, "source and target points");
    Groups g;
    if (grouped) {
        g = readGroups(ta);
        sameGroups(ta, tb);
    } else {
        if (ta.rows < 3)
            throw InputError(
                ta.source + " has " + std::to_string(ta.rows) +
                " point(s); a rotation needs at least 3 (use --groups to get flagged answers for small groups)");
        g.offsets = {0, std::uint32_t(ta.rows)};
        g.ids = {0};
    }
    std::vector<Vec3> a = toVec3(ta, c0), b = toVec3(tb, c0);
    std::vector<float> w;
    if (auto pw = args.value("weights")) w = readWeights(*pw, ta);
    const std::size_t G = g.ids.size();
    std::vector<AlignResult> out(G);
    std::vector<std::uint8_t> inliers(isRobust ? a.size() : 0);
    if (isRobust && be.cpu()) cpu::alignGroupsRobust<float>(a, b, g.offsets, out, w, options, robust, {}, inliers);
    else if (isRobust) gpu::alignGroupsRobust(be.ctx(), a, b, g.offsets, out, w, options, robust, {}, inliers);
    else if (be.cpu()) cpu::alignGroups<float>(a, b, g.offsets, out, w, options);
    else gpu::alignGroups(be.ctx(), a, b, g.offsets, out, w, options);
    if (be.check()) {
        std::vector<AlignResult> ref(G);
        if (isRobust) cpu::alignGroupsRobust<float>(a, b, g.offsets, ref, w, options, robust);
        else cpu::alignGroups<float>(a, b, g.offsets, ref, w, options);
        // robust: the GPU's IRLS stops at 1e-6 rad of change (quatvk/align_robust.hpp)
        Checker c("rotation (rad, per unit of conditioning)", isRobust ? 10 * kAlignRotationTol : kAlignRotationTol);
        for (std::size_t i = 0; i < G; ++i) {
            double e = out[i].flags != ref[i].flags ? std::numeric_limits<double>::infinity()
                       : ref[i].flags               ? 0.0
                                                    : compare::alignRotation(out[i].q, ref[i].q, ref[i].eigenvalues);
            c.add(e, g.offsets[i], ta.source);
        }
        c.finish();
    }
    std::size_t flagged = 0, first = 0;
    for (std::size_t i = 0; i < G; ++i)
        if (out[i].flags && !flagged++) first = i;
    if (flagged)
        std::fprintf(stderr, "quatvk align: warning: %zu problem(s) flagged (see --help), first: %s, flags %u\n",
                     flagged, grouped ? ("group " + std::to_string(g.ids[first])).c_str() : "the only one",
                     out[first].flags);
    const std::string outPath = args.value("output", "-");
    if (json) {
        std::string s = "[\n";
        for (std::size_t i = 0; i < G; ++i) {
            const AlignResult& r = out[i];
            s += "  {";
            if (grouped) s += "\"group\": " + std::to_string(g.ids[i]) + ", ";
            s += "\"q\": [" + jsonNum(r.q.x) + ", " + jsonNum(r.q.y) + ", " + jsonNum(r.q.z) + ", " + jsonNum(r.q.w) +
                 "], ";
            s += "\"t\": [" + jsonNum(r.translation.x) + ", " + jsonNum(r.translation.y) + ", " +
                 jsonNum(r.translation.z) + "], ";
            s += "\"scale\": " + jsonNum(r.scale) + ", \"rmsd\": " + jsonNum(r.rmsd) +
                 ", \"flags\": " + std::to_string(r.flags) + ", ";
            s += "\"points\": " + std::to_string(g.offsets[i + 1] - g.offsets[i]) +
                 ", \"weight\": " + jsonNum(r.weight) + ", ";
            if (isRobust) {
                std::size_t k = 0;
                for (std::size_t j = g.offsets[i]; j < g.offsets[i + 1]; ++j) k += inliers[j];
                s += "\"inliers\": " + std::to_string(k) + ", ";
            }
            s += "\"matrix\": " + jsonList(r.matrix.m, 9) + ", \"eigenvalues\": " + jsonList(r.eigenvalues, 4);
            s += ", \"covariance\": " + jsonCovariance(r.covariance) + "}";  // dtheta (rad), dt
            s += i + 1 < G ? ",\n" : "\n";
        }
        s += "]\n";
        writeText(outPath, s);
    } else {
        std::vector<double> v;
        v.reserve(G * 10);
        for (const AlignResult& r : out)
            v.insert(v.end(), {r.q.x, r.q.y, r.q.z, r.q.w, r.translation.x, r.translation.y, r.translation.z, r.scale,
                               r.rmsd, double(r.flags)});
        writeTable(outPath, G, 10, v);
    }
    return kOk;
}

int cmdMean(const std::vector<std::string>& argv) {
    auto specs = withCommon({
        {"input", 'i', true, "quaternions x,y,z,w per row (with --groups: id,x,y,z,w); '-' or none = stdin", "Q"},
        {"weights", 'w', true, "weights >= 0, one per row (default: all 1)", "W"},
        {"groups", 0, false, "a leading integer group id per row: one mean per group (groups contiguous)", ""},
        {"output", 'o', true, "output file ('-' or none = stdout; .npy for NumPy)", "OUT"},
    });
    if (handleHelp(argv, "quatvk mean -i Q [--weights W] [--groups] [-o OUT]", specs,
                   std::string("The mean rotation (Markley et al. 2007): the principal eigenvector of sum w q q^T of\n"
                               "the normalised inputs. q and -q count the same; the mean of +90 and -90 degrees\n"
                               "about y is the identity (averaging the matrices would give a singular one).\n"
                               "Output: one row x,y,z,w (w >= 0) per group (one row without --groups). Groups\n"
                               "whose mean is not unique are reported on stderr with their flags:\n") +
                       kFlagsHelp))
        return kOk;
    Args args(argv, specs);
    const bool grouped = args.flag("groups");
    Backend be(args);
    const std::size_t c0 = grouped ? 1 : 0;
    Table tq =
        readTable(args.value("input", "-"),
                  {{4 + c0}, false, false, grouped ? "quaternions (id,x,y,z,w)" : "quaternions (x,y,z,w)", false, c0});
    Groups g;
    if (grouped) g = readGroups(tq);
    else g.offsets = {0, std::uint32_t(tq.rows)}, g.ids = {0};
    std::vector<Quat> q = toQuats(tq, c0);
    std::vector<float> w;
    if (auto pw = args.value("weights")) w = readWeights(*pw, tq);
    const std::size_t G = g.ids.size();
    std::vector<MeanResult> out(G);
    if (be.cpu()) cpu::meanGroups<float>(q, g.offsets, out, w);
    else gpu::meanGroups(be.ctx(), q, g.offsets, out, w);
    if (be.check()) {
        std::vector<MeanResult> ref(G);
        cpu::meanGroups<float>(q, g.offsets, ref, w);
        Checker c("mean rotation (rad, per unit of conditioning)", kAlignRotationTol);
        for (std::size_t i = 0; i < G; ++i)
            c.add(out[i].flags != ref[i].flags ? std::numeric_limits<double>::infinity()
                  : ref[i].flags               ? 0.0
                                               : compare::alignRotation(out[i].q, ref[i].q, ref[i].eigenvalues),
                  g.offsets[i], tq.source);
        c.finish();
    }
    for (std::size_t i = 0; i < G; ++i)
        if (out[i].flags)
            std::fprintf(
                stderr, "quatvk mean: warning: %s: flags %u%s\n",
                grouped ? ("group " + std::to_string(g.ids[i])).c_str() : "the mean", out[i].flags,
                out[i].flags & kAlignDegenerate ? " (not unique: the candidate closest to the identity is given)" : "");
    std::vector<double> v;
    for (const MeanResult& r : out) v.insert(v.end(), {r.q.x, r.q.y, r.q.z, r.q.w});
    writeTable(args.value("output", "-"), G, 4, v);
    return kOk;
}

}  // namespace quatvk::cli
