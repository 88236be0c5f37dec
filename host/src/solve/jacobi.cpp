// Cyclic Jacobi for a symmetric 4x4 (see jacobi.hpp). Each rotation zeroes one off-diagonal
// entry a_pq with the angle from theta = (a_qq - a_pp) / (2 a_pq), taking the smaller root
// t = tan(angle) so that |angle| <= pi/4 (the form that converges quadratically and keeps the
// accumulated rotation orthogonal to rounding).
#include "solve/jacobi.hpp"
#include "solve/minors.hpp"

#include <algorithm>
#include <cmath>

namespace quatvk::solve {

SymEigen4 eigenSym4(const double in[16]) {
    double a[4][4], v[4][4];
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
            a[i][j] = i <= j ? in[4 * i + j] : in[4 * j + i];
            v[i][j] = i == j ? 1.0 : 0.0;
        }
    int sweeps = 0;
    for (; sweeps < 30; ++sweeps) {
        double off = 0, diag = 0;
        for (int p = 0; p < 4; ++p) {
            diag += a[p][p] * a[p][p];
            for (int q = p + 1; q < 4; ++q) off += a[p][q] * a[p][q];
        }
        if (!(off > 1e-34 * diag)) break;  // also ends on NaN
        for (int p = 0; p < 3; ++p)
            for (int q = p + 1; q < 4; ++q) {
                double apq = a[p][q];
                if (apq == 0.0) continue;
                double app = a[p][p], aqq = a[q][q];
                // Negligible next to both diagonal entries: drop it (a rotation would not change them).
                if (std::fabs(apq) <= 1e-18 * std::fabs(app) && std::fabs(apq) <= 1e-18 * std::fabs(aqq)) {
                    a[p][q] = a[q][p] = 0.0;
                    continue;
                }
                double theta = (aqq - app) / (2.0 * apq);
                double t = std::fabs(theta) > 1e150
                               ? 0.5 / theta
                               : (theta >= 0 ? 1.0 : -1.0) / (std::fabs(theta) + std::sqrt(theta * theta + 1.0));
                double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
                a[p][p] = app - t * apq;
                a[q][q] = aqq + t * apq;
                a[p][q] = a[q][p] = 0.0;
                for (int r = 0; r < 4; ++r) {
                    if (r != p && r != q) {
                        double arp = a[r][p], arq = a[r][q];
                        a[r][p] = a[p][r] = c * arp - s * arq;
                        a[r][q] = a[q][r] = s * arp + c * arq;
                    }
                    double vrp = v[r][p], vrq = v[r][q];
                    v[r][p] = c * vrp - s * vrq;
                    v[r][q] = s * vrp + c * vrq;
                }
            }
    }
    // Sort descending (stable insertion sort on four indices).
    int order[4] = {0, 1, 2, 3};
    for (int i = 1; i < 4; ++i)
        for (int j = i; j > 0 && a[order[j]][order[j]] > a[order[j - 1]][order[j - 1]]; --j) {
            int t = order[j];
            order[j] = order[j - 1];
            order[j - 1] = t;
        }
    SymEigen4 r;
    r.sweeps = sweeps;
    for (int k = 0; k < 4; ++k) {
        r.values[k] = a[order[k]][order[k]];
        for (int i = 0; i < 4; ++i) r.vectors[k][i] = v[i][order[k]];
    }
    return r;
}

