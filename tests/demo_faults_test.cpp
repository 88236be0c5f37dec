// The demo take's marker faults (label swaps, ghost markers) and stage 1's plain and robust fits.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

#include "pipeline.hpp"
#include "poses_robust.hpp"
#include "qmath.hpp"
#include "quatvk/align.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/tolerances.hpp"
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

// The 23 stage-1 problems of the default take (seed 1, 32 performers) whose GPU rotation is farthest from
// the CPU reference in units of compare::alignAllowance: 5-8 markers, a label swap each (the first two
// markers of each 5-marker problem), src x y z, dst x y z, weight. The best proper rotation fits them
// poorly (det S < 0), so Horn's matrix has |lambda3| about twice lambda0.
namespace {
struct DemoPoint {
    float sx, sy, sz, dx, dy, dz, w;
};
const std::vector<std::vector<DemoPoint>> kSwappedProblems = {
    {{-0.0072337254, -0.0444147848, -0.0870759934, 1.44316661, -0.79763037, 1.39058852, 1},
     {-0.0446487032, -0.00561189838, -0.222352758, 1.50467002, -0.924376369, 1.43044615, 1},
     {-0.0198832061, 0.0403690264, -0.0964495391, 1.44551551, -0.931491256, 1.37065995, 1},
     {0.0267928671, 0.0361544229, -0.182149976, 1.39098096, -0.86806041, 1.41809607, 1},
     {0.0438704006, -0.0100193741, -0.0829017982, 1.45405042, -0.951727033, 1.45058858, 1}},
    {{-0.0072337254, -0.0444147848, -0.0870759934, 8.21810532, 4.8949976, 1.2353363, 1},
     {-0.0446487032, -0.00561189838, -0.222352758, 8.16535091, 4.89084625, 1.37126672, 1},
     {-0.0198832061, 0.0403690264, -0.0964495391, 8.16943359, 4.81361008, 1.33451736, 1},
     {0.0267928671, 0.0361544229, -0.182149976, 8.13776302, 4.85130978, 1.25257432, 1},
     {0.0438704006, -0.0100193741, -0.0829017982, 8.10904121, 4.86499786, 1.3575983, 1}},
    {{-0.0072337254, -0.0444147848, -0.0870759934, 6.41112185, 5.56428337, 1.29380119, 1},
     {-0.0446487032, -0.00561189838, -0.222352758, 6.34832382, 5.50804281, 1.4117949, 1},
     {-0.0198832061, 0.0403690264, -0.0964495391, 6.34204817, 5.45652342, 1.34122479, 1},
     {0.0267928671, 0.0361544229, -0.182149976, 6.32173061, 5.53559065, 1.29179668, 1},
     {0.0438704006, -0.0100193741, -0.0829017982, 6.29421139, 5.49979401, 1.3902477, 1}},
    {{-0.0072337254, -0.0444147848, -0.0870759934, 3.22295713, -11.8001709, 1.23440659, 1},
     {-0.0446487032, -0.00561189838, -0.222352758, 3.16244197, -11.830389, 1.36261499, 1},
     {-0.0198832061, 0.0403690264, -0.0964495391, 3.20140672, -11.8978653, 1.32879794, 1},
     {0.0267928671, 0.0361544229, -0.182149976, 3.16235304, -11.8732567, 1.24279773, 1},
     {0.0438704006, -0.0100193741, -0.0829017982, 3.12509036, -11.8760328, 1.34355032, 1}},
    {{-0.0072337254, -0.0444147848, -0.0870759934, 5.75674772, -1.79799795, 1.23317111, 1},
     {-0.0446487032, -0.00561189838, -0.222352758, 5.73022366, -1.81976724, 1.37447953, 1},
     {-0.0198832061, 0.0403690264, -0.0964495391, 5.81368732, -1.81364608, 1.35581374, 1},
     {0.0267928671, 0.0361544229, -0.182149976, 5.8008337, -1.86692274, 1.2753489, 1},
     {0.0438704006, -0.0100193741, -0.0829017982, 5.76381588, -1.8718015, 1.37871206, 1}},
    {{-0.0072337254, -0.0444147848, -0.0870759934, 0.933785677, 10.2923479, 1.2438699, 1},
     {-0.0446487032, -0.00561189838, -0.222352758, 0.921641588, 10.3267536, 1.38370967, 1},
     {-0.0198832061, 0.0403690264, -0.0964495391, 0.857600927, 10.2766266, 1.35414398, 1},
     {0.0267928671, 0.0361544229, -0.182149976, 0.852803528, 10.3278399, 1.27273476, 1},
     {0.0438704006, -0.0100193741, -0.0829017982, 0.863163888, 10.3541775, 1.37780428, 1}},
    {{-0.0072337254, -0.0444147848, -0.0870759934, 0.537532806, 11.5277681, 1.21876442, 1},
     {-0.0446487032, -0.00561189838, -0.222352758, 0.508833408, 11.574872, 1.35060751, 1},
     {-0.0198832061, 0.0403690264, -0.0964495391, 0.441718906, 11.5388508, 1.31484699, 1},
     {0.0267928671, 0.0361544229, -0.182149976, 0.465598494, 11.5826693, 1.22873497, 1},
     {0.0438704006, -0.0100193741, -0.0829017982, 0.464416981, 11.6145277, 1.33548403, 1}},
    {{-0.0072337254, -0.0444147848, -0.0870759934, 23.1362667, 7.09214926, 1.37977409, 1},
     {-0.0446487032, -0.00561189838, -0.222352758, 23.0870819, 7.22064972, 1.43226755, 1},
     {-0.0198832061, 0.0403690264, -0.0964495391, 23.1247845, 7.22697639, 1.35456467, 1},
     {0.0267928671, 0.0361544229, -0.182149976, 23.1963787, 7.16479063, 1.38522184, 1},
     {0.0438704006, -0.0100193741, -0.0829017982, 23.1416607, 7.250597, 1.43425727, 1}},
    {{-0.0072337254, -0.0444147848, -0.0870759934, 24.2446575, 7.39819956, 1.35453165, 1},
     {-0.0446487032, -0.00561189838, -0.222352758, 24.2334976, 7.52091074, 1.43330204, 1},
     {-0.0198832061, 0.0403690264, -0.0964495391, 24.2506504, 7.53294754, 1.34885585, 1},
     {0.0267928671, 0.0361544229, -0.182149976, 24.311512, 7.46046448, 1.3516742, 1},
     {0.0438704006, -0.0100193741, -0.0829017982, 24.288578, 7.54192114, 1.41956675, 1}},
    {{-0.0072337254, -0.0444147848, -0.0870759934, 0.102097705, 14.4853525, 1.24624598, 1},
     {-0.0446487032, -0.00561189838, -0.222352758, 0.0628479123, 14.4920444, 1.38603592, 1},
     {-0.0198832061, 0.0403690264, -0.0964495391, 0.0401628613, 14.4178276, 1.34745789, 1},
     {0.0267928671, 0.0361544229, -0.182149976, 0.0175487678, 14.4674234, 1.26701415, 1},
     {0.0438704006, -0.0100193741, -0.0829017982, 0.00226020557, 14.48423, 1.37626839, 1}},
    {{-0.0072337254, -0.0444147848, -0.0870759934, 6.64273453, -3.17457223, 1.38197029, 1},
     {-0.0446487032, -0.00561189838, -0.222352758, 6.57026529, -3.05836773, 1.42897975, 1},
     {-0.0198832061, 0.0403690264, -0.0964495391, 6.6220355, -3.04281068, 1.36285841, 1},
     {0.0267928671, 0.0361544229, -0.182149976, 6.6901865, -3.09990382, 1.40281999, 1},
     {0.0438704006, -0.0100193741, -0.0829017982, 6.62024975, -3.02366877, 1.44052839, 1}},
    {{-0.0072337254, -0.0444147848, -0.0870759934, 8.64186096, -2.01253319, 1.238994, 1},
     {-0.0446487032, -0.00561189838, -0.222352758, 8.68637657, -1.98129344, 1.3742317, 1},
     {-0.0198832061, 0.0403690264, -0.0964495391, 8.63241386, -1.92524028, 1.34546387, 1},
     {0.0267928671, 0.0361544229, -0.182149976, 8.68013287, -1.92837536, 1.25612366, 1},
     {0.0438704006, -0.0100193741, -0.0829017982, 8.71298218, -1.92576504, 1.36648226, 1}},
    {{0.00465745665, -0.044758331, -0.090203993, 2.51454544, 10.3046503, 1.33562148, 0},
     {-0.0389644019, -0.0225116722, -0.216766641, 2.59289551, 10.3329439, 1.2280972, 1},
     {-0.0428374782, 0.0137822507, -0.0935509577, 2.58888149, 10.2970762, 1.35203302, 0},
     {-0.014888511, 0.0424656607, -0.224716783, 2.56519198, 10.2333288, 1.34924912, 1},
     {0.017800292, 0.0413297676, -0.0844618008, 2.62291408, 10.2727699, 1.2223655, 1},
     {0.0422103889, 0.0155975288, -0.187752143, 2.55875635, 10.2448435, 1.24180317, 1},
     {0.0374468789, -0.0249545854, -0.109035976, 2.51307154, 10.2689152, 1.3118819, 1}},
    {{-0.0072337254, -0.0444147848, -0.0870759934, 1.45519352, 5.34498596, 1.22465956, 1},
     {-0.0446487032, -0.00561189838, -0.222352758, 1.45801103, 5.34308529, 1.37158012, 1},
     {-0.0198832061, 0.0403690264, -0.0964495391, 1.53379142, 5.3498311, 1.33403218, 1},
     {0.0267928671, 0.0361544229, -0.182149976, 1.50844729, 5.28721714, 1.26793921, 1},
     {0.0438704006, -0.0100193741, -0.0829017982, 1.49476099, 5.29376411, 1.37718165, 1}},
    {{-0.0072337254, -0.0444147848, -0.0870759934, 1.67592704, 2.43584466, 1.21036494, 1},
     {-0.0446487032, -0.00561189838, -0.222352758, 1.71820664, 2.37774253, 1.33712423, 1},
     {-0.0198832061, 0.0403690264, -0.0964495391, 1.78352499, 2.42090273, 1.29462528, 1},
     {0.0267928671, 0.0361544229, -0.182149976, 1.75002789, 2.3807013, 1.21028316, 1},
     {0.0438704006, -0.0100193741, -0.0829017982, 1.76467872, 2.34324503, 1.31316745, 1}},
    {{-0.0072337254, -0.0444147848, -0.0870759934, -0.999475956, 7.42277765, 1.42140436, 1},
     {-0.0446487032, -0.00561189838, -0.222352758, -0.865589738, 7.4306078, 1.47493422, 1},
     {-0.0198832061, 0.0403690264, -0.0964495391, -0.876113772, 7.3689003, 1.41615832, 1},
     {0.0267928671, 0.0361544229, -0.182149976, -0.959897518, 7.34757805, 1.45625746, 1},
     {0.0438704006, -0.0100193741, -0.0829017982, -0.861872673, 7.37332296, 1.49805725, 1}},
    {{-0.0072337254, -0.0444147848, -0.0870759934, 7.08340597, -6.90813446, 1.21895134, 1},
     {-0.0446487032, -0.00561189838, -0.222352758, 7.11367512, -6.92584276, 1.35882628, 1},
     {-0.0198832061, 0.0403690264, -0.0964495391, 7.1276722, -6.84573078, 1.33061314, 1},
     {0.0267928671, 0.0361544229, -0.182149976, 7.1657238, -6.88364553, 1.24973249, 1},
     {0.0438704006, -0.0100193741, -0.0829017982, 7.17277288, -6.90823078, 1.3569206, 1}},
    {{-0.0072337254, -0.0444147848, -0.0870759934, 8.58015633, -8.77129459, 1.22931492, 1},
     {-0.0446487032, -0.00561189838, -0.222352758, 8.6190691, -8.83057499, 1.35721433, 1},
     {-0.0198832061, 0.0403690264, -0.0964495391, 8.68300819, -8.78386116, 1.31645942, 1},
     {0.0267928671, 0.0361544229, -0.182149976, 8.65842342, -8.82285213, 1.2332592, 1},
     {0.0438704006, -0.0100193741, -0.0829017982, 8.66861916, -8.86200237, 1.33677316, 1}},
    {{0.0397500619, 0.0385754481, -0.00446460536, 23.3768044, 9.08052444, 1.44598722, 0},
     {0.0309481733, 0.111683019, -0.025341874, 23.4492455, 9.09421825, 1.4306531, 0},
     {-0.00252609444, 0.0525827371, -0.039920155, 23.3929405, 9.12890053, 1.42168033, 1},
     {-0.0291853324, 0.124264829, -0.0273535438, 23.4631577, 9.15506554, 1.44138479, 0},
     {-0.0395916216, 0.0477067679, -0.0057011894, 23.4481907, 9.14677811, 1.49238706, 1},
     {-0.0320758894, 0.112473369, 0.0238984805, 23.3841915, 9.15910912, 1.46170676, 1},
     {-0.00313946861, 0.0444507934, 0.0398766063, 23.3796425, 9.11489677, 1.49783218, 1},
     {0.0272324458, 0.122420833, 0.0292983595, 23.4571571, 9.0896349, 1.48576868, 0}},
    {{-0.0072337254, -0.0444147848, -0.0870759934, 11.4002056, 10.0539942, 1.23929882, 1},
     {-0.0446487032, -0.00561189838, -0.222352758, 11.4570856, 10.0864182, 1.36653697, 1},
     {-0.0198832061, 0.0403690264, -0.0964495391, 11.4497042, 10.1551123, 1.31110168, 1},
     {0.0267928671, 0.0361544229, -0.182149976, 11.4805012, 10.0959339, 1.240731, 1},
     {0.0438704006, -0.0100193741, -0.0829017982, 11.5119839, 10.108674, 1.34497857, 1}},
    {{-0.0072337254, -0.0444147848, -0.0870759934, 3.65300512, 16.9990673, 1.39001203, 1},
     {-0.0446487032, -0.00561189838, -0.222352758, 3.68952799, 16.8801727, 1.46231401, 1},
     {-0.0198832061, 0.0403690264, -0.0964495391, 3.63700104, 16.8632774, 1.3971796, 1},
     {0.0267928671, 0.0361544229, -0.182149976, 3.58956313, 16.9454079, 1.42027748, 1},
     {0.0438704006, -0.0100193741, -0.0829017982, 3.63194394, 16.8595943, 1.47986686, 1}},
    {{-0.0072337254, -0.0444147848, -0.0870759934, 9.69557381, 25.2954903, 1.21431088, 1},
     {-0.0446487032, -0.00561189838, -0.222352758, 9.75702953, 25.3149014, 1.34517288, 1},
     {-0.0198832061, 0.0403690264, -0.0964495391, 9.73205662, 25.3877869, 1.30451691, 1},
     {0.0267928671, 0.0361544229, -0.182149976, 9.7682457, 25.3523064, 1.22055936, 1},
     {0.0438704006, -0.0100193741, -0.0829017982, 9.80451965, 25.3504028, 1.32626033, 1}},
    {{-0.0072337254, -0.0444147848, -0.0870759934, 18.6173038, 23.1843052, 1.24507749, 1},
     {-0.0446487032, -0.00561189838, -0.222352758, 18.6675167, 23.1810265, 1.38292134, 1},
     {-0.0198832061, 0.0403690264, -0.0964495391, 18.6876507, 23.2526379, 1.34204209, 1},
     {0.0267928671, 0.0361544229, -0.182149976, 18.7089615, 23.1992683, 1.26122952, 1},
     {0.0438704006, -0.0100193741, -0.0829017982, 18.7278423, 23.1850052, 1.37062323, 1}},
};
}  // namespace

