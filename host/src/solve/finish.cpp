// Host finish of Horn's method and of Markley's mean (see finish.hpp), in double.
#include "solve/finish.hpp"

#include <limits>
#include <string>

#include "quatvk/errors.hpp"

#include "cpu/detail.hpp"
#include "quatvk/cpu.hpp"
#include "solve/covariance.hpp"
#include "solve/jacobi.hpp"

namespace quatvk::solve {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool allFinite(const double* v, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i)
        if (!std::isfinite(v[i])) return false;
    return true;
}

/// The unit vector of the top eigenspace (eigenvalues within tol of the largest) closest to
/// `ref`: the normalised projection of ref onto it; the top eigenvector where ref is (nearly)
/// orthogonal to that space.
Quatd closestInTopSpace(const SymEigen4& e, double tol, const double ref[4]) {
    double p[4] = {0, 0, 0, 0};
    double refNorm = std::sqrt(ref[0] * ref[0] + ref[1] * ref[1] + ref[2] * ref[2] + ref[3] * ref[3]);
    for (int k = 0; k < 4; ++k) {
        if (!(e.values[0] - e.values[k] <= tol)) continue;
        double d = 0;
        for (int i = 0; i < 4; ++i) d += e.vectors[k][i] * ref[i];
        for (int i = 0; i < 4; ++i) p[i] += d * e.vectors[k][i];
    }
    double n = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2] + p[3] * p[3]);
    if (!(n > 1e-9 * refNorm)) return {e.vectors[0][0], e.vectors[0][1], e.vectors[0][2], e.vectors[0][3]};
    return {p[0] / n, p[1] / n, p[2] / n, p[3] / n};
}

Quatd unitCanonical(Quatd q) { return cpu::detail::canonical(cpu::detail::normalized(q)); }

/// eigenSym4, or the fast path where it applies (its eigenvector as vectors[0]); traces: as
/// topEigenSym4 takes them, where the caller knows them.
SymEigen4 eigen(const double a[16], double upper, bool fast, const Traces* traces = nullptr) {
    SymEigen4 e;  // not value-initialised: a memset of 168 bytes per call shows in the batched finish
    if (fast && (traces ? topEigenSym4(a, upper, e.values, e.vectors[0], *traces)
                        : topEigenSym4(a, upper, e.values, e.vectors[0]))) {
        e.sweeps = -1;
        return e;
    }
    return eigenSym4(a);
}

}  // namespace