namespace {

/// The adjugate of a 4x4 (adj A = det(A) A^-1) from its twelve 2x2 minors; returns det A.
double adjugate4(const double a[4][4], double adj[4][4]) {
    const Minors4<double> m = minors4(a);
    const double s0 = m.s0, s1 = m.s1, s2 = m.s2, s3 = m.s3, s4 = m.s4, s5 = m.s5;
    const double c0 = m.c0, c1 = m.c1, c2 = m.c2, c3 = m.c3, c4 = m.c4, c5 = m.c5;
    adj[0][0] = a[1][1] * c5 - a[1][2] * c4 + a[1][3] * c3;
    adj[0][1] = -a[0][1] * c5 + a[0][2] * c4 - a[0][3] * c3;
    adj[0][2] = a[3][1] * s5 - a[3][2] * s4 + a[3][3] * s3;
    adj[0][3] = -a[2][1] * s5 + a[2][2] * s4 - a[2][3] * s3;
    adj[1][0] = -a[1][0] * c5 + a[1][2] * c2 - a[1][3] * c1;
    adj[1][1] = a[0][0] * c5 - a[0][2] * c2 + a[0][3] * c1;
    adj[1][2] = -a[3][0] * s5 + a[3][2] * s2 - a[3][3] * s1;
    adj[1][3] = a[2][0] * s5 - a[2][2] * s2 + a[2][3] * s1;
    adj[2][0] = a[1][0] * c4 - a[1][1] * c2 + a[1][3] * c0;
    adj[2][1] = -a[0][0] * c4 + a[0][1] * c2 - a[0][3] * c0;
    adj[2][2] = a[3][0] * s4 - a[3][1] * s2 + a[3][3] * s0;
    adj[2][3] = -a[2][0] * s4 + a[2][1] * s2 - a[2][3] * s0;
    adj[3][0] = -a[1][0] * c3 + a[1][1] * c1 - a[1][2] * c0;
    adj[3][1] = a[0][0] * c3 - a[0][1] * c1 + a[0][2] * c0;
    adj[3][2] = -a[3][0] * s3 + a[3][1] * s1 - a[3][2] * s0;
    adj[3][3] = a[2][0] * s3 - a[2][1] * s1 + a[2][2] * s0;
    return m.det();
}

/// Newton's method on the monic quartic x^4 + c[2] x^2 + c[1] x + c[0] from x (above its largest
/// root: monotone); at most 30 steps (a multiple root converges only linearly). Returns the
/// steps taken, 30 meaning not converged.
int newtonFromAbove(const double* c, double& x, double tol) {
    int it = 0;
    for (; it < 30; ++it) {
        double x2 = x * x;
        double p = (x2 + c[2]) * x2 + c[1] * x + c[0];
        double dp = (4 * x2 + 2 * c[2]) * x + c[1];
        if (!(dp > 0)) break;
        double step = p / dp;
        x -= step;
        if (std::fabs(step) <= tol) break;
    }
    return it;
}

}  // namespace

bool topEigenSym4(const double in[16], double upper, double values[4], double vector[4]) {
    const double m = 0.25 * (in[0] + in[5] + in[10] + in[15]);
    double b[4][4];
    for (int i = 0; i < 4; ++i)
        for (int j = i; j < 4; ++j) b[i][j] = b[j][i] = in[4 * i + j] - (i == j ? m : 0.0);
    // tr B^2 and tr B^3 = sum (B^2)_ij B_ij over the upper triangle (B and B^2 symmetric).
    double t2 = 0, t3 = 0;
    for (int i = 0; i < 4; ++i)
        for (int j = i; j < 4; ++j) {
            const double bij = b[i][j], f = i == j ? 1.0 : 2.0;
            const double b2ij = b[i][0] * b[0][j] + b[i][1] * b[1][j] + b[i][2] * b[2][j] + b[i][3] * b[3][j];
            t2 += f * bij * bij;
            t3 += f * b2ij * bij;
        }
    return topEigenSym4(in, upper, values, vector, Traces{m, t2, t3});
}

