// quatvk skin: linear-blend or dual-quaternion skinning of a mesh by bone transforms (one or more
// characters), from four tables; the result written whole or not at all (writeTable).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "commands.hpp"
#include "quatvk/skin.hpp"

namespace quatvk::cli {
namespace {

std::string num(double v) { return formatDouble(v); }

}  // namespace

int cmdSkin(const std::vector<std::string>& argv) {
    auto specs = withCommon({
        {"vertices", 0, true, "vertices: rows x,y,z", "V"},
        {"indices", 0, true, "bone indices: K integers per row (one row per vertex, 1 <= K <= 8)", "I"},
        {"weights", 0, true, "bone weights: K per row, each row summing to 1 (within 1e-5)", "W"},
        {"transforms", 0, true,
         "bone transforms: rows x,y,z,w,tx,ty,tz (quaternion, then translation); B rows per character", "T"},
        {"bones", 0, true, "bones per character B (default: every row of T, one character)", "B"},
        {"method", 0, true, "lbs (linear blend, the default) or dqs (dual quaternion)", "M"},
        {"output", 'o', true, "output file (.csv or .npy; '-' or none = stdout): rows x,y,z, character after character",
         "OUT"},
    });
    if (handleHelp(argv,
                   "quatvk skin --vertices V --indices I --weights W --transforms T [--bones B] [--method lbs|dqs] "
                   "[-o OUT]",
                   specs,
                   "Skinning: each vertex v moved by its K bones (row i of I and W: bone indices and weights).\n"
                   "lbs: sum_k w_k (R_k v + t_k). dqs (Kavan et al. 2007): each bone's unit dual quaternion,\n"
                   "negated where its real part's dot with the vertex's first influence is negative, blended\n"
                   "with the weights, normalised by the norm of its real part, applied to v. A bone moves p to\n"
                   "R p + t (the quaternion of any non-zero norm is normalised). Weights are used as given; each\n"
                   "row must sum to 1 within 1e-5. T holds C x B rows (C characters of B bones); the output has\n"
                   "C x V rows, character-major. Accuracy on the GPU: 2e-6 x max(1, |p|) per point.\n"
                   "Indices are read as numbers (.npy float32/float64 or CSV): whole numbers 0 <= i < B."))
        return kOk;
    Args args(argv, specs);
    const std::string method = args.value("method", "lbs");
    if (method != "lbs" && method != "dqs") throw UsageError("--method must be lbs or dqs, got '" + method + "'");
    const SkinMethod sm = method == "lbs" ? SkinMethod::linear : SkinMethod::dualQuaternion;
    const std::string outPath = args.value("output", "-");
    const Table tv = readTable(args.required("vertices"), {{3}, false, true, "vertices (x,y,z)", false, 0});
    const Table ti = readTable(args.required("indices"), {{}, false, true, "bone indices (K per row)", false});
    const Table tw = readTable(args.required("weights"), {{}, false, true, "bone weights (K per row)", false, 0});
    const Table tt =
        readTable(args.required("transforms"), {{7}, false, false, "bone transforms (x,y,z,w,tx,ty,tz)", false, 0});
    std::size_t B = tt.rows;
    if (auto b = args.value("bones")) {
        char* end = nullptr;
        const unsigned long long v = std::strtoull(b->c_str(), &end, 10);
        if (b->empty() || *end || (*b)[0] == '-' || v == 0) throw UsageError("--bones must be a positive integer");
        B = std::size_t(v);
    }
    if (tt.rows % B != 0)
        throw InputError(tt.source + " has " + std::to_string(tt.rows) + " rows, not a multiple of --bones " +
                         std::to_string(B) + " (characters x bones)");
    const std::size_t C = tt.rows / B, V = tv.rows;
    for (const Table* t : {&ti, &tw})
        if (t->rows != V)
            throw InputError(t->source + " has " + std::to_string(t->rows) + " rows and " + tv.source + " has " +
                             std::to_string(V) + ": one row of influences per vertex");
    const std::size_t K = V ? ti.cols : 1;
    if (V && (K == 0 || K > kSkinMaxInfluences))
        throw InputError(ti.source + " has " + std::to_string(K) + " columns: 1 to " +
                         std::to_string(kSkinMaxInfluences) + " influences per vertex");
    if (V && tw.cols != K)
        throw InputError(tw.source + " has " + std::to_string(tw.cols) + " columns and " + ti.source + " has " +
                         std::to_string(K) + ": one weight per bone index");

    std::vector<Vec3> v(V);
    for (std::size_t r = 0; r < V; ++r) v[r] = {float(tv.at(r, 0)), float(tv.at(r, 1)), float(tv.at(r, 2))};
    std::vector<std::uint32_t> idx(V * K);
    std::vector<float> w(V * K);
    for (std::size_t r = 0; r < V; ++r) {
        double sum = 0;
        for (std::size_t k = 0; k < K; ++k) {
            const double i = ti.at(r, k);
            if (!(i >= 0 && i < double(B) && i == std::floor(i)))
                throw InputError(ti.where(r, k) + ": bone index " + num(i) +
                                 " is not a whole number 0 <= i < B = " + std::to_string(B));
            idx[r * K + k] = std::uint32_t(i);
            w[r * K + k] = float(tw.at(r, k));
            sum += double(w[r * K + k]);
        }
        if (!(std::fabs(sum - 1.0) <= kSkinWeightSumTol))
            throw InputError(tw.where(r) + ": weights sum to " + num(sum) + ", not 1 (within 1e-5)");
    }
    std::vector<float> t(tt.rows * kSkinPoseSize);
    for (std::size_t r = 0; r < tt.rows; ++r) {
        for (std::size_t c = 0; c < kSkinPoseSize; ++c) t[r * kSkinPoseSize + c] = float(tt.at(r, c));
        const float* q = t.data() + r * kSkinPoseSize;
        if (q[0] == 0 && q[1] == 0 && q[2] == 0 && q[3] == 0)
            throw InputError(tt.where(r) + ": the quaternion is zero: not a rotation");
    }

    Backend be(args);
    const SkinRig rig{v, idx, w, K, B};
    std::vector<Vec3> out(C * V);
    try {
        if (be.cpu()) cpu::skin<float>(sm, rig, t, out);
        else gpu::skin(be.ctx(), sm, rig, t, out);
    } catch (const InvalidArgument& e) {
        // what the checks above leave to the library: a dual-quaternion blend with no rotation, a
        // result beyond float32 (both name the vertex and the character)
        throw InputError(tv.source + ": " + e.what());
    }
    if (be.check()) {
        std::vector<Vec3d> vd(V);
        for (std::size_t r = 0; r < V; ++r) vd[r] = {v[r].x, v[r].y, v[r].z};
        const std::vector<double> wd(w.begin(), w.end()), td(t.begin(), t.end());
        std::vector<Vec3d> ref(C * V);
        cpu::skin<double>(sm, SkinRigT<double>{vd, idx, wd, K, B}, td, ref);
        Checker ck("skinned points (per max(1, |p|))", kSkinRelTol);
        for (std::size_t i = 0; i < C * V; ++i) {
            const Vec3d& p = ref[i];
            const double e =
                std::max({std::fabs(out[i].x - p.x), std::fabs(out[i].y - p.y), std::fabs(out[i].z - p.z)});
            ck.add(e / std::max(1.0, std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z)), i % std::max<std::size_t>(V, 1),
                   tv.source);
        }
        ck.finish(be.ranOn());
    }
    std::vector<float> rows(C * V * 3);
    for (std::size_t i = 0; i < C * V; ++i)
        rows[3 * i] = out[i].x, rows[3 * i + 1] = out[i].y, rows[3 * i + 2] = out[i].z;
    writeTable(outPath, C * V, 3, rows);
    return kOk;
}

}  // namespace quatvk::cli
