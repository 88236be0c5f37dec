// quatvk sample: keyframe tracks sampled at query times (glTF's samplers, NLERP, and scipy's
// RotationSpline), many tracks per call. Also behind quatvk slerp --keys/--times.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <span>

#include "commands.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/slerp.hpp"
#include "quatvk/tolerances.hpp"
#include "quatvk/tracks.hpp"
#include "sample.hpp"

namespace quatvk::cli {
namespace {

/// The shortest of %.15g, %.16g, %.17g that reads back as v.
std::string num(double v) {
    char b[64];
    for (int p = 15; p <= 17; ++p) {
        std::snprintf(b, sizeof b, "%.*g", p, v);
        if (std::strtod(b, nullptr) == v) break;
    }
    return b;
}

long long trackId(const Table& t, std::size_t r) { return integerId(t, r, "track id"); }

double maxDiff(const Quat& g, const Quatd& r) {
    return std::max({std::fabs(g.x - r.x), std::fabs(g.y - r.y), std::fabs(g.z - r.z), std::fabs(g.w - r.w)});
}

}  // namespace

Quat quatAt(const Table& t, std::size_t r, std::size_t c0, const char* name, bool zeroOk) {
    Quat q{float(t.at(r, c0)), float(t.at(r, c0 + 1)), float(t.at(r, c0 + 2)), float(t.at(r, c0 + 3))};
    const double n2 = normSquared(q);
    if (zeroOk ? !finiteNorm(n2) : !rotationNorm(n2))
        throw InputError(t.where(r, c0) + ": quaternion " + name + " (columns " + std::to_string(c0 + 1) + "-" +
                         std::to_string(c0 + 4) + ") has " + (zeroOk ? "a non-finite" : "zero or non-finite") +
                         " norm" + (zeroOk ? "" : "; it is not a rotation"));
    return q;
}

int runSample(const Args& args, Backend& be, const SampleMode& mode, const char* clampHint) {
    const bool withIds = args.flag("tracks");
    const bool cubic = !mode.spline && mode.options.interp == Interp::cubicspline;
    const std::string pk = args.required("keys"), pt = args.required("times");
    if ((pk == "-" || pk.empty()) && (pt == "-" || pt.empty()))
        throw UsageError("--keys and --times cannot both be stdin");
    const std::size_t c0 = withIds ? 1 : 0;  // first column after the track id
    const bool tcubic = mode.pose && mode.translation == TranslationInterp::cubicspline;
    const std::size_t tcol = c0 + (cubic ? 13 : 5);  // --kind pose: the first translation column
    const std::size_t keyCols = tcol + (mode.pose ? (tcubic ? 9 : 3) : 0);
    const std::string keyWhat = std::string("keys (") + (withIds ? "track," : "") +
                                (cubic ? "time,in_x,in_y,in_z,in_w,x,y,z,w,out_x,out_y,out_z,out_w" : "time,x,y,z,w") +
                                (mode.pose ? translationColumns(tcubic) : std::string()) + ")";
    Table tk = readTable(pk, {{keyCols}, false, false, keyWhat, false, c0 + 1});  // quaternions after the time
    // An empty times file is bad input (exit 2), as for every command that reads data. clamp
    // takes +-inf times (the end keys; quatvk/tracks.hpp): read with infinities allowed, then
    // NaN and non-finite track ids refused by line and column, as the reader would.
    const bool infOk = mode.options.extrapolate == Extrapolate::clamp;
    Table tq = readTable(pt, {{c0 + 1}, infOk, false, withIds ? "queries (track,time)" : "query times"});
    if (infOk)
        for (std::size_t r = 0; r < tq.rows; ++r)
            for (std::size_t c = 0; c <= c0; ++c)
                if (std::isnan(tq.at(r, c)) || (c < c0 && !std::isfinite(tq.at(r, c))))
                    throw InputError(tq.where(r, c) + ": non-finite value " + num(tq.at(r, c)) +
                                     (c < c0 ? " (a track id must be a finite integer)"
                                             : " (NaN is not a time; --extrapolate clamp takes inf and -inf)"));

    // Tracks in the order of their first row in K; the rows of a track must be contiguous.
    std::map<long long, std::size_t> index;  // track id -> track
    std::vector<long long> ids;
    std::vector<std::size_t> firstRow;
    std::vector<std::uint32_t> koff{0};
    std::vector<double> times(tk.rows);
    std::vector<Quat> keys(tk.rows), tin(cubic ? tk.rows : 0), tout(cubic ? tk.rows : 0);
    PoseKeys poseKeys;  // --kind pose
    if (mode.pose) {
        poseKeys.values.resize(tk.rows);
        poseKeys.tin.resize(tcubic ? tk.rows : 0);
        poseKeys.tout.resize(tcubic ? tk.rows : 0);
    }
    auto trackName = [&](long long id) { return withIds ? " of track " + std::to_string(id) : std::string(); };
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
        times[r] = tk.at(r, c0);
        if (cubic) {
            tin[r] = quatAt(tk, r, c0 + 1, "in-tangent", true);
            keys[r] = quatAt(tk, r, c0 + 5, "(x,y,z,w)");
            tout[r] = quatAt(tk, r, c0 + 9, "out-tangent", true);
        } else {
            keys[r] = quatAt(tk, r, c0 + 1, "(x,y,z,w)");
        }
        if (mode.pose) readTranslationRow(tk, r, tcol, tcubic, poseKeys);
        if (r > firstRow.back() && !(times[r] > times[r - 1]))
            throw InputError(tk.where(r, c0) + ": key time " + num(times[r]) + " is not after the previous key's " +
                             num(times[r - 1]) + " (" + tk.where(r - 1) + ")" + trackName(id) +
                             "; key times must be strictly increasing");
    }
    koff.push_back(std::uint32_t(tk.rows));
    const std::size_t nt = ids.size();
    if (mode.spline)
        for (std::size_t j = 0; j < nt; ++j)
            if (koff[j + 1] - koff[j] < 2)
                throw InputError(tk.where(firstRow[j]) + ": track" +
                                 (withIds ? " " + std::to_string(ids[j]) : std::string()) +
                                 " has one key; a rotation spline needs at least two");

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
    if (nt == 0 && m > 0) throw InputError(tq.where(0) + ": there are queries but " + tk.source + " has no keys");
    for (std::size_t j = 0; j < nt; ++j) qoff[j + 1] += qoff[j];
    std::vector<std::size_t> order(m);  // sorted position -> row of T
    {
        std::vector<std::uint32_t> next(qoff.begin(), qoff.end() - 1);
        for (std::size_t r = 0; r < m; ++r) order[next[trackOf[r]]++] = r;
    }
    std::vector<double> qt(m);
    for (std::size_t s = 0; s < m; ++s) qt[s] = tq.at(order[s], c0);