bool topEigenSym4(const double in[16], double upper, double values[4], double vector[4], const Traces& traces) {
    // Shift to trace zero: B = A - m I, p(mu) = mu^4 + c2 mu^2 + c1 mu + c0 (Newton's identities:
    // c2 = -tr(B^2) / 2, c1 = -tr(B^3) / 3, c0 = det B).
    const double m = traces.mean, t2 = traces.t2, t3 = traces.t3;
    double b[4][4], norm = 0;
    for (int i = 0; i < 4; ++i)
        for (int j = i; j < 4; ++j) {
            b[i][j] = b[j][i] = in[4 * i + j] - (i == j ? m : 0.0);
            norm = std::max(norm, std::fabs(b[i][j]));
        }
    double adj[4][4];
    const double det = minors4(b).det();
    const double poly[4] = {det, -t3 / 3.0, -0.5 * t2, 0.0};
    if (!(norm > 0) || !std::isfinite(t3 + det)) return false;
    const double tol = 1e-15 * norm;
    // Largest root from the smaller of the caller's bound and sqrt(3/4 tr B^2) (the largest
    // eigenvalue of a traceless 4x4 at most), nudged up so that rounding cannot put it below.
    double mu = std::min(upper - m, std::sqrt(0.75 * t2)) + 1e-12 * norm;
    if (newtonFromAbove(poly, mu, tol) >= 30) return false;
    // Deflate: p(x) = (x - mu)(x^3 + mu x^2 + (c2 + mu^2) x + (c1 + c2 mu + mu^3)). The cubic's
    // three real roots in closed form (Viete's trigonometric solution: no iteration, also where
    // they cluster, as the three smaller eigenvalues of Horn's matrix for isotropic points do),
    // the largest polished by one Newton step.
    const double ca = mu, cb = poly[2] + mu * mu, cc = poly[1] + mu * cb;
    const double pp = cb - ca * ca / 3, qq = (2 * ca * ca / 27 - cb / 3) * ca + cc;
    const double rr = std::sqrt(std::max(0.0, -pp / 3));
    double y0 = 0, y1 = 0, y2 = 0;
    if (rr > 0) {
        const double arg = std::clamp(-qq / (2 * rr * rr * rr), -1.0, 1.0);
        const double phi = std::acos(arg) / 3, cphi = std::cos(phi), sphi = std::sin(phi);
        y0 = 2 * rr * cphi;                         // the largest
        y1 = rr * (-cphi + std::sqrt(3.0) * sphi);  // 2 r cos(phi - 2 pi / 3)
        y2 = rr * (-cphi - std::sqrt(3.0) * sphi);  // 2 r cos(phi + 2 pi / 3), the smallest
    }
    double nu = y0 - ca / 3;
    {
        double q = ((nu + ca) * nu + cb) * nu + cc, dq = (3 * nu + 2 * ca) * nu + cb;
        if (dq > 1e-8 * norm * norm) nu -= q / dq;
    }
    if (!(mu - nu >= 1e-3 * norm)) return false;  // a close pair: leave it to Jacobi
    const double l3 = y1 - ca / 3, l4 = y2 - ca / 3;
    // Eigenvector: the largest column of adj(B - mu I) (rank one: prod (mu_k - mu) v v^T).
    double c[4][4];
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) c[i][j] = b[i][j] - (i == j ? mu : 0.0);
    adjugate4(c, adj);
    int best = 0;
    for (int i = 1; i < 4; ++i)
        if (std::fabs(adj[i][i]) > std::fabs(adj[best][best])) best = i;
    double v[4] = {adj[0][best], adj[1][best], adj[2][best], adj[3][best]};
    double vn = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
    if (!(vn > 0)) return false;
    for (double& x : v) x /= vn;
    // Check: |B v - mu v| small next to |B|.
    double res = 0;
    for (int i = 0; i < 4; ++i)
        res = std::max(res, std::fabs(b[i][0] * v[0] + b[i][1] * v[1] + b[i][2] * v[2] + b[i][3] * v[3] - mu * v[i]));
    if (!(res <= 1e-12 * norm)) return false;
    values[0] = mu + m;
    values[1] = nu + m;
    values[2] = std::min(l3, nu) + m;
    values[3] = std::min(l4, nu) + m;
    for (int i = 0; i < 4; ++i) vector[i] = v[i];
    return true;
}

}  // namespace quatvk::solve
