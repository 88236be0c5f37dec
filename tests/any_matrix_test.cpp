// fromAnyMatrix (quatvk/any_matrix.hpp): scipy's rotation of any finite matrix on the CPU reference and
// the GPU, and the CLI's --any-matrix (convert --from matrix keeps refusing a non-rotation without it).
#include <catch2/catch.hpp>

#include <cfloat>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "quatvk/any_matrix.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/tolerances.hpp"
#include "support.hpp"

using namespace quatvk;

namespace {

Quatd anyD(const Mat3d& m) {
    Quatd q;
    cpu::fromAnyMatrix<double>(std::span(&m, 1), std::span(&q, 1));
    return q;
}

/// Every shape of matrix: uniform entries, small integers (exact ties of the diagonal and the
/// trace), rotations, scaled rotations and reflections, entries near FLT_MAX and tiny ones.
std::vector<Mat3> mixedMatrices(std::size_t n, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-1, 1);
    std::uniform_int_distribution<int> small(-2, 2), kind(0, 6);
    const auto rots = quatvk_test::randomQuats(n, seed + 1);
    std::vector<Mat3> rm(n);
    cpu::toMatrix<float>(rots, rm);
    std::vector<Mat3> m(n);
    for (std::size_t i = 0; i < n; ++i) {
        const int k = kind(rng);
        for (int c = 0; c < 9; ++c) {
            switch (k) {
                case 0: m[i].m[c] = u(rng); break;
                case 1: m[i].m[c] = float(small(rng)); break;
                case 2: m[i].m[c] = rm[i].m[c]; break;
                case 3: m[i].m[c] = 1e30f * rm[i].m[c]; break;
                case 4: m[i].m[c] = (c >= 6 ? -1.0f : 1.0f) * rm[i].m[c]; break;  // a reflection
                case 5: m[i].m[c] = 3e38f * u(rng); break;
                default: m[i].m[c] = 1e-30f * u(rng); break;
            }
        }
    }
    return m;
}

}  // namespace

TEST_CASE("cpu::fromAnyMatrix: scipy's choice and formula on ties, reflections, zero and huge matrices", "[cpu]") {
    // The zero matrix: every candidate ties at 0, scipy's argmax takes m00: (1, 0, 0, 0).
    const Quatd z = anyD(Mat3d{});
    CHECK(z.x == 1.0);
    CHECK(z.y == 0.0);
    CHECK(z.z == 0.0);
    CHECK(z.w == 0.0);
    // diag(1, 1, -1): m00 ties with m11 and the trace; scipy takes m00: q = (2, 0, 0, 0), the half
    // turn about x (fromMatrix prefers the trace there: the identity).
    const Quatd r = anyD(Mat3d{{1, 0, 0, 0, 1, 0, 0, 0, -1}});
    CHECK(r.x == 1.0);
    CHECK(r.w == 0.0);
    Mat3d md{{1, 0, 0, 0, 1, 0, 0, 0, -1}};
    Quatd plain;
    cpu::fromMatrix<double>(std::span(&md, 1), std::span(&plain, 1));
    CHECK(plain.w == 1.0);
    // diag(-1, 2, 2): m11 ties with m22 and wins (the first largest); trace 3 is larger still.
    const Quatd t = anyD(Mat3d{{-1, 0, 0, 0, 2, 0, 0, 0, 2}});
    CHECK(t.w == 1.0);
    // diag(0, 1, 1) with trace 2: the trace wins; diag(0, 1, -1): m11 = trace = 0 ... m00 = 0 ties m11? no:
    // m11 = 1 > m00, and 1 >= trace 0, so y.
    const Quatd y = anyD(Mat3d{{0, 0, 0, 0, 1, 0, 0, 0, -1}});
    CHECK(y.y == 1.0);
    // Rotations: the rotation itself, as fromMatrix.
    const auto qs = quatvk_test::randomQuatsd(200, 91);
    std::vector<Mat3d> ms(qs.size());
    cpu::toMatrix<double>(qs, ms);
    double worst = 0;
    for (std::size_t i = 0; i < ms.size(); ++i) worst = std::max(worst, compare::rotationAngle(anyD(ms[i]), qs[i]));
    CHECK(worst <= 1e-14);
    // A scaled rotation near DBL_MAX: finite (scaled by a power of two first), and the direction of
    // scipy's formula, where the 1 is negligible already at a scale of 1e8 (not R's rotation: scipy's
    // quaternion of s R is not).
    Mat3d big = ms[0], mid = ms[0];
    for (double& e : big.m) e *= 1e307;
    for (double& e : mid.m) e *= 1e8;
    const Quatd b = anyD(big);
    CHECK(std::isfinite(b.x + b.y + b.z + b.w));
    CHECK(compare::rotationAngle(b, anyD(mid)) <= 1e-7);
    // Canonical sign and unit norm; a NaN entry gives NaN.
    const Quatd g = anyD(Mat3d{{0.3, -2, 5, 7, 0.1, -1, 4, 2, -3}});
    CHECK(g.w >= 0);
    CHECK(std::fabs(g.x * g.x + g.y * g.y + g.z * g.z + g.w * g.w - 1) <= 1e-15);
    Mat3d bad{};
    bad.m[4] = std::nan("");
    CHECK(std::isnan(anyD(bad).w));
}

