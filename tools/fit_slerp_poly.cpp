// Fits the coefficients of the trig-free SLERP polynomial in shaders/slerp.glsl (run once; the
// result is pasted there as constants). Built only with -DQUATVK_BUILD_TOOLS=ON (target
// fit_slerp_poly), or by hand:
//
//   g++ -O2 -std=c++20 -I/usr/include/eigen3 tools/fit_slerp_poly.cpp -o /tmp/fit && /tmp/fit 4 240 800
//
// Model (Eberly 2011, on the half angle): with phi = theta / 2 in [0, pi/4], c = cos phi, u = c - 1,
//   f(tau, c) = sin(tau phi) / sin(phi)
//            ~ tau (1 + u (A1 tau^2 - B1) (1 + u (A2 tau^2 - B2) (... (1 + u (An tau^2 - Bn)))))
// for tau in [0, 2]; SLERP's weights are s = f / (2c). Constraints B1 = 4 A1 - 1 and B2 = 4 A2 make
// f(0, c) = 0 and f(2, c) = 2c exact. The free parameters (A1, A2, A3..An, B3..Bn) minimise the
// maximum of |f_model - f| / (2c) over a grid (cosine-spaced in phi): Gauss-Newton steps on a
// Lawson-reweighted least-squares problem (the weights converge to the minimax solution), starting
// from the Taylor coefficients A_i = 1 / (i (2i + 1)), B_i = i / (2i + 1). Prints the coefficients
// and the maximum error on the fit grid and on a finer check grid.
#include <Eigen/Dense>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <vector>

namespace {

constexpr double kPi = std::numbers::pi;

double exact(double tau, double phi) { return phi < 1e-12 ? tau : std::sin(tau * phi) / std::sin(phi); }

double model(double tau, double u, const std::vector<double>& a, const std::vector<double>& b) {
    double acc = 1.0;
    for (int i = int(a.size()) - 1; i >= 0; --i)
        acc = 1.0 + u * (a[std::size_t(i)] * tau * tau - b[std::size_t(i)]) * acc;
    return tau * acc;
}

struct Params {
    int n;
    int size() const { return n <= 2 ? n : 2 * n - 2; }
    void unpack(const Eigen::VectorXd& p, std::vector<double>& a, std::vector<double>& b) const {
        a.assign(std::size_t(n), 0);
        b.assign(std::size_t(n), 0);
        a[0] = p[0];
        b[0] = 4 * p[0] - 1;
        if (n > 1) {
            a[1] = p[1];
            b[1] = 4 * p[1];
        }
        for (int i = 2; i < n; ++i) {
            a[std::size_t(i)] = p[i];
            b[std::size_t(i)] = p[n + i - 2];
        }
    }
};

}  // namespace

int main(int argc, char** argv) {
    const int n = argc > 1 ? std::atoi(argv[1]) : 4;       // degree in u
    const int grid = argc > 2 ? std::atoi(argv[2]) : 240;  // fit grid: (grid + 1)^2 points
    const int iterations = argc > 3 ? std::atoi(argv[3]) : 800;
    std::vector<double> taus, us, fs, ws;
    for (int it = 0; it <= grid; ++it)
        for (int ip = 0; ip <= grid; ++ip) {
            double tau = 2.0 * it / grid, phi = kPi / 4 * 0.5 * (1 - std::cos(kPi * ip / grid)), c = std::cos(phi);
            taus.push_back(tau);
            us.push_back(c - 1);
            fs.push_back(exact(tau, phi));
            ws.push_back(1 / (2 * c));
        }
    const int m = int(taus.size());
    Params P{n};
    Eigen::VectorXd p(P.size());
    for (int i = 1; i <= n; ++i) {
        p[i - 1] = 1.0 / (i * (2.0 * i + 1));
        if (i > 2) p[n + i - 3] = double(i) / (2.0 * i + 1);
    }
    std::vector<double> a, b;
    auto residual = [&](const Eigen::VectorXd& q, Eigen::VectorXd& r) {
        P.unpack(q, a, b);
        r.resize(m);
        for (int k = 0; k < m; ++k)
            r[k] = (model(taus[std::size_t(k)], us[std::size_t(k)], a, b) - fs[std::size_t(k)]) * ws[std::size_t(k)];
    };
    Eigen::VectorXd r, lambda = Eigen::VectorXd::Ones(m), best = p;
    double bestErr = 1e300;
    for (int iter = 0; iter < iterations; ++iter) {
        residual(p, r);
        const double err = r.cwiseAbs().maxCoeff();
        if (err < bestErr) {
            bestErr = err;
            best = p;
        }
        lambda = lambda.cwiseProduct(r.cwiseAbs());  // Lawson: weight grows where the error is large
        lambda /= lambda.sum();
        for (int k = 0; k < m; ++k) lambda[k] = std::max(lambda[k], 1e-12);
        Eigen::MatrixXd J(m, p.size());
        for (int j = 0; j < p.size(); ++j) {
            Eigen::VectorXd q = p, r2;
            const double h = 1e-7 * std::max(1.0, std::fabs(p[j]));
            q[j] += h;
            residual(q, r2);
            J.col(j) = (r2 - r) / h;
        }
        const Eigen::VectorXd s = lambda.cwiseSqrt();
        const Eigen::MatrixXd A = s.asDiagonal() * J;
        const Eigen::VectorXd rhs = -(s.asDiagonal() * r);
        p += 0.5 * A.colPivHouseholderQr().solve(rhs);
    }
    P.unpack(best, a, b);
    double check = 0;
    for (int it = 0; it <= 1000; ++it)
        for (int ip = 0; ip <= 1000; ++ip) {
            double tau = 2.0 * it / 1000, phi = kPi / 4 * ip / 1000, c = std::cos(phi);
            check = std::max(check, std::fabs(model(tau, c - 1, a, b) - exact(tau, phi)) / (2 * c));
        }
    std::printf("degree %d: max |error of s0, s1| = %.4g on the fit grid, %.4g on a 1001 x 1001 check grid\n", n,
                bestErr, check);
    for (int i = 0; i < n; ++i)
        std::printf("  A%d = %.17g   B%d = %.17g\n", i + 1, a[std::size_t(i)], i + 1, b[std::size_t(i)]);
    return 0;
}