    auto rangeError = [&](const TrackRangeError& e) {
        const std::size_t r = order[e.query], j = e.track;
        const std::size_t k0 = koff[j], k1 = koff[j + 1] - 1;
        const std::string range = " the key range [" + num(times[k0]) + ", " + num(times[k1]) + "]" +
                                  trackName(ids[j]) + " (" + tk.where(firstRow[j]) + "-" +
                                  std::to_string(tk.lines.empty() ? k1 + 1 : tk.lines[k1]) + ")";
        if (e.fraction != 0)
            return InputError(tq.where(r, c0) + ": time " + num(e.time) + " lies " + num(std::fabs(e.fraction)) +
                              " end intervals outside" + range + "; --extrapolate extend reaches " + num(kSlerpMaxT) +
                              " of them (beyond, float32 keeps no accuracy)");
        return InputError(tq.where(r, c0) + ": time " + num(e.time) + " is outside" + range + "; " + clampHint);
    };

    const std::size_t outCols = mode.rates ? 10 : 4;
    std::vector<float> sortedVals(m * outCols);
    std::vector<Quat> sorted(m);
    KeyframeTracks tracks{koff, times, keys, tin, tout};
    if (mode.spline) {
        const RotationSplines splines = cpu::fitRotationSplines(tracks);
        std::vector<Quatd> ref(m);
        std::vector<Vec3d> w(mode.rates ? m : 0), a(mode.rates ? m : 0);
        std::vector<Vec3> gw(mode.rates ? m : 0), ga(mode.rates ? m : 0);
        try {
            if (be.cpu() || be.check())
                cpu::sampleRotationSplines(splines, qoff, qt, ref, w, a, mode.options.extrapolate);
            if (!be.cpu())
                gpu::sampleRotationSplines(be.ctx(), splines, qoff, qt, sorted, gw, ga, mode.options.extrapolate);
        } catch (const TrackRangeError& e) {
            throw rangeError(e);
        }
        if (be.cpu()) {
            for (std::size_t s = 0; s < m; ++s)
                sorted[s] = {float(ref[s].x), float(ref[s].y), float(ref[s].z), float(ref[s].w)};
            for (std::size_t s = 0; s < gw.size(); ++s) {
                gw[s] = {float(w[s].x), float(w[s].y), float(w[s].z)};
                ga[s] = {float(a[s].x), float(a[s].y), float(a[s].z)};
            }
        } else if (be.check()) {
            Checker c("quaternion components", kSplineTol);
            for (std::size_t s = 0; s < m; ++s) c.add(maxDiff(sorted[s], ref[s]), order[s], tq.source);
            c.finish();
            if (mode.rates) {
                // max component |gpu - cpu| of the rate and of the acceleration over their bounds
                // (compare::splineRate, splineAcceleration): tolerance 1.
                Checker r(
                    "rates and accelerations (error / (1e-6 + 1e-5 |rate|), / (1e-6 + 1e-5 max(|acceleration|, "
                    "|rate|^2)))",
                    1.0);
                for (std::size_t s = 0; s < m; ++s)
                    r.add(std::max(compare::splineRate(gw[s], w[s]), compare::splineAcceleration(ga[s], a[s], w[s])),
                          order[s], tq.source);
                r.finish();
            }
        }
        for (std::size_t s = 0; s < m; ++s) {
            float* o = &sortedVals[order[s] * outCols];
            const Quat& q = sorted[s];
            o[0] = q.x;
            o[1] = q.y;
            o[2] = q.z;
            o[3] = q.w;
            if (mode.rates) {
                const float v[6] = {gw[s].x, gw[s].y, gw[s].z, ga[s].x, ga[s].y, ga[s].z};
                for (int i = 0; i < 6; ++i) o[4 + i] = v[i];
            }
        }
        requireFinite(sortedVals, outCols, tq, "sampled rotation", "the rotation spline overflows float32 here");
        writeTable(args.value("output", "-"), m, outCols, sortedVals);
        return kOk;
    }
    if (mode.pose) return samplePoses(args, be, mode, tracks, poseKeys, qoff, qt, order, tq, rangeError);
    try {
        if (be.cpu()) cpu::sampleTracks<float>(tracks, qoff, qt, sorted, mode.options);
        else gpu::sampleTracks(be.ctx(), tracks, qoff, qt, sorted, mode.options);
    } catch (const TrackRangeError& e) {
        throw rangeError(e);
    }
    if (be.check()) {
        auto toD = [](const std::vector<Quat>& v) {
            std::vector<Quatd> d(v.size());
            for (std::size_t i = 0; i < v.size(); ++i) d[i] = {v[i].x, v[i].y, v[i].z, v[i].w};
            return d;
        };
        std::vector<Quatd> keysd = toD(keys), tind = toD(tin), toutd = toD(tout), ref(m);
        cpu::sampleTracks<double>(KeyframeTracksd{koff, times, keysd, tind, toutd}, qoff, qt, ref, mode.options);
        // Extrapolation amplifies rounding: the error over max(1, |u|) counts (quatvk/tracks.hpp).
        Checker c("quaternion components", cubic ? kSplineTol : kSlerpTol);
        for (std::size_t s = 0; s < m; ++s) {
            std::size_t j = trackOf[order[s]];
            const std::size_t k0 = koff[j], k1 = koff[j + 1] - 1;
            double scale = 1;
            if (mode.options.extrapolate == Extrapolate::extend && k1 > k0 && (qt[s] < times[k0] || qt[s] > times[k1]))
                scale = std::max(1.0, qt[s] < times[k0] ? (times[k0] - qt[s]) / (times[k0 + 1] - times[k0]) + 1
                                                        : (qt[s] - times[k1]) / (times[k1] - times[k1 - 1]) + 1);
            c.add(maxDiff(sorted[s], ref[s]) / scale, order[s], tq.source);
        }
        c.finish();
    }
    for (std::size_t s = 0; s < m; ++s) {
        const std::size_t r = order[s];
        const Quat& q = sorted[s];
        float* o = &sortedVals[r * outCols];
        o[0] = q.x;
        o[1] = q.y;
        o[2] = q.z;
        o[3] = q.w;
    }
    requireFinite(sortedVals, outCols, tq, "sampled quaternion",
                  cubic ? "the cubic spline's value is zero at this time (its tangents cancel the keys): no rotation"
                        : "the interpolation overflows float32 here");
    writeTable(args.value("output", "-"), m, outCols, sortedVals);
    return kOk;
}

