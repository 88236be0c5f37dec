// The 4x4 symmetric Jacobi eigen solver shared by Horn and the mean (host/src/solve/jacobi.*).
#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "solve/jacobi.hpp"

using quatvk::solve::eigenSym4;
using quatvk::solve::SymEigen4;

namespace {

/// max |A v - lambda v| / max(1, |A|), max |V V^T - I|, and whether values are descending.
struct Check {
    double residual = 0, orthogonality = 0;
    bool sorted = true;
};

Check check(const double a[16], const SymEigen4& e) {
    Check c;
    double norm = 0;
    for (int i = 0; i < 16; ++i) norm = std::max(norm, std::fabs(a[i]));
    for (int k = 0; k < 4; ++k) {
        for (int i = 0; i < 4; ++i) {
            double av = 0;
            for (int j = 0; j < 4; ++j) av += a[4 * i + j] * e.vectors[k][j];
            c.residual = std::max(c.residual, std::fabs(av - e.values[k] * e.vectors[k][i]) / std::max(1.0, norm));
        }
        for (int l = 0; l < 4; ++l) {
            double d = 0;
            for (int i = 0; i < 4; ++i) d += e.vectors[k][i] * e.vectors[l][i];
            c.orthogonality = std::max(c.orthogonality, std::fabs(d - (k == l ? 1.0 : 0.0)));
        }
        if (k && e.values[k] > e.values[k - 1]) c.sorted = false;
    }
    return c;
}

void randomSymmetric(std::mt19937_64& rng, double a[16], double scale) {
    std::normal_distribution<double> g(0, scale);
    for (int i = 0; i < 4; ++i)
        for (int j = i; j < 4; ++j) a[4 * i + j] = a[4 * j + i] = g(rng);
}

}  // namespace

TEST_CASE("jacobi: random symmetric matrices: A v = lambda v, orthonormal, sorted, as Eigen", "[cpu][jacobi]") {
    std::mt19937_64 rng(11);
    double worstRes = 0, worstOrth = 0, worstEig = 0;
    int maxSweeps = 0;
    for (int t = 0; t < 2000; ++t) {
        double a[16];
        randomSymmetric(rng, a, t % 3 == 0 ? 1e-6 : t % 3 == 1 ? 1.0 : 1e6);
        SymEigen4 e = eigenSym4(a);
        Check c = check(a, e);
        double norm = 0;
        for (double v : a) norm = std::max(norm, std::fabs(v));
        worstRes = std::max(worstRes, c.residual / std::max(norm, 1e-300) * std::max(1.0, norm));
        worstOrth = std::max(worstOrth, c.orthogonality);
        maxSweeps = std::max(maxSweeps, e.sweeps);
        REQUIRE(c.sorted);
        Eigen::Matrix4d m;
        for (int i = 0; i < 16; ++i) m(i / 4, i % 4) = a[i];
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(m);
        for (int k = 0; k < 4; ++k)
            worstEig = std::max(worstEig, std::fabs(e.values[k] - es.eigenvalues()(3 - k)) / norm);
    }
    INFO("residual " << worstRes << " orthogonality " << worstOrth << " eigenvalues vs Eigen " << worstEig << " sweeps "
                     << maxSweeps);
    CHECK(worstRes < 1e-14);
    CHECK(worstOrth < 1e-14);
    CHECK(worstEig < 1e-14);
    CHECK(maxSweeps <= 10);
}