AlignResult finishAlign(const HornSums& s, bool fitScale, bool fewPoints, bool fast) {
    AlignResult r;
    r.weight = s.w;
    if (fewPoints) r.flags |= kAlignFewPoints | kAlignDegenerate;
    // x * 0 is 0 for finite x and NaN for inf or NaN: one test for all 23 numbers.
    double z = s.w * 0.0 + s.saa * 0.0 + s.sbb * 0.0 + s.shiftA.x * 0.0 + s.shiftA.y * 0.0 + s.shiftA.z * 0.0 +
               s.shiftB.x * 0.0 + s.shiftB.y * 0.0 + s.shiftB.z * 0.0;
    for (int k = 0; k < 3; ++k) z += s.sa[k] * 0.0 + s.sb[k] * 0.0;
    for (int k = 0; k < 9; ++k) z += s.sab[k] * 0.0;
    bool finite = z == 0.0;
    if (!finite) {
        r.flags |= kAlignNonFinite;
        r.rmsd = kNaN;
        for (double& e : r.eigenvalues) e = kNaN;
        prepareCovariance(s, r);
        return r;
    }
    if (!(s.w > 0)) {
        r.flags |= kAlignBadWeight;
        prepareCovariance(s, r);
        return r;
    }
    const double W = s.w;
    const double ma[3] = {s.sa[0] / W, s.sa[1] / W, s.sa[2] / W};
    const double mb[3] = {s.sb[0] / W, s.sb[1] / W, s.sb[2] / W};
    const Vec3d abar{s.shiftA.x + ma[0], s.shiftA.y + ma[1], s.shiftA.z + ma[2]};
    const Vec3d bbar{s.shiftB.x + mb[0], s.shiftB.y + mb[1], s.shiftB.z + mb[2]};
    // Centred cross-covariance S = sum w (a - abar)(b - bbar)^T and spreads.
    double S[9];
    for (int k = 0; k < 3; ++k)
        for (int l = 0; l < 3; ++l) S[3 * k + l] = s.sab[3 * k + l] - W * ma[k] * mb[l];
    double Saa = std::max(0.0, s.saa - W * (ma[0] * ma[0] + ma[1] * ma[1] + ma[2] * ma[2]));
    double Sbb = std::max(0.0, s.sbb - W * (mb[0] * mb[0] + mb[1] * mb[1] + mb[2] * mb[2]));
    // Zero spread: nothing left after centring but the rounding of the centroid.
    auto zeroSpread = [W](double spread, const Vec3d& c) {
        return !(spread > 1e-20 * W * (c.x * c.x + c.y * c.y + c.z * c.z));
    };
    const bool zeroA = zeroSpread(Saa, abar), zeroB = zeroSpread(Sbb, bbar);

    // Horn's matrix in (x, y, z, w) order: q^T N q = sum w (b - bbar) . R(q) (a - abar).
    const double Sxx = S[0], Sxy = S[1], Sxz = S[2], Syx = S[3], Syy = S[4], Syz = S[5], Szx = S[6], Szy = S[7],
                 Szz = S[8];
    const double N[16] = {
        Sxx - Syy - Szz, Sxy + Syx, Szx + Sxz, Syz - Szy,       Sxy + Syx,        -Sxx + Syy - Szz,
        Syz + Szy,       Szx - Sxz, Szx + Sxz, Syz + Szy,       -Sxx - Syy + Szz, Sxy - Syx,
        Syz - Szy,       Szx - Sxz, Sxy - Syx, Sxx + Syy + Szz,
    };
    // Every eigenvalue of N is at most (Saa + Sbb) / 2 (the rmsd formula is never negative).
    // N is traceless, tr N^2 = 4 |S|^2, tr N^3 = 24 det S: the fast path's traces for 3x3 work.
    const double detS = Sxx * (Syy * Szz - Syz * Szy) - Sxy * (Syx * Szz - Syz * Szx) + Sxz * (Syx * Szy - Syy * Szx);
    double s2 = 0;
    for (double v : S) s2 += v * v;
    const Traces traces{0.0, 4 * s2, 24 * detS};
    SymEigen4 e = eigen(N, 0.5 * (Saa + Sbb), fast, &traces);
    for (int k = 0; k < 4; ++k) r.eigenvalues[k] = e.values[k];
    const double tol = kAlignDegenerateGap * std::sqrt(Saa * Sbb);
    bool degenerate = zeroA || zeroB || !(e.values[0] - e.values[1] > tol);
    if (degenerate && e.sweeps < 0) e = eigenSym4(N);  // the tie-break needs every eigenvector
    Quatd q{e.vectors[0][0], e.vectors[0][1], e.vectors[0][2], e.vectors[0][3]};
    if (zeroA || zeroB) {
        q = Quatd::identity();  // nothing to rotate (or nothing to rotate onto)
    } else if (degenerate) {
        const double identity[4] = {0, 0, 0, 1};
        q = closestInTopSpace(e, tol, identity);
    }
    q = unitCanonical(q);
    if (degenerate) r.flags |= kAlignDegenerate;
    // lambda = q^T N q (the largest eigenvalue, or its value at the tie-broken q).
    const double qv[4] = {q.x, q.y, q.z, q.w};
    double lambda = 0;
    for (int i = 0; i < 4; ++i) {
        lambda += qv[i] * N[5 * i] * qv[i];
        for (int j = i + 1; j < 4; ++j) lambda += 2 * qv[i] * N[4 * i + j] * qv[j];
    }

    r.q = q;
    r.matrix = cpu::detail::quatToMatrix(q);
    double sc = 1;
    if (fitScale && !zeroA) sc = std::max(lambda, 0.0) / Saa;
    r.scale = sc;
    Vec3d ra = cpu::detail::rotateUnit(q, abar);
    r.translation = {bbar.x - sc * ra.x, bbar.y - sc * ra.y, bbar.z - sc * ra.z};
    double ms = (Sbb - 2 * sc * lambda + sc * sc * Saa) / W;
    r.rmsd = std::sqrt(std::max(ms, 0.0));
    prepareCovariance(s, r);
    return r;
}

MeanResult finishMean(const MeanSums& s, std::size_t count, bool fast) {
    MeanResult r;
    r.weight = s.w;
    if (count == 0) r.flags |= kAlignFewPoints;
    if (!(std::isfinite(s.w) && allFinite(s.m, 10))) {
        r.flags |= kAlignNonFinite;
        for (double& e : r.eigenvalues) e = kNaN;
        return r;
    }
    if (!(s.w > 0)) {
        r.flags |= kAlignBadWeight;
        return r;
    }
    const double* m = s.m;  // xx xy xz xw yy yz yw zz zw ww
    const double M[16] = {m[0], m[1], m[2], m[3], m[1], m[4], m[5], m[6],
                          m[2], m[5], m[7], m[8], m[3], m[6], m[8], m[9]};
    SymEigen4 e = eigen(M, s.w, fast);  // M is positive semi-definite: trace bounds every eigenvalue
    for (int k = 0; k < 4; ++k) r.eigenvalues[k] = e.values[k];
    const double tol = kAlignDegenerateGap * s.w;  // trace M = total weight
    Quatd q{e.vectors[0][0], e.vectors[0][1], e.vectors[0][2], e.vectors[0][3]};
    if (!(e.values[0] - e.values[1] > tol)) {
        r.flags |= kAlignDegenerate;
        if (e.sweeps < 0) e = eigenSym4(M);  // the tie-break needs every eigenvector
        const double identity[4] = {0, 0, 0, 1};
        q = closestInTopSpace(e, tol, identity);
    }
    r.q = unitCanonical(q);
    return r;
}

}  // namespace quatvk::solve
