// Batched host finish of the grouped Horn problems and means (see finish.hpp, finishAlignGroups,
// finishMeanGroups): the arithmetic of finishAlign's and finishMean's fast paths, four groups at a
// time in the lanes of GCC vector types (AVX2 where the CPU has it, the baseline ISA's pairs
// otherwise; chosen at run time). Each lane is computed on its own (no operation mixes lanes), so a
// group's result does not depend on which groups share its batch or on the thread count. Lanes
// that leave the fast path (too few points, non-finite or weightless sums, zero spread, a close
// eigenvalue pair, no convergence) are redone by the scalar finishAlign / finishMean, which decide
// them exactly as before.
//
// The Viete step's acos / cos / sin stay scalar (libm) in every lane. Measured cost per group:
// docs/design/decisions.md ("Reductions").
//
// The vector helpers (here and in solve/minors.hpp) are always inlined into finish4's clones: no
// vector crosses a call, so GCC's note on the AVX calling convention does not apply.
#pragma GCC diagnostic ignored "-Wpsabi"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "cpu/detail.hpp"
#include "solve/covariance.hpp"
#include "solve/finish.hpp"
#include "solve/minors.hpp"

namespace quatvk::solve {
namespace {

typedef double v4d __attribute__((vector_size(32)));
typedef long long v4l __attribute__((vector_size(32)));

#define QVK_INLINE inline __attribute__((always_inline))

QVK_INLINE v4d splat(double x) { return v4d{x, x, x, x}; }
QVK_INLINE v4d vabs(const v4d& in) {
    v4d x = in;
    v4l bits;
    std::memcpy(&bits, &x, sizeof x);
    bits &= v4l{0x7fffffffffffffffll, 0x7fffffffffffffffll, 0x7fffffffffffffffll, 0x7fffffffffffffffll};
    std::memcpy(&x, &bits, sizeof x);
    return x;
}
/// m ? a : b per lane (m from a comparison: all ones or zero).
QVK_INLINE v4d sel(const v4l& m, const v4d& a, const v4d& b) { return m ? a : b; }
QVK_INLINE v4d vmin(const v4d& a, const v4d& b) { return a < b ? a : b; }
QVK_INLINE v4d vmax(const v4d& a, const v4d& b) { return a > b ? a : b; }
QVK_INLINE v4d vsqrt(const v4d& in) {
    v4d x = in;
    for (int l = 0; l < 4; ++l) x[l] = __builtin_sqrt(x[l]);
    return x;
}
QVK_INLINE bool none(const v4l& m) { return !(m[0] | m[1] | m[2] | m[3]); }

/// det of the 3x3 of a at rows r0 < r1 < r2 and columns c0 < c1 < c2.
QVK_INLINE v4d det3(const v4d a[4][4], int r0, int r1, int r2, int c0, int c1, int c2) {
    return a[r0][c0] * (a[r1][c1] * a[r2][c2] - a[r1][c2] * a[r2][c1]) -
           a[r0][c1] * (a[r1][c0] * a[r2][c2] - a[r1][c2] * a[r2][c0]) +
           a[r0][c2] * (a[r1][c0] * a[r2][c1] - a[r1][c1] * a[r2][c0]);
}

/// The minor of a without row r and column c.
QVK_INLINE v4d minor3(const v4d a[4][4], int r, int c) {
    int rr[3], cc[3];
    for (int i = 0, k = 0; i < 4; ++i)
        if (i != r) rr[k++] = i;
    for (int j = 0, k = 0; j < 4; ++j)
        if (j != c) cc[k++] = j;
    return det3(a, rr[0], rr[1], rr[2], cc[0], cc[1], cc[2]);
}

/// The column of adj(a) (a symmetric) with the largest |diagonal| entry, per lane (the first of
/// equals, as topEigenSym4): adj[j][k] = (-1)^(j+k) minor(k, j) = (-1)^(j+k) minor(j, k).
QVK_INLINE void adjColumn(const v4d a[4][4], v4d v[4]) {
    v4d best = vabs(minor3(a, 0, 0));
    for (int j = 0; j < 4; ++j) v[j] = j == 0 ? minor3(a, 0, 0) : (j % 2 ? -minor3(a, j, 0) : minor3(a, j, 0));
    for (int k = 1; k < 4; ++k) {
        const v4d dk = minor3(a, k, k);
        const v4l take = vabs(dk) > best;
        best = sel(take, vabs(dk), best);
        for (int j = 0; j < 4; ++j) {
            const v4d c = j == k ? dk : ((j + k) % 2 ? -minor3(a, j, k) : minor3(a, j, k));
            v[j] = sel(take, c, v[j]);
        }
    }
}

/// topEigenSym4's fast path in four lanes, on traceless symmetric B (lanes) with t2 = tr B^2,
/// t3 = tr B^3 and `upper` an upper bound of the largest eigenvalue: the largest eigenvalue mu, the
/// next nu, the two smallest e2, e3 (descending; each at most nu) and the unit eigenvector v of
/// mu. Lanes that leave the fast path (zero or non-finite B, no convergence, a close pair, a
/// large residual) are set in `bad`; their values are garbage.
QVK_INLINE void topEigen4(const v4d B[4][4], const v4d& t2, const v4d& t3, const v4d& upper, v4l& bad, v4d& mu, v4d& nu,
                          v4d& e2, v4d& e3, v4d v[4]) {
    v4d norm = splat(0.0);
    for (int i = 0; i < 4; ++i)
        for (int j = i; j < 4; ++j) norm = vmax(norm, vabs(B[i][j]));
    const v4d det = minors4(B).det();
    const v4d c0 = det, c1 = -t3 / 3.0, c2 = -0.5 * t2;
    bad |= ~(norm > 0.0);
    {
        v4d f = t3 + det;
        bad |= ~(f * 0.0 == 0.0);
    }
    const v4d tol = 1e-15 * norm;
    // Newton from above on the quartic (as topEigenSym4; converged lanes stop moving).
    mu = vmin(upper, vsqrt(0.75 * t2)) + 1e-12 * norm;
    v4l active = ~bad;
    int it = 0;
    for (; it < 30 && !none(active); ++it) {
        v4d x2 = mu * mu;
        v4d pv = (x2 + c2) * x2 + c1 * mu + c0;
        v4d dp = (4.0 * x2 + 2.0 * c2) * mu + c1;
        active &= dp > 0.0;
        v4d step = pv / sel(active, dp, splat(1.0));
        mu -= sel(active, step, splat(0.0));
        active &= ~(vabs(step) <= tol);
    }
    bad |= active;  // not converged in 30 steps
    // The deflated cubic: Viete's roots, per lane (libm), the largest polished by one Newton step.
    const v4d ca = mu, cb = c2 + mu * mu, cc = c1 + mu * cb;
    const v4d pp = cb - ca * ca / 3.0, qq = (2.0 * ca * ca / 27.0 - cb / 3.0) * ca + cc;
    const v4d rr = vsqrt(vmax(splat(0.0), -pp / 3.0));
    v4d y0 = splat(0.0), y1 = splat(0.0), y2 = splat(0.0);
    for (int l = 0; l < 4; ++l) {
        if (bad[l] || !(rr[l] > 0)) continue;
        const double arg = std::clamp(-qq[l] / (2 * rr[l] * rr[l] * rr[l]), -1.0, 1.0);
        const double phi = std::acos(arg) / 3, cphi = std::cos(phi), sphi = std::sin(phi);
        y0[l] = 2 * rr[l] * cphi;
        y1[l] = rr[l] * (-cphi + std::sqrt(3.0) * sphi);
        y2[l] = rr[l] * (-cphi - std::sqrt(3.0) * sphi);
    }
    nu = y0 - ca / 3.0;
    {
        v4d q = ((nu + ca) * nu + cb) * nu + cc, dq = (3.0 * nu + 2.0 * ca) * nu + cb;
        v4l ok = dq > 1e-8 * norm * norm;
        nu -= sel(ok, q / sel(ok, dq, splat(1.0)), splat(0.0));
    }
    bad |= ~(mu - nu >= 1e-3 * norm);
    e2 = vmin(y1 - ca / 3.0, nu);
    e3 = vmin(y2 - ca / 3.0, nu);
    // Eigenvector: a column of adj(B - mu I).
    v4d C[4][4];
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) C[i][j] = i == j ? B[i][j] - mu : B[i][j];
    adjColumn(C, v);
    v4d vn = vsqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
    bad |= ~(vn > 0.0);
    const v4d vinv = 1.0 / sel(vn > 0.0, vn, splat(1.0));
    for (int i = 0; i < 4; ++i) v[i] *= vinv;
    v4d res = splat(0.0);
    for (int i = 0; i < 4; ++i)
        res = vmax(res, vabs(B[i][0] * v[0] + B[i][1] * v[1] + B[i][2] * v[2] + B[i][3] * v[3] - mu * v[i]));
    bad |= ~(res <= 1e-12 * norm);
}

/// The eigenvector v as a unit quaternion with the canonical sign (w > 0), per lane; lanes with
/// w == 0 (whose sign rule is the scalar path's) are set in `bad`.
QVK_INLINE void unitCanonical4(const v4d v[4], v4l& bad, v4d& qx, v4d& qy, v4d& qz, v4d& qw) {
    const v4d qn = vsqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
    const v4d qi = 1.0 / sel(qn > 0.0, qn, splat(1.0));
    qx = v[0] * qi, qy = v[1] * qi, qz = v[2] * qi, qw = v[3] * qi;
    bad |= qw == 0.0;
    const v4l flip = qw < 0.0;
    qx = sel(flip, 0.0 - qx, qx), qy = sel(flip, 0.0 - qy, qy), qz = sel(flip, 0.0 - qz, qz),
    qw = sel(flip, 0.0 - qw, qw);
}

/// The fast path for the lanes of `n` (<= 4) groups; lanes that leave it are marked in `slow`.
/// Always inlined into the two entry points below: the baseline build and the AVX2 one.
QVK_INLINE void finish4(const float* const p[4], const Vec3d origin[2][4], int n, bool fitScale,
                        AlignResult* const out[4], bool slow[4]) {
    v4d W, saa, sbb, S[9], A[3], B[3], distinct;
    for (int l = 0; l < 4; ++l) {
        const float* g = p[l < n ? l : 0];  // pad with the first group: same arithmetic, result dropped
        W[l] = g[0];
        distinct[l] = g[1];
        saa[l] = g[2];
        sbb[l] = g[3];
        for (int k = 0; k < 3; ++k)
            for (int j = 0; j < 3; ++j) S[3 * k + j][l] = g[4 + 4 * k + j];
        const Vec3d& oa = origin[0][l < n ? l : 0];
        const Vec3d& ob = origin[1][l < n ? l : 0];
        A[0][l] = oa.x + g[16], A[1][l] = oa.y + g[17], A[2][l] = oa.z + g[18];
        B[0][l] = ob.x + g[20], B[1][l] = ob.y + g[21], B[2][l] = ob.z + g[22];
    }
    // The scalar path's special cases: non-finite sums, no weight, fewer than 3 distinct points.
    v4d z = W * 0.0 + saa * 0.0 + sbb * 0.0;
    for (int k = 0; k < 9; ++k) z += S[k] * 0.0;
    for (int k = 0; k < 3; ++k) z += A[k] * 0.0 + B[k] * 0.0;
    v4l bad = ~(z == 0.0) | ~(W > 0.0) | (distinct < 3.0);
    const v4d Saa = vmax(splat(0.0), saa), Sbb = vmax(splat(0.0), sbb);
    // Zero spread (the scalar path's identity answer).
    bad |= ~(Saa > 1e-20 * W * (A[0] * A[0] + A[1] * A[1] + A[2] * A[2]));
    bad |= ~(Sbb > 1e-20 * W * (B[0] * B[0] + B[1] * B[1] + B[2] * B[2]));

    const v4d Sxx = S[0], Sxy = S[1], Sxz = S[2], Syx = S[3], Syy = S[4], Syz = S[5], Szx = S[6], Szy = S[7],
              Szz = S[8];
    v4d N[4][4];
    N[0][0] = Sxx - Syy - Szz, N[0][1] = Sxy + Syx, N[0][2] = Szx + Sxz, N[0][3] = Syz - Szy;
    N[1][1] = -Sxx + Syy - Szz, N[1][2] = Syz + Szy, N[1][3] = Szx - Sxz;
    N[2][2] = -Sxx - Syy + Szz, N[2][3] = Sxy - Syx;
    N[3][3] = Sxx + Syy + Szz;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < i; ++j) N[i][j] = N[j][i];
    const v4d detS = Sxx * (Syy * Szz - Syz * Szy) - Sxy * (Syx * Szz - Syz * Szx) + Sxz * (Syx * Szy - Syy * Szx);
    v4d s2 = splat(0.0);
    for (int k = 0; k < 9; ++k) s2 += S[k] * S[k];
    const v4d t2 = 4.0 * s2, t3 = 24.0 * detS;
    v4d mu, nu, e2, e3, v[4];
    topEigen4(N, t2, t3, 0.5 * (Saa + Sbb), bad, mu, nu, e2, e3, v);
    const v4d e0 = mu, e1 = nu;
    // finishAlign: the gap decides uniqueness (a tie goes to the scalar path's tie-break).
    bad |= ~(e0 - e1 > kAlignDegenerateGap * vsqrt(Saa * Sbb));
    v4d qx, qy, qz, qw;
    unitCanonical4(v, bad, qx, qy, qz, qw);
    const v4d qv[4] = {qx, qy, qz, qw};
    v4d lambda = splat(0.0);
    for (int i = 0; i < 4; ++i) {
        lambda += qv[i] * N[i][i] * qv[i];
        for (int j = i + 1; j < 4; ++j) lambda += 2.0 * qv[i] * N[i][j] * qv[j];
    }
    v4d sc = fitScale ? vmax(lambda, splat(0.0)) / sel(Saa > 0.0, Saa, splat(1.0)) : splat(1.0);
    // Rotation matrix (cpu::detail::quatToMatrix) and R abar.
    const v4d s = 2.0 / (qx * qx + qy * qy + qz * qz + qw * qw);
    const v4d xx = qx * qx, yy = qy * qy, zz = qz * qz, xy = qx * qy, xz = qx * qz, yz = qy * qz, xw = qx * qw,
              yw = qy * qw, zw = qz * qw;
    v4d M[9] = {1.0 - s * (yy + zz), s * (xy - zw), s * (xz + yw), s * (xy + zw),      1.0 - s * (xx + zz),
                s * (yz - xw),       s * (xz - yw), s * (yz + xw), 1.0 - s * (xx + yy)};
    v4d ms = (Sbb - 2.0 * sc * lambda + sc * sc * Saa) / W;
    v4d rmsd = vsqrt(vmax(ms, splat(0.0)));
    // prepareCovariance on the lanes' sums, its arithmetic in its order (a lane on this path has
    // no flag and W > 0; the grouped sums have sa = sb = 0, so its means are 0 / W):
    // K = tr(Bc) I - sym(Bc) with Bc = s S^T R^T / W, into covariance slots 0..8.
    const v4d m0 = splat(0.0) / W;
    v4d Sc[9], Bc[9], K[9];
    for (int k = 0; k < 9; ++k) Sc[k] = S[k] - W * m0 * m0;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            v4d acc = splat(0.0);
            for (int k = 0; k < 3; ++k) acc += Sc[3 * k + i] * M[3 * j + k];
            Bc[3 * i + j] = sc * acc / W;
        }
    const v4d trB = Bc[0] + Bc[4] + Bc[8];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) K[3 * i + j] = (i == j ? trB : splat(0.0)) - 0.5 * (Bc[3 * i + j] + Bc[3 * j + i]);
    for (int l = 0; l < n; ++l) {
        slow[l] = bad[l] != 0;
        if (slow[l]) continue;
        AlignResult& r = *out[l];
        r.q = {qx[l], qy[l], qz[l], qw[l]};
        for (int k = 0; k < 9; ++k) r.matrix.m[k] = M[k][l];
        const Vec3d abar{A[0][l], A[1][l], A[2][l]};
        const Vec3d ra = cpu::detail::rotateUnit(r.q, abar);
        r.translation = {B[0][l] - sc[l] * ra.x, B[1][l] - sc[l] * ra.y, B[2][l] - sc[l] * ra.z};
        r.scale = sc[l];
        r.rmsd = rmsd[l];
        r.eigenvalues[0] = e0[l], r.eigenvalues[1] = e1[l], r.eigenvalues[2] = e2[l], r.eigenvalues[3] = e3[l];
        r.weight = W[l];
        r.flags = 0;
        for (int k = 0; k < 9; ++k) r.covariance[k] = K[k][l];
        r.covariance[9] = B[0][l] + m0[l] - r.translation.x;  // bbar - t = s R abar
        r.covariance[10] = B[1][l] + m0[l] - r.translation.y;
        r.covariance[11] = B[2][l] + m0[l] - r.translation.z;
    }
}