TEST_CASE("demo stage 1: the align allowance of swapped-label problems holds with the gap relative to the norm",
          "[demo][gpu]") {
    std::vector<Vec3> src, dst;
    std::vector<float> w;
    std::vector<std::uint32_t> off{0};
    for (const auto& p : kSwappedProblems) {
        for (const auto& m : p) src.push_back({m.sx, m.sy, m.sz}), dst.push_back({m.dx, m.dy, m.dz}), w.push_back(m.w);
        off.push_back(std::uint32_t(src.size()));
    }
    const std::size_t G = kSwappedProblems.size();
    AlignOptions ao;
    ao.rmsdPass = false;  // as the demo calls it
    std::vector<AlignResult> got(G), ref(G);
    gpu::alignGroups(quatvk_test::gpu(), src, dst, off, got, w, ao);
    cpu::alignGroups<float>(src, dst, off, ref, w, ao);
    // The allowance with the gap relative to lambda0 alone (before 0.13.0): too tight here.
    auto relativeToLambda0 = [](const double* ev) { return std::max(1.0, 0.25 * ev[0] / (ev[0] - ev[1])); };
    std::size_t beyondLambda0 = 0;
    double worst = 0;
    for (std::size_t g = 0; g < G; ++g) {
        INFO("problem " << g);
        REQUIRE(ref[g].flags == 0);
        REQUIRE(got[g].flags == 0);
        const double* ev = ref[g].eigenvalues;
        CHECK(-ev[3] > 1.5 * ev[0]);  // the norm is |lambda3|
        const double allowance = compare::alignAllowance(ev);
        CHECK(allowance == Approx(std::max(1.0, 0.25 * -ev[3] / (ev[0] - ev[1]))).epsilon(1e-12));
        CHECK(allowance > relativeToLambda0(ev));
        const double e = qangle(got[g].q, ref[g].q);
        CHECK(e <= kAlignRotationTol * allowance);
        worst = std::max(worst, e / (kAlignRotationTol * allowance));
        beyondLambda0 += e > kAlignRotationTol * relativeToLambda0(ev);
    }
    WARN(beyondLambda0 << " of " << G << " beyond the allowance relative to lambda0; worst " << worst
                       << " of the allowance relative to the norm");
    // a well-conditioned problem: the norm is lambda0 and both agree
    const double clean[4] = {1.0, 0.5, -0.6, -0.9};
    CHECK(compare::alignAllowance(clean) == relativeToLambda0(clean));
}

