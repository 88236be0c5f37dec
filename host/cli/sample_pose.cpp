// quatvk sample --kind pose: keyframes with translation columns after the rotation's, sampled into
// poses x,y,z,w,tx,ty,tz (quatvk/rigid_tracks.hpp); the reading of the rest of the keys and the
// queries is runSample's (cmd_sample.cpp).
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "quatvk/rigid_tracks.hpp"
#include "quatvk/tolerances.hpp"
#include "sample.hpp"

namespace quatvk::cli {

std::string translationColumns(bool cubic) {
    return cubic ? ",in_tx,in_ty,in_tz,tx,ty,tz,out_tx,out_ty,out_tz" : ",tx,ty,tz";
}

Vec3 vec3At(const Table& t, std::size_t r, std::size_t c0, const char* name) {
    const Vec3 v{float(t.at(r, c0)), float(t.at(r, c0 + 1)), float(t.at(r, c0 + 2))};
    const float f[3] = {v.x, v.y, v.z};
    for (std::size_t c = 0; c < 3; ++c)
        if (!std::isfinite(f[c]))
            throw InputError(t.where(r, c0 + c) + ": " + name + " component " + formatDouble(t.at(r, c0 + c)) +
                             " does not fit float32 (3.4e38)");
    return v;
}

void readTranslationRow(const Table& t, std::size_t r, std::size_t c0, bool cubic, PoseKeys& keys) {
    if (cubic) {
        keys.tin[r] = vec3At(t, r, c0, "translation in-tangent");
        keys.values[r] = vec3At(t, r, c0 + 3, "translation");
        keys.tout[r] = vec3At(t, r, c0 + 6, "translation out-tangent");
    } else {
        keys.values[r] = vec3At(t, r, c0, "translation");
    }
}

int samplePoses(const Args& args, Backend& be, const SampleMode& mode, const KeyframeTracks& rot, const PoseKeys& keys,
                std::span<const std::uint32_t> qoff, std::span<const double> qt, std::span<const std::size_t> order,
                const Table& tq, const std::function<InputError(const TrackRangeError&)>& rangeError) {
    const std::size_t m = qt.size();
    const RigidTrackOptions opt{mode.options.interp, mode.translation, mode.options.extrapolate};
    const RigidTracks tracks{rot, {rot.keyOffsets, rot.times, keys.values, keys.tin, keys.tout}};
    std::vector<Pose> sorted(m);
    try {
        if (be.cpu()) cpu::sampleRigidTracks<float>(tracks, qoff, qt, sorted, opt);
        else gpu::sampleRigidTracks(be.ctx(), tracks, qoff, qt, sorted, opt);
    } catch (const TrackRangeError& e) {
        throw rangeError(e);
    }
    if (be.check()) {
        auto q4 = [](std::span<const Quat> v) {
            std::vector<Quatd> d(v.size());
            for (std::size_t i = 0; i < v.size(); ++i) d[i] = {v[i].x, v[i].y, v[i].z, v[i].w};
            return d;
        };
        auto v3 = [](std::span<const Vec3> v) {
            std::vector<Vec3d> d(v.size());
            for (std::size_t i = 0; i < v.size(); ++i) d[i] = {v[i].x, v[i].y, v[i].z};
            return d;
        };
        const std::vector<Quatd> k = q4(rot.keys), ki = q4(rot.inTangents), ko = q4(rot.outTangents);
        const std::vector<Vec3d> v = v3(keys.values), vi = v3(keys.tin), vo = v3(keys.tout);
        const RigidTracksd d{{rot.keyOffsets, rot.times, k, ki, ko}, {rot.keyOffsets, rot.times, v, vi, vo}};
        std::vector<Posed> ref(m);
        cpu::sampleRigidTracks<double>(d, qoff, qt, ref, opt);
        // Extrapolation amplifies rounding: the errors over max(1, |u|) count (quatvk/rigid_tracks.hpp);
        // translations relative to the largest component of the track's keys (and d x tangents).
        Checker cr("pose rotation components", mode.options.interp == Interp::cubicspline ? kSplineTol : kSlerpTol);
        Checker ct("pose translation components (relative to the track's largest key, at least 1)", 2e-6);
        const std::span<const double> times = rot.times;
        for (std::size_t j = 0; j + 1 < qoff.size(); ++j) {
            const std::size_t k0 = rot.keyOffsets[j], k1 = rot.keyOffsets[j + 1] - 1;
            double size = 1;
            for (std::size_t i = k0; i <= k1; ++i) {
                const double di = i < k1 ? times[i + 1] - times[i] : 0;
                for (double c : {v[i].x, v[i].y, v[i].z}) size = std::max(size, std::fabs(c));
                if (!vi.empty())
                    for (double c : {vi[i].x, vi[i].y, vi[i].z, vo[i].x, vo[i].y, vo[i].z})
                        size = std::max(size, di * std::fabs(c));
            }
            for (std::size_t s = qoff[j]; s < qoff[j + 1]; ++s) {
                double scale = 1;
                if (opt.extrapolate == Extrapolate::extend && k1 > k0 && (qt[s] < times[k0] || qt[s] > times[k1]))
                    scale = std::max(1.0, qt[s] < times[k0] ? (times[k0] - qt[s]) / (times[k0 + 1] - times[k0]) + 1
                                                            : (qt[s] - times[k1]) / (times[k1] - times[k1 - 1]) + 1);
                const Pose& g = sorted[s];
                const Posed& r = ref[s];
                const double eq = std::max({std::fabs(g.q.x - r.q.x), std::fabs(g.q.y - r.q.y),
                                            std::fabs(g.q.z - r.q.z), std::fabs(g.q.w - r.q.w)});
                const double et =
                    std::max({std::fabs(g.t.x - r.t.x), std::fabs(g.t.y - r.t.y), std::fabs(g.t.z - r.t.z)});
                cr.add(eq / scale, order[s], tq.source);
                ct.add(et / (scale * size), order[s], tq.source);
            }
        }
        cr.finish();
        ct.finish();
    }
    std::vector<float> vals(m * 7);
    for (std::size_t s = 0; s < m; ++s) {
        const Pose& p = sorted[s];
        float* o = &vals[order[s] * 7];
        const float f[7] = {p.q.x, p.q.y, p.q.z, p.q.w, p.t.x, p.t.y, p.t.z};
        std::copy(f, f + 7, o);
    }
    requireFinite(vals, 7, tq, "sampled pose",
                  "the interpolation overflows float32 here (or a cubic rotation's value is zero)");
    writeTable(args.value("output", "-"), m, 7, vals);
    return kOk;
}

}  // namespace quatvk::cli
