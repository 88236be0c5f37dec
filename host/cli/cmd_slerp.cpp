// quatvk slerp: SLERP (or NLERP) of quaternion pairs, and keyframe tracks sampled by SLERP
// (the same as quatvk sample --interp slerp: cmd_sample.cpp).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <span>

#include "commands.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/slerp.hpp"
#include "sample.hpp"

namespace quatvk::cli {
namespace {

Quatd toD(const Quat& q) { return {q.x, q.y, q.z, q.w}; }

std::vector<float> flatten(const std::vector<Quat>& q) {
    std::vector<float> f;
    f.reserve(q.size() * 4);
    for (const Quat& e : q) f.insert(f.end(), {e.x, e.y, e.z, e.w});
    return f;
}

int runPairs(const Args& args, Backend& be) {
    if (args.flag("tracks") || args.flag("clamp"))
        throw UsageError("--tracks and --clamp go with --keys/--times, not --pairs");
    const bool nlerp = args.flag("nlerp");
    // Chunk after chunk into a file (bounded memory; see docs/guide/cli.md), one pass to stdout or
    // to a .npy whose row count a CSV input only gives at its end.
    const std::string outPath = args.value("output", "-");
    TableReader reader(args.required("pairs"), {{9}, false, false, "pairs (x0,y0,z0,w0,x1,y1,z1,w1,t)", false, 0});
    const bool npyOut = TableWriter::isNpy(outPath);
    std::size_t chunk = streamChunkRows();
    if (!streamableOutput(outPath) || (npyOut && !reader.totalRows())) chunk = std::numeric_limits<std::size_t>::max();
    std::optional<Checker> checker;
    if (be.check())
        checker.emplace("quaternion components", kSlerpTol);  // extrapolated rows: error / max(1, |t|, |1 - t|)
    std::unique_ptr<TableWriter> writer;
    Table t;
    while (reader.next(t, chunk)) {
        const std::size_t n = t.rows;
        std::vector<Quat> q0(n), q1(n), out(n);
        std::vector<float> tt(n);
        for (std::size_t r = 0; r < n; ++r) {
            q0[r] = quatAt(t, r, 0, "q0");
            q1[r] = quatAt(t, r, 4, "q1");
            const double tr = t.at(r, 8);
            if (!(std::fabs(tr) <= kSlerpMaxT))  // named here with its line (the library names t[i] of the chunk)
                throw InputError(t.where(r, 8) + ": t = " + formatDouble(tr) + " is outside [-" +
                                 formatDouble(kSlerpMaxT) + ", " + formatDouble(kSlerpMaxT) +
                                 "] (kSlerpMaxT: extrapolation beyond it has no float32 accuracy left)");
            tt[r] = float(tr);
        }
        if (be.cpu()) (nlerp ? cpu::nlerp<float> : cpu::slerp<float>)(q0, q1, tt, out);
        else if (nlerp) gpu::nlerp(be.ctx(), q0, q1, tt, out);
        else gpu::slerp(be.ctx(), q0, q1, tt, out);
        if (checker) {
            for (std::size_t i = 0; i < n; ++i) {
                double e = nlerp ? compare::nlerp(out[i], toD(q0[i]), toD(q1[i]), tt[i])
                                 : compare::slerp(out[i], toD(q0[i]), toD(q1[i]), tt[i]);
                checker->add(e / std::max({1.0, std::fabs(double(tt[i])), std::fabs(1.0 - tt[i])}), t.firstRow + i,
                             t.source);
            }
        }
        const std::vector<float> rows = flatten(out);
        requireFinite(rows, 4, t, std::string(nlerp ? "nlerp" : "slerp") + " result",
                      "the pair's quaternions overflow float32 here");
        if (!writer)
            writer = std::make_unique<TableWriter>(
                outPath, 4, npyOut ? std::optional<std::size_t>(reader.totalRows().value_or(n)) : std::nullopt);
        writer->append(rows);
    }
    if (checker) checker->finish();
    if (!writer) writer = std::make_unique<TableWriter>(outPath, 4, std::optional<std::size_t>(0));
    writer->commit();
    return kOk;
}

int runTracks(const Args& args, Backend& be) {
    if (args.flag("nlerp"))
        throw UsageError(
            "--nlerp goes with --pairs; keyframe tracks are sampled by SLERP (quatvk sample --interp nlerp for NLERP)");
    SampleMode mode;
    mode.options = {Interp::slerp, args.flag("clamp") ? Extrapolate::clamp : Extrapolate::error};
    return runSample(args, be, mode, "--clamp clamps query times to the range");
}

}  // namespace

int cmdSlerp(const std::vector<std::string>& argv) {
    auto specs = withCommon({
        {"pairs", 0, true, "pairs to interpolate: rows x0,y0,z0,w0,x1,y1,z1,w1,t", "P"},
        {"nlerp", 0, false, "with --pairs: normalised linear interpolation instead (cheaper, not constant speed)", ""},
        {"keys", 0, true, "keyframes: rows time,x,y,z,w (with --tracks: track,time,x,y,z,w)", "K"},
        {"times", 0, true, "query times: rows time (with --tracks: track,time)", "T"},
        {"tracks", 0, false,
         "K and T start with an integer track id; the rows of a track are contiguous in K, in any order in T", ""},
        {"clamp", 0, false, "clamp query times to their track's key range (default: an error)", ""},
        {"output", 'o', true, "output file (.csv or .npy; '-' or none = stdout)", "OUT"},
    });
    if (handleHelp(argv,
                   "quatvk slerp --pairs P [--nlerp] [-o OUT]\n       quatvk slerp --keys K --times T [--tracks] "
                   "[--clamp] [-o OUT]",
                   specs,
                   "Spherical linear interpolation: the great arc from q0 to q1 at constant angular speed,\n"
                   "one row x,y,z,w out per row in. Inputs are normalised first (a zero quaternion is an\n"
                   "error). Shortest arc: where dot(q0, q1) < 0 the path goes to -q1 (the same rotation);\n"
                   "at dot = 0 exactly (180 degrees apart) q1 is used as given. t outside [0, 1]\n"
                   "extrapolates along the arc. Accuracy on the GPU: 1e-6 per component (t in [0, 1];\n"
                   "1e-6 x max(1, |t|, |1 - t|) outside).\n"
                   "\n"
                   "Keyframes (--keys/--times), as scipy's Slerp: key times strictly increasing per track\n"
                   "(not necessarily uniform); each query is interpolated between the two keys around it\n"
                   "along their shortest arc, one output row per row of T in T's order. A query outside\n"
                   "its track's key range is an error naming the row, unless --clamp. A track with one\n"
                   "key is constant."))
        return kOk;
    Args args(argv, specs);
    const bool pairs = args.flag("pairs"), keyframes = args.flag("keys") || args.flag("times");
    if (pairs && keyframes) throw UsageError("give either --pairs, or --keys and --times");
    if (!pairs && !keyframes) throw UsageError("missing input: --pairs P, or --keys K --times T");
    Backend be(args);
    return pairs ? runPairs(args, be) : runTracks(args, be);
}

}  // namespace quatvk::cli