TEST_CASE("jacobi: diagonal, repeated and zero eigenvalues", "[cpu][jacobi]") {
    SECTION("diagonal: no sweep, sorted descending, vectors are the unit axes") {
        const double a[16] = {1, 0, 0, 0, 0, 4, 0, 0, 0, 0, -2, 0, 0, 0, 0, 3};
        SymEigen4 e = eigenSym4(a);
        CHECK(e.sweeps == 0);
        CHECK(e.values[0] == 4);
        CHECK(e.values[1] == 3);
        CHECK(e.values[2] == 1);
        CHECK(e.values[3] == -2);
        CHECK(e.vectors[0][1] == 1);
        CHECK(e.vectors[1][3] == 1);
    }
    SECTION("zero matrix") {
        const double a[16] = {};
        SymEigen4 e = eigenSym4(a);
        for (double v : e.values) CHECK(v == 0);
        CHECK(check(a, e).orthogonality == 0);
    }
    SECTION("repeated eigenvalues from a rotated diag(2, 2, 2, -1)") {
        std::mt19937_64 rng(5);
        for (int t = 0; t < 200; ++t) {
            // Q D Q^T with Q orthogonal (from Eigen's QR of a random matrix).
            Eigen::Matrix4d r = Eigen::Matrix4d::Random();
            Eigen::HouseholderQR<Eigen::Matrix4d> qr(r);
            Eigen::Matrix4d Q = qr.householderQ();
            Eigen::Vector4d d(2, 2, 2, -1);
            Eigen::Matrix4d m = Q * d.asDiagonal() * Q.transpose();
            double a[16];
            for (int i = 0; i < 16; ++i) a[i] = m(i / 4, i % 4);
            SymEigen4 e = eigenSym4(a);
            Check c = check(a, e);
            CHECK(c.residual < 1e-14);
            CHECK(c.orthogonality < 1e-14);
            CHECK(e.values[0] == Approx(2).margin(1e-14));
            CHECK(e.values[2] == Approx(2).margin(1e-14));
            CHECK(e.values[3] == Approx(-1).margin(1e-14));
        }
    }
}

TEST_CASE("jacobi: deterministic, reads the upper triangle, NaN does not hang", "[cpu][jacobi]") {
    std::mt19937_64 rng(3);
    double a[16];
    randomSymmetric(rng, a, 1);
    auto same = [](const SymEigen4& x, const SymEigen4& y) {
        return std::memcmp(x.values, y.values, sizeof x.values) == 0 &&
               std::memcmp(x.vectors, y.vectors, sizeof x.vectors) == 0 && x.sweeps == y.sweeps;
    };
    SymEigen4 e1 = eigenSym4(a), e2 = eigenSym4(a);
    CHECK(same(e1, e2));
    double b[16];
    std::memcpy(b, a, sizeof a);
    b[4] = b[8] = b[12] = 99;  // lower triangle ignored
    SymEigen4 e3 = eigenSym4(b);
    CHECK(same(e1, e3));
    a[1] = std::numeric_limits<double>::quiet_NaN();
    SymEigen4 en = eigenSym4(a);
    CHECK(en.sweeps == 0);  // stops at once; the callers flag non-finite sums themselves
}

TEST_CASE("topEigenSym4: the fast path agrees with Jacobi, declines close pairs", "[cpu][jacobi]") {
    std::mt19937_64 rng(21);
    int accepted = 0;
    double worstValue = 0, worstVector = 0;
    for (int t = 0; t < 3000; ++t) {
        double a[16];
        randomSymmetric(rng, a, t % 2 ? 1.0 : 1e4);
        if (t % 3 == 0)  // positive semi-definite, as the mean's matrix: A A^T
        {
            double b[16];
            for (int i = 0; i < 4; ++i)
                for (int j = 0; j < 4; ++j) {
                    b[4 * i + j] = 0;
                    for (int k = 0; k < 4; ++k) b[4 * i + j] += a[4 * i + k] * a[4 * j + k];
                }
            std::memcpy(a, b, sizeof a);
        }
        double trace = a[0] + a[5] + a[10] + a[15];
        double upper = t % 3 == 0 ? trace : 1e300;
        double values[4], v[4];
        SymEigen4 e = eigenSym4(a);
        if (!quatvk::solve::topEigenSym4(a, upper, values, v)) continue;
        ++accepted;
        double norm = 0;
        for (double x : a) norm = std::max(norm, std::fabs(x));
        for (int k = 0; k < 4; ++k) worstValue = std::max(worstValue, std::fabs(values[k] - e.values[k]) / norm);
        double d = v[0] * e.vectors[0][0] + v[1] * e.vectors[0][1] + v[2] * e.vectors[0][2] + v[3] * e.vectors[0][3];
        double chord = 0;  // |v - (+-u)|, the sign-aligned distance of the two unit vectors
        for (int i = 0; i < 4; ++i)
            chord += (v[i] - (d < 0 ? -1 : 1) * e.vectors[0][i]) * (v[i] - (d < 0 ? -1 : 1) * e.vectors[0][i]);
        worstVector = std::max(worstVector, std::sqrt(chord));
    }
    INFO("accepted " << accepted << " of 3000; eigenvalues " << worstValue << ", eigenvector distance " << worstVector);
    CHECK(accepted > 2500);
    CHECK(worstValue < 1e-11);  // the deflated smaller eigenvalues lose a few digits
    CHECK(worstVector < 1e-10);
    // A double largest eigenvalue (no unique eigenvector): declined, Jacobi decides.
    const double tie[16] = {2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1, 0, 0, 0, 0, -1};
    double values[4], v[4];
    CHECK_FALSE(quatvk::solve::topEigenSym4(tie, 1e300, values, v));
    const double zero[16] = {};
    CHECK_FALSE(quatvk::solve::topEigenSym4(zero, 0, values, v));
}