/// finishMean's fast path for the lanes of `n` (<= 4) mean problems (partials p, quaternion
/// counts): M = sum w q q^T, its largest eigenvector through topEigen4; lanes that leave it (no
/// quaternions, non-finite or weightless sums, a close eigenvalue pair or tie, w = 0) are marked
/// in `slow`.
QVK_INLINE void mean4(const float* const p[4], const std::uint32_t count[4], int n, MeanResult* const out[4],
                      bool slow[4]) {
    v4d W, m[10];
    v4l bad = {0, 0, 0, 0};
    for (int l = 0; l < 4; ++l) {
        const int k = l < n ? l : 0;  // pad with the first problem: same arithmetic, result dropped
        const float* g = p[k];
        W[l] = g[0];
        for (int j = 0; j < 10; ++j) m[j][l] = g[1 + j];
        bad[l] = count[k] == 0 ? -1 : 0;
    }
    v4d z = W * 0.0;
    for (int j = 0; j < 10; ++j) z += m[j] * 0.0;
    bad |= ~(z == 0.0) | ~(W > 0.0);
    // M (xx xy xz xw yy yz yw zz zw ww), shifted to trace zero: B = M - mean I.
    const int at[4][4] = {{0, 1, 2, 3}, {1, 4, 5, 6}, {2, 5, 7, 8}, {3, 6, 8, 9}};
    const v4d mean = 0.25 * (m[0] + m[4] + m[7] + m[9]);
    v4d B[4][4];
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) B[i][j] = i == j ? m[at[i][j]] - mean : m[at[i][j]];
    // tr B^2 and tr B^3 over the upper triangle, in topEigenSym4's order.
    v4d t2 = splat(0.0), t3 = splat(0.0);
    for (int i = 0; i < 4; ++i)
        for (int j = i; j < 4; ++j) {
            const double f = i == j ? 1.0 : 2.0;
            const v4d b2ij = B[i][0] * B[0][j] + B[i][1] * B[1][j] + B[i][2] * B[2][j] + B[i][3] * B[3][j];
            t2 += f * B[i][j] * B[i][j];
            t3 += f * b2ij * B[i][j];
        }
    v4d mu, nu, e2, e3, v[4];
    topEigen4(B, t2, t3, W - mean, bad, mu, nu, e2, e3, v);
    const v4d e0 = mu + mean, e1 = nu + mean;
    // finishMean: the gap decides uniqueness (a tie goes to the scalar path's tie-break).
    bad |= ~(e0 - e1 > kAlignDegenerateGap * W);
    v4d qx, qy, qz, qw;
    unitCanonical4(v, bad, qx, qy, qz, qw);
    for (int l = 0; l < n; ++l) {
        slow[l] = bad[l] != 0;
        if (slow[l]) continue;
        MeanResult& r = *out[l];
        r.q = {qx[l], qy[l], qz[l], qw[l]};
        r.eigenvalues[0] = e0[l], r.eigenvalues[1] = e1[l], r.eigenvalues[2] = e2[l] + mean[l],
        r.eigenvalues[3] = e3[l] + mean[l];
        r.weight = W[l];
        r.flags = 0;
    }
}

