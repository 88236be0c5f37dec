// quatvk slerp: SLERP (or NLERP) of quaternion pairs, and keyframe tracks sampled by SLERP.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <span>

#include "commands.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/slerp.hpp"

namespace quatvk::cli {
namespace {

std::string num(double v) {
    char b[64];
    std::snprintf(b, sizeof b, "%.9g", v);
    return b;
}

/// The quaternion in columns c0 .. c0 + 3 of row r; `name` for messages.
Quat quatAt(const Table& t, std::size_t r, std::size_t c0, const char* name) {
    Quat q{float(t.at(r, c0)), float(t.at(r, c0 + 1)), float(t.at(r, c0 + 2)), float(t.at(r, c0 + 3))};
    double n2 = double(q.x) * q.x + double(q.y) * q.y + double(q.z) * q.z + double(q.w) * q.w;
    if (!(n2 > 1e-30) || !std::isfinite(n2))
        throw InputError(t.where(r, c0) + ": quaternion " + name + " (columns " + std::to_string(c0 + 1) + "-" +
                         std::to_string(c0 + 4) + ") has zero or non-finite norm; it is not a rotation");
    return q;
}

Quatd toD(const Quat& q) { return {q.x, q.y, q.z, q.w}; }

std::vector<float> flatten(const std::vector<Quat>& q) {
    std::vector<float> f;
    f.reserve(q.size() * 4);
    for (const Quat& e : q) f.insert(f.end(), {e.x, e.y, e.z, e.w});
    return f;
}

int runPairs(const Args& args, Backend& be) {
    if (args.flag("tracks") || args.flag("clamp")) throw UsageError("--tracks and --clamp go with --keys/--times, not --pairs");
    const bool nlerp = args.flag("nlerp");
    // Chunk after chunk into a file (bounded memory; see docs/cli_io.md), one pass to stdout or
    // to a .npy whose row count a CSV input only gives at its end.
    const std::string outPath = args.value("output", "-");
    TableReader reader(args.required("pairs"), {{9}, false, true, "pairs (x0,y0,z0,w0,x1,y1,z1,w1,t)"});
    const bool npyOut = TableWriter::isNpy(outPath);
    std::size_t chunk = streamChunkRows();
    if (!streamableOutput(outPath) || (npyOut && !reader.totalRows())) chunk = std::numeric_limits<std::size_t>::max();
    std::optional<Checker> checker;
    if (be.check()) checker.emplace("quaternion components", kSlerpTol);  // extrapolated rows: error / max(1, |t|, |1 - t|)
    std::unique_ptr<TableWriter> writer;
    Table t;
    while (reader.next(t, chunk)) {
        const std::size_t n = t.rows;
        std::vector<Quat> q0(n), q1(n), out(n);
        std::vector<float> tt(n);
        for (std::size_t r = 0; r < n; ++r) {
            q0[r] = quatAt(t, r, 0, "q0");
            q1[r] = quatAt(t, r, 4, "q1");
            tt[r] = float(t.at(r, 8));
        }
        if (be.cpu()) (nlerp ? cpu::nlerp<float> : cpu::slerp<float>)(q0, q1, tt, out);
        else if (nlerp) gpu::nlerp(be.ctx(), q0, q1, tt, out);
        else gpu::slerp(be.ctx(), q0, q1, tt, out);
        if (checker) {
            for (std::size_t i = 0; i < n; ++i) {
                double e = nlerp ? compare::nlerp(out[i], toD(q0[i]), toD(q1[i]), tt[i])
                                 : compare::slerp(out[i], toD(q0[i]), toD(q1[i]), tt[i]);
                checker->add(e / std::max({1.0, std::fabs(double(tt[i])), std::fabs(1.0 - tt[i])}), t.firstRow + i, t.source);
            }
        }
        if (!writer) writer = std::make_unique<TableWriter>(outPath, 4, npyOut ? std::optional<std::size_t>(reader.totalRows().value_or(n)) : std::nullopt);
        writer->append(flatten(out));
    }
    if (checker) checker->finish();
    if (!writer) writer = std::make_unique<TableWriter>(outPath, 4, std::optional<std::size_t>(0));
    writer->commit();
    return kOk;
}

/// Integer track id in column 0 of row r.
long long trackId(const Table& t, std::size_t r) {
    double v = t.at(r, 0);
    if (v != std::floor(v) || std::fabs(v) > 9.0e15)
        throw InputError(t.where(r, 0) + ": track id " + num(v) + " is not an integer");
    return static_cast<long long>(v);
}

int runTracks(const Args& args, Backend& be) {
    const bool withIds = args.flag("tracks"), clamp = args.flag("clamp");
    if (args.flag("nlerp")) throw UsageError("--nlerp goes with --pairs; keyframe tracks are sampled by SLERP");
    const std::string pk = args.required("keys"), pt = args.required("times");
    if ((pk == "-" || pk.empty()) && (pt == "-" || pt.empty())) throw UsageError("--keys and --times cannot both be stdin");
    const std::size_t c0 = withIds ? 1 : 0;  // first column after the track id
    Table tk = readTable(pk, {{withIds ? 6u : 5u}, false, false,
                              withIds ? "keys (track,time,x,y,z,w)" : "keys (time,x,y,z,w)"});
    Table tq = readTable(pt, {{withIds ? 2u : 1u}, false, true, withIds ? "queries (track,time)" : "query times"});

    // Tracks in the order of their first row in K; the rows of a track must be contiguous.
    std::map<long long, std::size_t> index;  // track id -> track
    std::vector<long long> ids;
    std::vector<std::size_t> firstRow;
    std::vector<std::uint32_t> koff{0};
    std::vector<float> times(tk.rows);
    std::vector<Quat> keys(tk.rows);
    for (std::size_t r = 0; r < tk.rows; ++r) {
        const long long id = withIds ? trackId(tk, r) : 0;
        if (ids.empty() || id != ids.back()) {
            if (auto it = index.find(id); it != index.end())
                throw InputError(tk.where(r, 0) + ": track " + std::to_string(id) + " appears again after track " +
                                 std::to_string(ids.back()) + " (its keys start at " + tk.where(firstRow[it->second]) +
                                 "); the rows of a track must be contiguous");
            if (!ids.empty()) koff.push_back(std::uint32_t(r));
            index[id] = ids.size();
            ids.push_back(id);
            firstRow.push_back(r);
        }
        times[r] = float(tk.at(r, c0));
        keys[r] = quatAt(tk, r, c0 + 1, "(x,y,z,w)");
        if (r > firstRow.back() && !(times[r] > times[r - 1]))
            throw InputError(tk.where(r, c0) + ": key time " + num(times[r]) + " is not after the previous key's " +
                             num(times[r - 1]) + " (" + tk.where(r - 1) + ")" +
                             (withIds ? " of track " + std::to_string(id) : std::string()) +
                             "; key times must be strictly increasing (as float32)");
    }
    koff.push_back(std::uint32_t(tk.rows));
    const std::size_t nt = ids.size();

    // Queries grouped by track (stable), results scattered back to T's order.
    const std::size_t m = tq.rows;
    std::vector<std::size_t> trackOf(m);
    std::vector<std::uint32_t> qoff(nt + 1, 0);
    for (std::size_t r = 0; r < m; ++r) {
        std::size_t j = 0;
        if (withIds) {
            const long long id = trackId(tq, r);
            auto it = index.find(id);
            if (it == index.end())
                throw InputError(tq.where(r, 0) + ": track " + std::to_string(id) + " has no keys in " + tk.source);
            j = it->second;
        }
        trackOf[r] = j;
        ++qoff[j + 1];
    }
    for (std::size_t j = 0; j < nt; ++j) qoff[j + 1] += qoff[j];
    std::vector<std::size_t> order(m);  // sorted position -> row of T
    {
        std::vector<std::uint32_t> next(qoff.begin(), qoff.end() - 1);
        for (std::size_t r = 0; r < m; ++r) order[next[trackOf[r]]++] = r;
    }
    std::vector<float> qt(m);
    for (std::size_t s = 0; s < m; ++s) qt[s] = float(tq.at(order[s], c0));

    std::vector<Quat> sorted(m);
    KeyframeTracks tracks{koff, times, keys};
    try {
        if (be.cpu()) cpu::sampleTracks<float>(tracks, qoff, qt, sorted, clamp);
        else gpu::sampleTracks(be.ctx(), tracks, qoff, qt, sorted, clamp);
    } catch (const TrackRangeError& e) {
        const std::size_t r = order[e.query], j = e.track;
        const std::size_t k0 = koff[j], k1 = koff[j + 1] - 1;
        throw InputError(tq.where(r, c0) + ": time " + num(e.time) + " is outside the key range [" + num(times[k0]) + ", " +
                         num(times[k1]) + "]" + (withIds ? " of track " + std::to_string(ids[j]) : std::string()) + " (" +
                         tk.where(firstRow[j]) + "-" + std::to_string(tk.lines.empty() ? k1 + 1 : tk.lines[k1]) +
                         "); --clamp clamps query times to the range");
    }
    if (be.check()) {
        std::vector<double> timesd(times.begin(), times.end()), qtd(qt.begin(), qt.end());
        std::vector<Quatd> keysd(keys.size()), ref(m);
        for (std::size_t i = 0; i < keys.size(); ++i) keysd[i] = toD(keys[i]);
        cpu::sampleTracks<double>(KeyframeTracksd{koff, timesd, keysd}, qoff, qtd, ref, clamp);
        Checker c("quaternion components", kSlerpTol);
        for (std::size_t s = 0; s < m; ++s) {
            const Quat& g = sorted[s];
            double e = std::max({std::fabs(g.x - ref[s].x), std::fabs(g.y - ref[s].y), std::fabs(g.z - ref[s].z),
                                 std::fabs(g.w - ref[s].w)});
            c.add(e, order[s], tq.source);
        }
        c.finish();
    }
    std::vector<Quat> out(m);
    for (std::size_t s = 0; s < m; ++s) out[order[s]] = sorted[s];
    writeTable(args.value("output", "-"), m, 4, flatten(out));
    return kOk;
}

}  // namespace

int cmdSlerp(const std::vector<std::string>& argv) {
    auto specs = withCommon({
        {"pairs", 0, true, "pairs to interpolate: rows x0,y0,z0,w0,x1,y1,z1,w1,t", "P"},
        {"nlerp", 0, false, "with --pairs: normalised linear interpolation instead (cheaper, not constant speed)", ""},
        {"keys", 0, true, "keyframes: rows time,x,y,z,w (with --tracks: track,time,x,y,z,w)", "K"},
        {"times", 0, true, "query times: rows time (with --tracks: track,time)", "T"},
        {"tracks", 0, false, "K and T start with an integer track id; the rows of a track are contiguous in K, in any order in T", ""},
        {"clamp", 0, false, "clamp query times to their track's key range (default: an error)", ""},
        {"output", 'o', true, "output file (.csv or .npy; '-' or none = stdout)", "OUT"},
    });
    if (handleHelp(argv, "quatvk slerp --pairs P [--nlerp] [-o OUT]\n       quatvk slerp --keys K --times T [--tracks] [--clamp] [-o OUT]", specs,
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
