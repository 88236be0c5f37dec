// The demo's take generator and pipeline (host/demo): a tiny take checked against its truth.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

#include "pipeline.hpp"
#include "qmath.hpp"
#include "quatvk/errors.hpp"
#include "support.hpp"
#include "take.hpp"

using namespace quatvk;
using namespace quatvk::demo;

namespace {

Take tinyTake(double noise, double dropoutRate = 3.0) {
    TakeOptions o;
    o.performers = 1;
    o.segments = 3;
    o.seconds = 1;
    o.noise = noise;
    o.seed = 7;
    o.dropoutRate = dropoutRate;  // many spells with 0..2 visible markers, so some frames are flagged
    return generateTake(o);
}

}  // namespace

TEST_CASE("demo take: layout, markers fixed on their segments, truth consistent", "[demo]") {
    Take t = tinyTake(0.0);
    REQUIRE(t.segments() == 3);
    REQUIRE(t.frames == 121);
    REQUIRE(t.groups() == 363);
    REQUIRE(t.offsets.size() == t.groups() + 1);
    for (std::size_t s = 0; s < 3; ++s) {
        auto m = t.markerOffsets[s + 1] - t.markerOffsets[s];
        CHECK(m >= 4);
        CHECK(m <= 8);
    }
    // without noise every marker is exactly where the true pose puts it (float rounding only)
    double worst = 0;
    for (std::size_t g = 0; g < t.groups(); ++g)
        for (std::uint32_t i = t.offsets[g]; i < t.offsets[g + 1]; ++i) {
            Vec3d want = vadd(t.trueT[g], qrot(t.trueQ[g], toVd(t.src[i])));
            worst = std::max(worst, vnorm(vsub(want, toVd(t.dst[i]))));
        }
    CHECK(worst < 1e-5);
    // the truth function agrees with the per-frame truth
    std::vector<Quatd> q(3);
    t.truthAt(0, 0.5, q.data());
    for (std::size_t s = 0; s < 3; ++s) CHECK(qangle(q[s], t.trueQ[t.group(0, 60, s)]) < 1e-12);
    // the joint between a child and its parent: position = parent + R_parent offset
    for (std::size_t f = 0; f < t.frames; f += 17) {
        Vec3d want = vadd(t.trueT[t.group(0, f, 0)], qrot(t.trueQ[t.group(0, f, 0)], t.skeleton.offset[1]));
        CHECK(vnorm(vsub(want, t.trueT[t.group(0, f, 1)])) < 1e-12);
    }
    // deterministic for a seed, different for another
    Take t2 = tinyTake(0.0);
    CHECK(std::equal(t.weight.begin(), t.weight.end(), t2.weight.begin()));
    TakeOptions o;
    o.performers = 1, o.segments = 3, o.seconds = 1, o.seed = 8;
    Take t3 = generateTake(o);
    CHECK(qangle(t3.trueQ[5], t.trueQ[5]) > 1e-3);
}

