// The demo take's marker faults (label swaps, ghost markers) and stage 1's plain and robust fits.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

#include "pipeline.hpp"
#include "qmath.hpp"
#include "report.hpp"
#include "support.hpp"
#include "take.hpp"

using namespace quatvk;
using namespace quatvk::demo;

namespace {

Take faultyTake(double faultRate, std::size_t performers = 1, std::size_t segments = 3, double seconds = 1) {
    TakeOptions o;
    o.performers = performers;
    o.segments = segments;
    o.seconds = seconds;
    o.seed = 11;
    o.faultRate = faultRate;
    return generateTake(o);
}

/// |count - n p| within 5 binomial standard deviations.
bool nearRate(double count, double n, double p) { return std::fabs(count - n * p) <= 5 * std::sqrt(n * p * (1 - p)); }

double median(std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
    return v[v.size() / 2];
}

}  // namespace

TEST_CASE("demo take: marker faults at the stated rates, deterministic, the truth and the rest unchanged", "[demo]") {
    Take clean = faultyTake(0, 2, 21, 2), t = faultyTake(0.02, 2, 21, 2);
    CHECK(clean.fault.empty());
    CHECK(clean.swapCount + clean.ghostCount == 0);
    REQUIRE(t.fault.size() == t.dst.size());
    CHECK(t.swapRate == 0.02);
    CHECK(t.ghostRate == 0.005);
    // the same occlusion and truth; the faulty take differs from the clean one exactly at its faults
    REQUIRE(t.dst.size() == clean.dst.size());
    CHECK(std::equal(t.weight.begin(), t.weight.end(), clean.weight.begin()));
    for (std::size_t g = 0; g < t.groups(); g += 97) CHECK(qangle(t.trueQ[g], clean.trueQ[g]) == 0);
    std::size_t eligible = 0, visible = 0, swapped = 0, ghosts = 0, changedClean = 0, nearGhost = 0, badSwap = 0;
    for (std::size_t g = 0; g < t.groups(); ++g) {
        std::size_t v = t.visible(g), sw = 0;
        eligible += v >= 2, visible += v;
        for (std::uint32_t i = t.offsets[g]; i < t.offsets[g + 1]; ++i) {
            Vec3d d = vsub(toVd(t.dst[i]), toVd(clean.dst[i]));
            if (t.fault[i] == 0) {
                changedClean += vnorm(d) != 0;
            } else if (t.fault[i] == kFaultGhost) {
                ++ghosts;
                nearGhost += vnorm(d) < 0.29;  // far off: 0.3..1 m from where the marker was
            } else {
                ++sw;
                bool partner = false;  // a swapped marker sits where another marker of the group was seen
                for (std::uint32_t k = t.offsets[g]; k < t.offsets[g + 1]; ++k)
                    partner = partner || (k != i && vnorm(vsub(toVd(t.dst[i]), toVd(clean.dst[k]))) == 0);
                badSwap += !partner;
            }
            CHECK((t.fault[i] == 0 || t.weight[i] > 0));  // faults only on visible markers
        }
        CHECK((sw == 0 || sw == 2 || sw == 1));  // one swap per group (a ghost may land on a swapped marker)
        swapped += sw > 0;
    }
    INFO("eligible " << eligible << ", swapped " << swapped << ", visible " << visible << ", ghosts " << ghosts);
    CHECK(changedClean == 0);
    CHECK(nearGhost == 0);
    CHECK(badSwap == 0);
    CHECK(t.swapCount == swapped);
    CHECK(t.ghostCount == ghosts);
    CHECK(nearRate(double(swapped), double(eligible), 0.02));
    CHECK(nearRate(double(ghosts), double(visible), 0.005));
    CHECK(swapped > 0);
    CHECK(ghosts > 0);
    // deterministic for the seed
    Take t2 = faultyTake(0.02, 2, 21, 2);
    CHECK(std::equal(t.fault.begin(), t.fault.end(), t2.fault.begin()));
    CHECK(std::equal(t.dst.begin(), t.dst.end(), t2.dst.begin(),
                     [](const Vec3& a, const Vec3& b) { return a.x == b.x && a.y == b.y && a.z == b.z; }));
}