void mean4Baseline(const float* const p[4], const std::uint32_t count[4], int n, MeanResult* const out[4],
                   bool slow[4]) {
    mean4(p, count, n, out, slow);
}
#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target("avx2"))) void mean4Avx2(const float* const p[4], const std::uint32_t count[4], int n,
                                               MeanResult* const out[4], bool slow[4]) {
    mean4(p, count, n, out, slow);
}
#endif

using Finish4 = void (*)(const float* const[4], const Vec3d[2][4], int, bool, AlignResult* const[4], bool[4]);

void finish4Baseline(const float* const p[4], const Vec3d o[2][4], int n, bool fitScale, AlignResult* const out[4],
                     bool slow[4]) {
    finish4(p, o, n, fitScale, out, slow);
}

#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target("avx2"))) void finish4Avx2(const float* const p[4], const Vec3d o[2][4], int n, bool fitScale,
                                                 AlignResult* const out[4], bool slow[4]) {
    finish4(p, o, n, fitScale, out, slow);
}
#endif

/// The build for this CPU (AVX2 where it has it), or the one `isa` asks for.
Finish4 pick(int isa) {
#if defined(__x86_64__) && defined(__GNUC__)
    static const bool avx2 = __builtin_cpu_supports("avx2");
    if (isa == 1 || (isa < 0 && avx2)) return avx2 ? finish4Avx2 : finish4Baseline;
#endif
    (void)isa;
    return finish4Baseline;
}