TEST_CASE("demo pipeline: tiny take (1 performer, 3 segments, 1 s) matches the truth within the noise bound",
          "[demo][gpu]") {
    const double noise = 0.001;
    Take t = tinyTake(noise);
    PipelineResult r = runPipeline(quatvk_test::gpu(), t);
    INFO(r.rows[0].note);
    CHECK(r.ok);
    // flagged frames are exactly those with fewer than 3 visible markers, and there are some
    std::size_t few = 0, mismatched = 0;
    for (std::size_t g = 0; g < t.groups(); ++g) {
        bool f = t.visible(g) < 3;
        few += f;
        mismatched += (r.flagged[g] != 0) != f;
    }
    CHECK(few > 3);
    CHECK(few < t.groups() / 2);
    CHECK(mismatched == 0);
    CHECK(r.flaggedCount == few);
    CHECK(r.flaggedMatchesVisibility);
    // every trusted pose within its bound, recomputed here; and the bound is not loose beyond reason:
    // the median error is about one sigma of the rotation (bound / 7), not a tiny fraction of it
    std::vector<double> ratio;
    for (std::size_t g = 0; g < t.groups(); ++g) {
        if (r.flagged[g]) continue;
        PoseBound b = poseBound(t.src.data() + t.offsets[g], t.weight.data() + t.offsets[g],
                                t.offsets[g + 1] - t.offsets[g], noise);
        double e = qangle(r.poseQ[g], t.trueQ[g]);
        CHECK(e <= b.rotation);
        ratio.push_back(e / (b.rotation / 7));
        CHECK(vnorm(vsub(toVd(r.poseT[g]), t.trueT[g])) <= b.translation);
    }
    std::nth_element(ratio.begin(), ratio.begin() + std::ptrdiff_t(ratio.size() / 2), ratio.end());
    CHECK(ratio[ratio.size() / 2] > 0.2);
    CHECK(ratio[ratio.size() / 2] < 2.0);
    // the flagged frames were filled from the SLERP track, within their (interpolation) bound
    for (std::size_t g = 0; g < t.groups(); ++g)
        if (r.flagged[g]) CHECK(qangle(r.filled[g], t.trueQ[g]) <= r.poseBound[g]);
    // every row within its tolerances
    for (const auto& row : r.rows) {
        INFO(row.name << ": " << row.note);
        CHECK(row.ok);
        CHECK(row.worstCpuRatio <= 1.0);
        if (row.hasTruth) CHECK(row.truthOver == 0);
    }
    REQUIRE(r.rows.size() == 9);  // and stage 5's two rows, the summary last
    CHECK(r.rows[0].items == 363);
    CHECK(r.rows[1].items == r.gridQueries * 3 + few);  // 240 Hz grid per track + one fill per flagged frame
    CHECK(r.rows[3].items == 121 * 2);                  // 2 joints per frame
    CHECK(r.rows[5].items == 3 + 121);                  // 3 session means + 121 crowd means
}

TEST_CASE("demo pipeline: without noise the recovery is exact to float precision", "[demo][gpu]") {
    Take t = tinyTake(0.0, 0.0);
    PipelineResult r = runPipeline(quatvk_test::gpu(), t);
    CHECK(r.ok);
    double worst = 0;
    for (std::size_t g = 0; g < t.groups(); ++g)
        if (!r.flagged[g]) worst = std::max(worst, qangle(r.poseQ[g], t.trueQ[g]));
    CHECK(worst < 2e-5);
    CHECK(r.rows[0].truthMax < 2e-5);
}

TEST_CASE("demo pipeline: a truth error beyond the noise bound fails the stage", "[demo][gpu]") {
    // Markers seen with 1 mm noise but the take claims 0.01 mm: the bound is 100x too tight.
    Take t = tinyTake(0.001, 0.0);
    t.noise = 1e-5;
    PipelineResult r = runPipeline(quatvk_test::gpu(), t);
    CHECK_FALSE(r.ok);
    CHECK_FALSE(r.rows[0].ok);
    CHECK(r.rows[0].truthOver > 0);
}

TEST_CASE("demo: poseBound from the markers' geometry", "[demo]") {
    // 4 markers on a ring of radius 0.1 in the xy plane: inertia eigenvalues 4 * 0.01 / 2 (x, y) and 0.04 (z)
    std::vector<Vec3> p = {{0.1f, 0, 0}, {0, 0.1f, 0}, {-0.1f, 0, 0}, {0, -0.1f, 0}};
    std::vector<float> w = {1, 1, 1, 1};
    PoseBound b = poseBound(p.data(), w.data(), 4, 0.001);
    CHECK(b.rotation == Approx(7 * 0.001 / std::sqrt(0.02)).epsilon(1e-4));
    CHECK(b.translation == Approx(7 * 0.001 / 2).epsilon(1e-4));  // centroid at the origin
    w = {1, 1, 0, 0};
    CHECK(std::isinf(poseBound(p.data(), w.data(), 4, 0.001).rotation));
}

TEST_CASE("demo: builtin skeleton is a tree in breadth-first order", "[demo]") {
    Skeleton sk = builtinSkeleton();
    REQUIRE(sk.size() == kBuiltinSegments);
    CHECK(sk.parent[0] == -1);
    for (std::size_t s = 1; s < sk.size(); ++s) {
        CHECK(sk.parent[s] >= 0);
        CHECK(sk.parent[s] < int(s));
    }
    CHECK(sk.find("left_shank") > 0);
    CHECK(sk.find("nope") == -1);
    CHECK_THROWS_AS(builtinSkeleton(0), InvalidArgument);
    CHECK_THROWS_AS(builtinSkeleton(22), InvalidArgument);
}