TEST_CASE("gpu::fromAnyMatrix agrees with the double reference on any matrix", "[gpu]") {
    Context& ctx = quatvk_test::gpu();
    for (std::size_t n : {std::size_t(1), std::size_t(7), std::size_t(10001)}) {
        const auto m = mixedMatrices(n, unsigned(n));
        std::vector<Quat> g(n);
        gpu::fromAnyMatrix(ctx, m, g);
        CHECK(ctx.lastPath() == CallPath::device);
        std::vector<Mat3d> md(n);
        for (std::size_t i = 0; i < n; ++i)
            for (int c = 0; c < 9; ++c) md[i].m[c] = m[i].m[c];
        std::vector<Quatd> ref(n);
        cpu::fromAnyMatrix<double>(md, ref);
        double worst = 0;
        for (std::size_t i = 0; i < n; ++i) worst = std::max(worst, compare::quat(g[i], ref[i], true));
        INFO("n = " << n);
        CHECK(worst <= kQuatTol);
    }
    // The zero matrix on the device: scipy's (1, 0, 0, 0), where fromMatrix gives the identity.
    Mat3 zero{};
    Quat q, p;
    gpu::fromAnyMatrix(ctx, std::span(&zero, 1), std::span(&q, 1));
    gpu::fromMatrix(ctx, std::span(&zero, 1), std::span(&p, 1));
    CHECK(q.x == 1.0f);
    CHECK(q.w == 0.0f);
    CHECK(p.w == 1.0f);
    // Non-finite entries: all NaN, as every conversion.
    Mat3 inf{};
    inf.m[2] = INFINITY;
    gpu::fromAnyMatrix(ctx, std::span(&inf, 1), std::span(&q, 1));
    CHECK(std::isnan(q.x));
    CHECK(std::isnan(q.w));
}

TEST_CASE("gpu::fromAnyMatrix: the automatic policy's host path gives the reference's float result", "[gpu]") {
    ContextOptions o;
    o.policy = DevicePolicy::automatic;
    Context ctx = quatvk_test::makeContext(o);
    const auto m = mixedMatrices(33, 5);
    std::vector<Quat> h(m.size()), c(m.size());
    gpu::fromAnyMatrix(ctx, m, h);
    CHECK(ctx.lastPath() == CallPath::host);
    cpu::fromAnyMatrix<float>(m, c);
    for (std::size_t i = 0; i < m.size(); ++i) {
        CHECK(h[i].x == c[i].x);
        CHECK(h[i].w == c[i].w);
    }
}

TEST_CASE("gpu::fromMatrix's results are not affected by fromAnyMatrix's pipeline", "[gpu]") {
    // fromAnyMatrix's pipeline is another specialization of the same kernel; a call of it between
    // two fromMatrix calls leaves fromMatrix's results bitwise as they were.
    Context& ctx = quatvk_test::gpu();
    const auto q = quatvk_test::randomQuats(4099, 17);
    std::vector<Mat3> m(q.size());
    gpu::toMatrix(ctx, q, m);
    std::vector<Quat> a(q.size()), b(q.size()), any(q.size());
    gpu::fromMatrix(ctx, m, a);
    gpu::fromAnyMatrix(ctx, m, any);
    gpu::fromMatrix(ctx, m, b);
    CHECK(std::memcmp(a.data(), b.data(), a.size() * sizeof(Quat)) == 0);
}

TEST_CASE("cli: convert --from matrix refuses a non-rotation, --any-matrix gives scipy's rotation", "[cli][gpu]") {
    const std::string dir = quatvk_test::tempDir("any_matrix");
    quatvk_test::writeFile(dir, "zero.csv", "1,0,0,0,1,0,0,0,1\n0,0,0,0,0,0,0,0,0\n");
    quatvk_test::checkRejected("convert --from matrix --to quat -i zero.csv -o out.csv", "zero.csv:2", dir);
    quatvk_test::checkRejected("convert --from matrix --to quat -i zero.csv -o out.csv", "singular", dir);
    for (const char* device : {"", " --device cpu", " --check"}) {
        const std::string args = std::string("convert --from matrix --to quat --any-matrix -i zero.csv") + device;
        auto r = quatvk_test::runCli(args, "", dir);
        INFO("device:" << device << " stderr: " << r.err);
        REQUIRE(r.rc == 0);
        const auto v = quatvk_test::numbers(r.out);
        REQUIRE(v.size() == 8);
        CHECK(v[3] == 1.0);  // the identity, then (1, 0, 0, 0)
        CHECK(v[4] == 1.0);
        CHECK(v[7] == 0.0);
    }
    // Non-finite entries stay errors naming the cell; the flag is for --from matrix only.
    quatvk_test::writeFile(dir, "nan.csv", "1,0,0,0,1,0,0,0,nan\n");
    quatvk_test::checkRejected("convert --from matrix --to quat --any-matrix -i nan.csv -o out.csv", "nan.csv:1:9",
                               dir);
    quatvk_test::checkRejected("convert --from quat --to matrix --any-matrix -i zero.csv -o out.csv",
                               "--any-matrix is only used with --from matrix", dir);
}