#undef QVK_INLINE

}  // namespace

bool finishAlignGroupsHasAvx2() {
#if defined(__x86_64__) && defined(__GNUC__)
    return __builtin_cpu_supports("avx2");
#else
    return false;
#endif
}

void finishMeanGroups(const float* partials, const std::uint32_t* offsets, std::size_t count, MeanResult* out,
                      int isa) {
    auto lanes = mean4Baseline;
#if defined(__x86_64__) && defined(__GNUC__)
    static const bool avx2 = __builtin_cpu_supports("avx2");
    if (avx2 && isa != 0) lanes = mean4Avx2;
#endif
    for (std::size_t i = 0; i < count; i += 4) {
        const int n = int(std::min<std::size_t>(4, count - i));
        const float* p[4];
        std::uint32_t c[4];
        MeanResult* o[4];
        for (int l = 0; l < 4; ++l) {
            const std::size_t g = i + std::size_t(l < n ? l : 0);
            p[l] = partials + g * kMeanPartialFloats;
            c[l] = offsets[g + 1] - offsets[g];
            o[l] = out + g;
        }
        bool slow[4] = {false, false, false, false};
        lanes(p, c, n, o, slow);
        for (int l = 0; l < n; ++l)
            if (slow[l]) {
                MeanSums s;
                s.addPartial(p[l]);
                *o[l] = finishMean(s, c[l], true);
            }
    }
}