int cmdSample(const std::vector<std::string>& argv) {
    auto specs = withCommon({
        {"keys", 0, true,
         "keyframes: rows time,x,y,z,w (cubicspline: time,in_x..in_w,x..w,out_x..out_w; with --tracks a\n"
         "track id first)",
         "K"},
        {"times", 0, true, "query times: rows time (with --tracks: track,time)", "T"},
        {"tracks", 0, false,
         "K and T start with an integer track id; the rows of a track are contiguous in K, in any order in T", ""},
        {"interp", 0, true,
         "slerp (default; glTF LINEAR), nlerp, step, cubicspline (glTF), spline (scipy's\nRotationSpline)", "MODE"},
        {"extrapolate", 0, true, "outside a track's key range: error (default), clamp, extend", "HOW"},
        {"rates", 0, false, "spline only: rows x,y,z,w,wx,wy,wz,ax,ay,az (angular rate rad/s, acceleration rad/s^2)",
         ""},
        {"kind", 0, true,
         "rotation (default) or pose: K rows end with translation columns tx,ty,tz\n(--translation-interp "
         "cubicspline: in_tx,in_ty,in_tz,tx,ty,tz,out_tx,out_ty,out_tz); rows\nx,y,z,w,tx,ty,tz out",
         "KIND"},
        {"translation-interp", 0, true, "--kind pose: linear (default; glTF LINEAR), step, cubicspline (glTF)", "MODE"},
        {"output", 'o', true, "output file (.csv or .npy; '-' or none = stdout)", "OUT"},
    });
    if (handleHelp(argv,
                   "quatvk sample --keys K --times T [--tracks] [--interp slerp|nlerp|step|cubicspline|spline]\n"
                   "              [--extrapolate error|clamp|extend] [--rates]\n"
                   "              [--kind rotation|pose] [--translation-interp linear|step|cubicspline] [-o OUT]",
                   specs,
                   "Samples keyframe tracks at query times, one output row x,y,z,w per row of T in T's order.\n"
                   "Times are read and kept as double. Key times strictly increasing per track.\n"
                   "  slerp        SLERP between the keys around the query, shortest arc (scipy's Slerp)\n"
                   "  nlerp        normalised linear interpolation, shortest arc (cheap, not constant speed)\n"
                   "  step         the key at or before the query\n"
                   "  cubicspline  glTF's cubic Hermite on the components with the keys' in/out tangents\n"
                   "               (scaled by the interval length), normalised\n"
                   "  spline       scipy's RotationSpline (continuous angular rate and acceleration), fitted\n"
                   "               per track in double; --rates adds the angular rate and acceleration\n"
                   "Outside a track's range: error (names the row), clamp (the end key), extend (the end\n"
                   "interval's motion continued at constant angular velocity; step holds the end key;\n"
                   "spline continues the end segment's cubic, as scipy does; clamp gives zero rates).\n"
                   "A track with one key is constant (spline: two keys at least).\n"
                   "--kind pose: rigid-motion tracks (glTF TRS rotation and translation, sharing each key row's\n"
                   "time): the translation columns follow the rotation's, interpolated by --translation-interp\n"
                   "  linear       (1 - u) a + u b between the keys around the query\n"
                   "  step         the key at or before the query\n"
                   "  cubicspline  glTF's cubic Hermite with the in/out tangents scaled by the interval length\n"
                   "with the same --extrapolate (extend: the end interval's line; step holds the end key).\n"
                   "Guide: docs/guide/tracks.md."))
        return kOk;
    Args args(argv, specs);
    SampleMode mode;
    const std::string interp = args.value("interp", "slerp"), ex = args.value("extrapolate", "error");
    if (interp == "slerp") mode.options.interp = Interp::slerp;
    else if (interp == "nlerp") mode.options.interp = Interp::nlerp;
    else if (interp == "step") mode.options.interp = Interp::step;
    else if (interp == "cubicspline") mode.options.interp = Interp::cubicspline;
    else if (interp == "spline") mode.spline = true;
    else throw UsageError("--interp: unknown mode '" + interp + "' (slerp, nlerp, step, cubicspline, spline)");
    mode.rates = args.flag("rates");
    const std::string kind = args.value("kind", "rotation"), ti = args.value("translation-interp", "linear");
    if (kind == "pose") mode.pose = true;
    else if (kind != "rotation") throw UsageError("--kind: unknown kind '" + kind + "' (rotation, pose)");
    if (ti == "linear") mode.translation = TranslationInterp::linear;
    else if (ti == "step") mode.translation = TranslationInterp::step;
    else if (ti == "cubicspline") mode.translation = TranslationInterp::cubicspline;
    else throw UsageError("--translation-interp: unknown mode '" + ti + "' (linear, step, cubicspline)");
    if (args.flag("translation-interp") && !mode.pose) throw UsageError("--translation-interp goes with --kind pose");
    if (mode.pose && mode.spline) throw UsageError("--kind pose takes the glTF modes, not --interp spline");
    if (mode.rates && !mode.spline) throw UsageError("--rates goes with --interp spline");
    if (ex == "error") mode.options.extrapolate = Extrapolate::error;
    else if (ex == "clamp") mode.options.extrapolate = Extrapolate::clamp;
    else if (ex == "extend") mode.options.extrapolate = Extrapolate::extend;
    else throw UsageError("--extrapolate: unknown value '" + ex + "' (error, clamp, extend)");
    Backend be(args);
    return runSample(args, be, mode, "--extrapolate clamp or extend accepts it");
}

}  // namespace quatvk::cli
