#include "plot_fits.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "svg.hpp"

namespace quatvk::demo {
namespace {

constexpr double kDeg = 180 / std::numbers::pi;

/// The empirical CDF of e (degrees, at least 1e-6 for the log axis) at up to 400 points.
void cdf(std::vector<double> e, svg::Series& out) {
    std::sort(e.begin(), e.end());
    const std::size_t n = e.size();
    if (!n) return;
    const std::size_t steps = std::min<std::size_t>(n, 400);
    for (std::size_t k = 0; k < steps; ++k) {
        std::size_t i = steps == 1 ? n - 1 : std::size_t(double(k) * double(n - 1) / double(steps - 1) + 0.5);
        out.x.push_back(std::max(e[i] * kDeg, 1e-6));
        out.y.push_back(double(i + 1) / double(n));
    }
}

}  // namespace

std::string plotFitErrors(const Take& take, const PipelineResult& r, bool standalone, std::string* caption) {
    std::vector<double> plain, robust, plainF, robustF;
    for (std::size_t g = 0; g < r.plainErr.size(); ++g) {
        if (!r.flagged[g]) {
            robust.push_back(r.poseErr[g]);
            if (!r.faultyGroup.empty() && r.faultyGroup[g]) robustF.push_back(r.poseErr[g]);
        }
        if (!std::isnan(r.plainErr[g])) {
            plain.push_back(r.plainErr[g]);
            if (!r.faultyGroup.empty() && r.faultyGroup[g]) plainF.push_back(r.plainErr[g]);
        }
    }
    svg::Plot p;
    p.title =
        "stage 1: rotation error vs truth, plain (alignGroups) and robust (alignRansac, alignGroupsRobust TLS) fits";
    p.x = {"rotation error vs truth", "deg"};
    p.x.log = true;
    p.y = {"fraction of groups with a smaller error", ""};
    p.y.lo = 0, p.y.hi = 1;
    p.legendBottom = true;
    svg::Series a{"plain, all trusted groups", {}, {}, svg::Series::Line, "#d62728", "", 1.6};
    svg::Series b{"robust, all trusted groups", {}, {}, svg::Series::Line, "#1f77b4", "", 1.6};
    svg::Series c{"plain, groups with faults", {}, {}, svg::Series::Line, "#d62728", "5,3", 1.2};
    svg::Series d{"robust, groups with faults", {}, {}, svg::Series::Line, "#1f77b4", "5,3", 1.2};
    cdf(plain, a), cdf(robust, b), cdf(plainF, c), cdf(robustF, d);
    p.series = {a, b};
    if (!plainF.empty()) p.series.push_back(c);
    if (!robustF.empty()) p.series.push_back(d);
    if (caption) {
        char buf[900];
        std::snprintf(buf, sizeof buf,
                      "(g) Cumulative distribution of the stage-1 rotation error against the ground truth (log scale) "
                      "of the plain weighted Horn fit and of the robust one (truncated least squares, threshold %.3g "
                      "mm = 5 sigma), over %zu and %zu trusted groups; dashed: the %zu groups with marker faults "
                      "(label swaps in %.3g%% of the segment frames, ghost markers at %.3g%% of the visible markers). "
                      "The robust fit refits the %zu groups with a marker beyond the threshold (RANSAC, then TLS); the "
                      "others keep the plain fit. Not trusted, so not shown: %zu ambiguous groups (another rigid fit "
                      "explains as many markers), %zu with fewer than 3 clean markers. Stages 2-4 use the robust "
                      "poses.",
                      r.robustThreshold * 1000, plain.size(), robust.size(), r.faultyCount, take.swapRate * 100,
                      take.ghostRate * 100, r.robustRefitCount, r.ambiguousCount, r.unfittableCount);
        *caption = buf;
    }
    return svg::document({p}, 900, 360, "", standalone);
}

}  // namespace quatvk::demo