TEST_CASE("demo pipeline: with marker faults the robust fit stays within the noise bound, the plain one does not",
          "[demo][gpu]") {
    // 2 performers of 21 segments, 2 s; 10% of the segment frames swapped, 2.5% of the markers ghosts:
    // among them 5-marker groups whose swapped pair fits as well as their 3 clean markers (ambiguous)
    Take t = faultyTake(0.1, 2, 21, 2);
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
    // the plain row's truth columns hold the groups without faults (within their bound); its note the others
    CHECK(r.rows[0].truthOver == 0);
    CHECK(r.rows[0].truthMax <= r.rows[0].truthBoundMax);
    CHECK(r.rows[0].note.find("groups with marker faults (not in the truth columns)") != std::string::npos);
    double plainFaultyMax = 0;
    for (std::size_t g = 0; g < t.groups(); ++g)
        if (r.faultyGroup[g] && !std::isnan(r.plainErr[g])) plainFaultyMax = std::max(plainFaultyMax, r.plainErr[g]);
    CHECK(plainFaultyMax > 10 * r.rows[1].truthMax);  // the plain fit's worst error is a fault's
    // only the groups that need it are refitted: those with a marker beyond the threshold under the plain fit
    CHECK(r.robustRefitCount > 0);
    CHECK(r.robustRefitCount < t.groups() / 4);
    CHECK(r.ambiguousCount > 0);
    for (std::size_t g = 0; g < t.groups(); ++g) {
        if (r.robustAmbiguous[g]) CHECK(r.flagged[g]);
        if (!r.robustRefit[g] && !r.flagged[g]) CHECK(qangle(r.poseQ[g], toQd(r.plainQ[g])) == 0);
    }
    std::vector<double> plain, robust;
    std::size_t plainOver = 0, fittable = 0;
    for (std::size_t g = 0; g < t.groups(); ++g) {
        // unfittable groups (too few clean markers) are flagged, not counted as fitted; any group with 3 clean
        // visible markers is fittable (a group the data leave ambiguous is flagged by the stage, not from the truth)
        if (r.unfittable[g]) CHECK(r.flagged[g]);
        std::size_t clean = 0;
        for (std::uint32_t i = t.offsets[g]; i < t.offsets[g + 1]; ++i) clean += t.weight[i] > 0 && !t.fault[i];
        CHECK(bool(r.unfittable[g]) == (r.faultyGroup[g] && clean < 3 && t.visible(g) >= 3));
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
        std::find_if(files.begin(), files.end(), [](const ReportFile& f) { return f.name == "g_fit_errors.svg"; });
    REQUIRE(it != files.end());
    for (const char* s : {"plain, all trusted groups", "robust, all trusted groups", "plain, groups with faults",
                          "robust, groups with faults"})
        CHECK(it->contents.find(s) != std::string::npos);
    const std::string& html = files.back().contents;
    CHECK(html.find("(also <code>g_fit_errors.svg</code>)") != std::string::npos);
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
