// quatvk align --ransac: RANSAC rigid alignment with gross outliers (quatvk/ransac.hpp).
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "align_common.hpp"
#include "commands.hpp"
#include "quatvk/ransac.hpp"

namespace quatvk::cli {

int cmdAlignRansac(const std::vector<std::string>& argv) {
    auto specs = withCommon({
        {"src", 0, true, "source points a (x,y,z per row; with --groups: id,x,y,z)", "A"},
        {"dst", 0, true, "target points b, row-aligned with A", "B"},
        {"ransac", 0, false, "RANSAC: a rigid fit robust to gross outliers (this mode)", ""},
        {"threshold", 0, true, "inlier threshold on |b - (R a + t)|, in data units (> 0; required)", "T"},
        {"hypotheses", 0, true, "3-point hypotheses per problem (default 256)", "H"},
        {"seed", 0, true, "seed of the sample hash (default 0; the same seed gives the same answer)", "S"},
        {"groups", 0, false, "a leading integer group id per row: one problem per group (groups contiguous)", ""},
        {"json", 0, false, "JSON instead of CSV: the same fields plus matrix, points, group id", ""},
        {"output", 'o', true, "output file ('-' or none = stdout; .npy for NumPy)", "OUT"},
    });
    if (handleHelp(argv,
                   "quatvk align --ransac --src A --dst B --threshold T [--hypotheses H] [--seed S] [--groups] "
                   "[--json] [-o OUT]",
                   specs,
                   "Rigid fit b ~= R(q) a + t robust to gross outliers: per problem, H samples of 3 points are\n"
                   "fitted exactly and scored by the number of points with |b - (R a + t)| <= T; the best is\n"
                   "refined by Horn fits of its inliers until the inlier set stops changing.\n"
                   "Output: one CSV row per problem (per group, in input order):\n"
                   "  qx,qy,qz,qw,tx,ty,tz,rmsd,inliers,flags\n"
                   "rmsd over the inliers, inliers = their count. flags: those of `quatvk align` (see its\n"
                   "--help), and 64 = no consensus (fewer than 3 points, or no sample with 3 inliers):\n"
                   "identity, zero translation. Without --groups no consensus is an error (exit 2).\n"))
        return kOk;
    Args args(argv, specs);
    std::string pa = args.required("src"), pb = args.required("dst");
    if ((pa == "-" || pa.empty()) && (pb == "-" || pb.empty()))
        throw UsageError("--src and --dst cannot both be stdin");
    RansacOptions o;
    if (!args.value("threshold")) throw UsageError("--ransac needs --threshold T (the inlier residual norm, > 0)");
    o.threshold = args.number("threshold", 0);
    if (!(o.threshold > 0)) throw UsageError("--threshold must be > 0, got " + args.value("threshold", ""));
    const long long H = args.integer("hypotheses", 256);
    if (H < 1 || H > (long long)kRansacMaxHypotheses)
        throw UsageError("--hypotheses must be 1.." + std::to_string(kRansacMaxHypotheses) + ", got " +
                         std::to_string(H));
    o.hypotheses = std::uint32_t(H);
    const long long seed = args.integer("seed", 0);
    if (seed < 0) throw UsageError("--seed must be >= 0, got " + std::to_string(seed));
    o.seed = std::uint64_t(seed);
    const bool grouped = args.flag("groups"), json = args.flag("json");
    if (json && TableWriter::isNpy(args.value("output", "-")))
        throw UsageError("--json writes JSON text: give a .json (or any non-.npy) output name, not '" +
                         args.value("output", "-") + "'");
    Backend be(args);
    if (be.check()) throw UsageError("--check is not available with --ransac");
    const std::size_t c0 = grouped ? 1 : 0;
    const char* what = grouped ? "points (id,x,y,z)" : "points (x,y,z)";
    Table ta = readTable(pa, {{3 + c0}, false, false, what, false, c0});
    Table tb = readTable(pb, {{3 + c0}, false, false, what, false, c0});
    if (ta.rows != tb.rows)
        throw InputError(tb.source + " has " + std::to_string(tb.rows) + " rows and " + ta.source + " has " +
                         std::to_string(ta.rows) + "; source and target points must be row-aligned");
    Groups g{{0, std::uint32_t(ta.rows)}, {0}};
    if (grouped) {
        g = readGroups(ta);
        for (std::size_t r = 0; r < tb.rows; ++r)
            if (integerId(tb, r, "group id") != integerId(ta, r, "group id"))
                throw InputError(tb.where(r, 0) + ": group id differs from " + ta.where(r, 0) +
                                 "; the files must be row-aligned");
    }
    const std::vector<std::uint32_t>& offsets = g.offsets;
    const std::vector<long long>& ids = g.ids;
    std::vector<Vec3> a = toVec3(ta, c0), b = toVec3(tb, c0);
    const std::size_t G = ids.size();
    std::vector<AlignResult> out(G);
    std::vector<std::uint8_t> inl(a.size());
    if (be.cpu()) cpu::alignRansac<float>(a, b, offsets, out, inl, o);
    else gpu::alignRansac(be.ctx(), a, b, offsets, out, inl, o);
    std::vector<std::size_t> count(G, 0);
    for (std::size_t g = 0; g < G; ++g)
        for (std::uint32_t i = offsets[g]; i < offsets[g + 1]; ++i) count[g] += inl[i];
    if (!grouped && (out[0].flags & kAlignNoConsensus))
        throw InputError(ta.source + ": no consensus: " +
                         (ta.rows < 3 ? std::string("fewer than 3 points")
                                      : "no sample of " + std::to_string(H) + " has 3 or more points within " +
                                            "--threshold " + args.value("threshold", "")));
    std::size_t flagged = 0, first = 0;
    for (std::size_t i = 0; i < G; ++i)
        if (out[i].flags && !flagged++) first = i;
    if (flagged)
        std::fprintf(stderr, "quatvk align: warning: %zu problem(s) flagged (see --help), first: %s, flags %u\n",
                     flagged, grouped ? ("group " + std::to_string(ids[first])).c_str() : "the only one",
                     out[first].flags);
    const std::string outPath = args.value("output", "-");
    if (json) {
        std::string s = "[\n";
        for (std::size_t i = 0; i < G; ++i) {
            const AlignResult& r = out[i];
            s += "  {";
            if (grouped) s += "\"group\": " + std::to_string(ids[i]) + ", ";
            s += "\"q\": [" + jsonNum(r.q.x) + ", " + jsonNum(r.q.y) + ", " + jsonNum(r.q.z) + ", " + jsonNum(r.q.w) +
                 "], ";
            s += "\"t\": [" + jsonNum(r.translation.x) + ", " + jsonNum(r.translation.y) + ", " +
                 jsonNum(r.translation.z) + "], ";
            s += "\"rmsd\": " + jsonNum(r.rmsd) + ", \"inliers\": " + std::to_string(count[i]) +
                 ", \"flags\": " + std::to_string(r.flags) + ", ";
            s += "\"points\": " + std::to_string(offsets[i + 1] - offsets[i]) +
                 ", \"matrix\": " + jsonList(r.matrix.m, 9) + ", \"covariance\": " + jsonCovariance(r.covariance) + "}";
            s += i + 1 < G ? ",\n" : "\n";
        }
        s += "]\n";
        writeText(outPath, s);
    } else {
        std::vector<double> v;
        v.reserve(G * 10);
        for (std::size_t i = 0; i < G; ++i) {
            const AlignResult& r = out[i];
            v.insert(v.end(), {r.q.x, r.q.y, r.q.z, r.q.w, r.translation.x, r.translation.y, r.translation.z, r.rmsd,
                               double(count[i]), double(r.flags)});
        }
        writeTable(outPath, G, 10, v);
    }
    return kOk;
}

}  // namespace quatvk::cli