TEST_CASE("demo pipeline: with marker faults the robust fit stays within the noise bound, the plain one does not",
          "[demo][gpu]") {
    Take t = faultyTake(0.1);  // 10% of the segment frames swapped, 2.5% of the markers ghosts
    REQUIRE(t.swapCount > 10);
    REQUIRE(t.ghostCount > 10);
    PipelineResult r = runPipeline(quatvk_test::gpu(), t);
    for (const auto& row : r.rows) {
        INFO(row.name << ": " << row.note);
        CHECK(row.ok);
        CHECK(row.worstCpuRatio <= 1.0);
    }
    CHECK(r.ok);
    REQUIRE(r.rows[1].name == "1 poses robust");
    CHECK(r.rows[1].truthOver == 0);
    CHECK(r.rows[0].truthMax > 10 * r.rows[1].truthMax);  // the plain fit's worst error is a fault's
    std::vector<double> plain, robust;
    std::size_t plainOver = 0, fittable = 0;
    for (std::size_t g = 0; g < t.groups(); ++g) {
        // unfittable groups (too few clean markers) are flagged, not counted as fitted
        if (r.unfittable[g]) CHECK(r.flagged[g]);
        if (!r.faultyGroup[g] || r.flagged[g] || std::isnan(r.plainErr[g])) continue;
        ++fittable;
        // the bound of the clean visible markers, recomputed here
        std::vector<float> w(t.offsets[g + 1] - t.offsets[g]);
        for (std::size_t i = 0; i < w.size(); ++i) w[i] = t.fault[t.offsets[g] + i] ? 0.0f : t.weight[t.offsets[g] + i];
        PoseBound b = poseBound(t.src.data() + t.offsets[g], w.data(), w.size(), t.noise);
        double e = qangle(r.poseQ[g], t.trueQ[g]);
        CHECK(e <= b.rotation);
        plain.push_back(r.plainErr[g]);
        robust.push_back(e);
        plainOver += r.plainErr[g] > b.rotation;
    }
    INFO("faulty groups fitted: " << fittable << ", plain beyond the bound: " << plainOver);
    REQUIRE(fittable > 10);
    CHECK(plainOver > fittable / 2);
    CHECK(median(plain) > 10 * median(robust));
    CHECK(r.unfittableCount > 0);
    // later stages use the robust poses: the trusted ones pass through stage 2's fill unchanged
    for (std::size_t g = 0; g < t.groups(); ++g)
        if (!r.flagged[g]) CHECK(qangle(r.filled[g], toQd(r.poseQ[g])) == 0);
    // the report holds the plot of both error distributions
    RunInfo info;
    info.device = "test", info.deviceType = "cpu";
    auto files = buildReport(t, r, info);
    auto it =
        std::find_if(files.begin(), files.end(), [](const ReportFile& f) { return f.name == "f_fit_errors.svg"; });
    REQUIRE(it != files.end());
    for (const char* s : {"plain, all trusted groups", "robust, all trusted groups", "plain, groups with faults",
                          "robust, groups with faults"})
        CHECK(it->contents.find(s) != std::string::npos);
    const std::string& html = files.back().contents;
    CHECK(html.find("(also <code>f_fit_errors.svg</code>)") != std::string::npos);
}

TEST_CASE("demo pipeline: without faults the robust fit agrees with the plain one", "[demo][gpu]") {
    Take t = faultyTake(0);
    PipelineResult r = runPipeline(quatvk_test::gpu(), t);
    CHECK(r.ok);
    CHECK(r.faultyCount == 0);
    CHECK(r.unfittableCount == 0);
    CHECK(r.robustFlaggedCount == 0);
    std::size_t differ = 0, trusted = 0;
    for (std::size_t g = 0; g < t.groups(); ++g) {
        CHECK(r.flagged[g] == (t.visible(g) < 3));
        if (r.flagged[g]) continue;
        ++trusted;
        differ += qangle(r.poseQ[g], toQd(r.plainQ[g])) > 1e-5;
    }
    CHECK(differ <= trusted / 100);  // TLS at 5 sigma drops a clean marker now and then
    CHECK(r.rows[1].truthMedian == Approx(r.rows[0].truthMedian).epsilon(0.05));
}