TEST_CASE("topEigenSym4 with Horn's traces: tr N = 0, tr N^2 = 4|S|^2, tr N^3 = 24 det S", "[cpu][jacobi]") {
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int t = 0; t < 200; ++t) {
        double S[9];
        for (double& x : S) x = u(rng) * (t % 2 ? 1.0 : 1e3);
        const double Sxx = S[0], Sxy = S[1], Sxz = S[2], Syx = S[3], Syy = S[4], Syz = S[5], Szx = S[6], Szy = S[7],
                     Szz = S[8];
        const double N[16] = {Sxx - Syy - Szz, Sxy + Syx, Szx + Sxz, Syz - Szy,      Sxy + Syx,        -Sxx + Syy - Szz,
                              Syz + Szy,       Szx - Sxz, Szx + Sxz, Syz + Szy,      -Sxx - Syy + Szz, Sxy - Syx,
                              Syz - Szy,       Szx - Sxz, Sxy - Syx, Sxx + Syy + Szz};
        double t1 = 0, t2 = 0, t3 = 0, s2 = 0;
        for (int i = 0; i < 4; ++i) {
            t1 += N[5 * i];
            for (int j = 0; j < 4; ++j) {
                double n2 = 0;
                for (int k = 0; k < 4; ++k) n2 += N[4 * i + k] * N[4 * k + j];
                t2 += N[4 * i + j] * N[4 * i + j];
                t3 += n2 * N[4 * j + i];
            }
        }
        for (double x : S) s2 += x * x;
        const double detS =
            Sxx * (Syy * Szz - Syz * Szy) - Sxy * (Syx * Szz - Syz * Szx) + Sxz * (Syx * Szy - Syy * Szx);
        const double scale = t % 2 ? 1.0 : 1e3;
        CHECK(std::fabs(t1) <= 1e-14 * scale);
        CHECK(std::fabs(t2 - 4 * s2) <= 1e-13 * scale * scale);
        CHECK(std::fabs(t3 - 24 * detS) <= 1e-12 * scale * scale * scale);
        // The given traces and the computed ones lead to the same eigenpair.
        double v1[4], v2[4], e1[4], e2[4];
        bool ok1 = quatvk::solve::topEigenSym4(N, 1e300, e1, v1);
        bool ok2 = quatvk::solve::topEigenSym4(N, 1e300, e2, v2, quatvk::solve::Traces{0.0, 4 * s2, 24 * detS});
        CHECK(ok1 == ok2);
        if (ok1 && ok2)
            for (int k = 0; k < 4; ++k) CHECK(std::fabs(e1[k] - e2[k]) <= 1e-12 * scale);
    }
}
