#include "plot_skin.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "svg.hpp"

namespace quatvk::demo {

namespace {

constexpr double kDeg = 180 / std::numbers::pi;

std::string fmt(const char* f, double v) {
    char b[64];
    std::snprintf(b, sizeof b, f, v);
    return b;
}

}  // namespace

std::string plotSkin(const Take& take, const PipelineResult& r, bool standalone, std::string* caption) {
    const SkinResult& k = r.skin;
    const Skeleton& sk = take.skeleton;
    std::string joint = "-";
    if (k.joint >= 0)
        joint = sk.names[std::size_t(sk.parent[std::size_t(k.joint)])] + "/" + sk.names[std::size_t(k.joint)];
    const double w = k.ringWeight;
    // left: performer 1 over the take
    svg::Plot t;
    t.title = "ring on the " + joint + " joint, performer 1";
    t.x = {"time", "s"};
    t.y = {"ring radius / rest radius", ""};
    t.legendBottom = true;
    svg::Series low{"LBS lower bound (the bones' angle)", k.time, k.lbsLow, svg::Series::Line, "#999999", "4,3", 1.2};
    svg::Series lt{"LBS (linear blend)", k.time, k.lbsRing, svg::Series::Line, "#d62728", "", 1.6};
    svg::Series dt{"DQS (dual quaternion)", k.time, k.dqsRing, svg::Series::Line, "#1f77b4", "", 1.6};
    t.series = {low, lt, dt};
    {  // the curves in the upper part, the legend below them
        double lo = 1;
        for (const auto* v : {&k.lbsLow, &k.lbsRing, &k.dqsRing})
            for (double x : *v) lo = std::isfinite(x) ? std::min(lo, x) : lo;
        const double span = std::max(1 - lo, 1e-3);
        t.y.lo = lo - 0.6 * span, t.y.hi = 1 + 0.1 * span;
    }
    // right: the twist sweep, with the take's characters as dots
    svg::Plot s;
    s.title = "twist sweep at the " + joint + " joint (rest pose, child turned)";
    s.x = {"twist angle", "deg"};
    s.y = {"relative to rest", ""};
    s.x.lo = 0, s.x.hi = 180;
    s.y.lo = 0, s.y.hi = 1.3;  // room for the legend above the lines
    s.legendBottom = false;
    std::vector<double> deg, theory;
    for (double a : k.sweepAngle) {
        deg.push_back(a * kDeg);
        const double c = std::cos(a);
        theory.push_back(std::sqrt(std::max(0.0, w * w + (1 - w) * (1 - w) + 2 * w * (1 - w) * c)));
    }
    svg::Series th{"theory: LBS ring = cos(twist / 2)", deg, theory, svg::Series::Line, "#999999", "4,3", 1.2};
    svg::Series ls{"LBS ring radius", deg, k.sweepLbs, svg::Series::Line, "#d62728", "", 1.8};
    svg::Series ds{"DQS ring radius", deg, k.sweepDqs, svg::Series::Line, "#1f77b4", "", 1.8};
    svg::Series pts{"the take's characters (LBS ring)", {}, {}, svg::Series::Markers, "#ff7f0e", "", 1.6};
    const std::size_t n = k.allTwist.size(), step = n > 600 ? (n + 599) / 600 : 1;  // at most ~600 dots
    for (std::size_t i = 0; i < n; i += step) pts.x.push_back(k.allTwist[i] * kDeg), pts.y.push_back(k.allLbs[i]);
    s.series = {th, ls, ds, pts};
    if (caption) {
        *caption = "(f) Skinning a capsule mesh (" + std::to_string(k.vertices) + " vertices, " +
                   std::to_string(k.influences) + " influences weighted by distance) with every performer's poses (" +
                   std::to_string(k.characters) + " characters: performer 1 at " + std::to_string(k.framesSkinned1) +
                   " frames, the others at " + std::to_string(k.framesSkinned) +
                   " each, and the sweep), LBS and DQS on the GPU. The radius of the mesh ring on the " + joint +
                   " joint relative to its rest radius (ring weights " + fmt("%.2f", w) + "/" + fmt("%.2f", 1 - w) +
                   "). Left: over performer 1's take (twist up to " + fmt("%.0f", k.maxTwist * kDeg) +
                   " deg): LBS shrinks the ring wherever the joint turns, never below the bound the bones' angle "
                   "sets; DQS keeps it. Right: the rest pose with the child segment twisted about its bone: LBS "
                   "collapses the ring to a point at 180 deg (the candy wrapper), DQS keeps its radius, and with it "
                   "the area of the cross-section (the volume near the joint).";
    }
    return svg::document({t, s}, 620, 380, "", standalone);
}

}  // namespace quatvk::demo