void finishAlignGroups(const float* partials, std::size_t count, bool fitScale, AlignResult* out, int isa,
                       const GroupOrigins* origins) {
    const Finish4 lanes = pick(isa);
    for (std::size_t i = 0; i < count; i += 4) {
        const int n = int(std::min<std::size_t>(4, count - i));
        const float* p[4];
        AlignResult* o[4];
        Vec3d org[2][4] = {};
        for (int l = 0; l < 4; ++l) {
            const std::size_t g = i + std::size_t(l < n ? l : 0);
            p[l] = partials + g * kHornGroupPartialFloats;
            o[l] = out + g;
            if (origins) org[0][l] = origins->originA(g), org[1][l] = origins->originB(g);
        }
        bool slow[4] = {false, false, false, false};
        lanes(p, org, n, fitScale, o, slow);
        for (int l = 0; l < n; ++l) {
            if (slow[l]) {
                int distinct = 0;
                const HornSums s = groupSums(p[l], distinct, org[0][l], org[1][l]);
                *o[l] = finishAlign(s, fitScale, distinct < 3, true);
            }
            // The centring cancelled too much (raw: the block sums before centring, see
            // kHornGroupPartialFloats): float32 kept too few digits of the spread.
            const float* g = p[l];
            const double centred = std::max(0.0, double(g[2])) + std::max(0.0, double(g[3]));
            if (!(o[l]->flags & (kAlignNonFinite | kAlignBadWeight)) && !(double(g[7]) <= kMaxCancellation * centred))
                o[l]->flags |= kAlignImprecise;
        }
    }
}

}  // namespace quatvk::solve
