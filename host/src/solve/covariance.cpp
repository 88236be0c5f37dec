// The first-order covariance of a rigid fit (see covariance.hpp and quatvk/align.hpp).
//
// Perturbation b = (I + [dtheta]x)(p - c) + c + dt about c = t, p = s R a + t (the fitted point), so
// dt is the error of t as returned; J_i = [-[p_i - c]x, I], H = sum w J^T J = W [[A, C], [C^T, I]]
// with C = [pbar - c]x = [bbar - t]x (pbar, the weighted mean of p, is the destination centroid
// bbar) and A the rotation block. The Schur complement of the
// translation block is K = A - C C^T, the same block taken about the centroid, so H^-1 comes from
// the 3x3 inverse of K (well conditioned however far the points lie from the origin):
//     H^-1 W = [[K^-1, -K^-1 C], [-C^T K^-1, I + C^T K^-1 C]].
// K = tr(B) I - sym(B) with B = sum w (b - bbar)(p - pbar)^T / W = s S^T R^T / W from the fit's
// sums (Gauss-Newton's sum w (p - pbar)(p - pbar)^T would need the source's full second moment,
// which the sums do not keep; B is the exact Hessian of the cost and agrees to first order).
#include "solve/covariance.hpp"

#include <cmath>
#include <limits>

namespace quatvk::solve {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void fillNaN(AlignResult& r) {
    for (double& v : r.covariance) v = kNaN;
}

}  // namespace

void prepareCovariance(const HornSums& s, AlignResult& r) {
    if (r.flags & (kAlignNonFinite | kAlignBadWeight) || !(s.w > 0)) {
        fillNaN(r);
        return;
    }
    const double W = s.w;
    const double ma[3] = {s.sa[0] / W, s.sa[1] / W, s.sa[2] / W};
    const double mb[3] = {s.sb[0] / W, s.sb[1] / W, s.sb[2] / W};
    double S[9];  // centred sum w (a - abar)[k] (b - bbar)[l], at 3k + l
    for (int k = 0; k < 3; ++k)
        for (int l = 0; l < 3; ++l) S[3 * k + l] = s.sab[3 * k + l] - W * ma[k] * mb[l];
    // B[i][j] = s sum_k S[k][i] R[j][k] / W.
    double B[9];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            double v = 0;
            for (int k = 0; k < 3; ++k) v += S[3 * k + i] * r.matrix.m[3 * j + k];
            B[3 * i + j] = r.scale * v / W;
        }
    const double tr = B[0] + B[4] + B[8];
    double* K = r.covariance;  // slots 0..8: K, 9..11: bbar - t
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) K[3 * i + j] = (i == j ? tr : 0.0) - 0.5 * (B[3 * i + j] + B[3 * j + i]);
    r.covariance[9] = s.shiftB.x + mb[0] - r.translation.x;  // bbar - t = s R abar
    r.covariance[10] = s.shiftB.y + mb[1] - r.translation.y;
    r.covariance[11] = s.shiftB.z + mb[2] - r.translation.z;
}

void finishCovariance(AlignResult& r, std::size_t n) {
    if (!(r.flags & kAlignCovariancePending)) return;
    r.flags &= ~kAlignCovariancePending;
    const std::uint32_t why = kAlignFewPoints | kAlignDegenerate | kAlignBadWeight | kAlignNonFinite;
    auto fail = [&r, why] {
        fillNaN(r);
        if (!(r.flags & why)) r.flags |= kAlignNoCovariance;
    };
    if (r.flags & why || n < 3 || !std::isfinite(r.rmsd)) return fail();
    const double* K = r.covariance;
    const double c[3] = {r.covariance[9], r.covariance[10], r.covariance[11]};
    // K^-1 through the adjugate; K is symmetric positive semi-definite, singular for points on a line.
    const double a = K[0], b = K[1], d = K[2], e = K[4], f = K[5], g = K[8];
    const double c00 = e * g - f * f, c01 = d * f - b * g, c02 = b * f - d * e;
    const double det = a * c00 + b * c01 + d * c02;
    const double trK = a + e + g;
    if (!std::isfinite(det) || !(trK > 0) || !(det > 1e-12 * trK * trK * trK)) return fail();
    double Ki[9] = {c00, c01, c02, c01, a * g - d * d, b * d - a * f, c02, b * d - a * f, a * e - b * b};
    for (double& v : Ki) v /= det;
    // C = [c]x; KC = K^-1 C.
    const double C[9] = {0, -c[2], c[1], c[2], 0, -c[0], -c[1], c[0], 0};
    double KC[9], CtKC[9];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            double v = 0;
            for (int k = 0; k < 3; ++k) v += Ki[3 * i + k] * C[3 * k + j];
            KC[3 * i + j] = v;
        }
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            double v = 0;
            for (int k = 0; k < 3; ++k) v += C[3 * k + i] * KC[3 * k + j];
            CtKC[3 * i + j] = v;
        }
    // sigma^2 = sum w |r|^2 / (3N - 6) (weights as relative inverse variances); cov = sigma^2 H^-1
    // = rmsd^2 / (3N - 6) (H / W)^-1.
    const double k2 = r.rmsd * r.rmsd / (3.0 * double(n) - 6.0);
    double out[36];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            out[6 * i + j] = k2 * Ki[3 * i + j];
            out[6 * i + 3 + j] = -k2 * KC[3 * i + j];
            out[6 * (3 + j) + i] = -k2 * KC[3 * i + j];
            out[6 * (3 + i) + 3 + j] = k2 * ((i == j ? 1.0 : 0.0) + CtKC[3 * i + j]);
        }
    for (int i = 0; i < 36; ++i) r.covariance[i] = out[i];
}

void scaleCovariance(AlignResult& r, double k) {
    for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 6; ++j) r.covariance[6 * i + j] *= (i >= 3 ? k : 1.0) * (j >= 3 ? k : 1.0);
}

}  // namespace quatvk::solve
