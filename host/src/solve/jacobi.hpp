// Symmetric 4x4 eigen solver (cyclic Jacobi, double), shared by Horn's absolute orientation, the
// mean of rotations and anything else that needs the eigenpairs of a small symmetric matrix.
// Internal: not installed, not part of the public API.
#pragma once

namespace quatvk::solve {

struct SymEigen4 {
    double values[4];      ///< eigenvalues, sorted descending (values[0] is the largest)
    double vectors[4][4];  ///< vectors[k]: the unit eigenvector of values[k]; the four are orthonormal
    int sweeps;            ///< Jacobi sweeps used (0 for a diagonal input)
};

/// Eigen decomposition of the symmetric matrix a (row-major, a[4*i + j]; only the upper triangle
/// is read). Cyclic Jacobi rotations until every off-diagonal entry is negligible next to the
/// diagonal (relative 1e-17, i.e. to double rounding) or 30 sweeps. Deterministic: the same input
/// gives bitwise the same output. Ties in the sort keep the lower index first. A non-finite input
/// gives non-finite values (the caller flags it).
SymEigen4 eigenSym4(const double a[16]);

/// The largest eigenpair and all four eigenvalues of the symmetric matrix a (row-major, upper
/// triangle read), for the many small problems of the batched paths: Newton's method on the
/// characteristic polynomial from `upper` (an upper bound of the largest eigenvalue, e.g. the
/// trace of a positive semi-definite matrix), the eigenvector from the adjugate of a - lambda I,
/// the other eigenvalues from the deflated polynomial. About 5x faster than eigenSym4; it
/// returns false (and the caller uses eigenSym4) unless the result is sound: a relative gap
/// lambda0 - lambda1 of at least 1e-3 of the largest |entry| of a - (tr a / 4) I, quick
/// convergence (a multiple root converges slowly and only to about eps^(1/m)), and a residual
/// |a v - lambda0 v| within 1e-12 of that entry. values[] descending, vector unit. Accuracy
/// (tests/jacobi_test.cpp): eigenvalues within about 1e-11 of the largest |entry| (the deflated
/// smaller ones lose a few digits), the eigenvector within about 1e-11 of Jacobi's.
bool topEigenSym4(const double a[16], double upper, double values[4], double vector[4]);

/// The traces topEigenSym4 needs, where the caller has them cheaper: for B = a - mean I,
/// mean = tr(a) / 4, t2 = tr(B^2), t3 = tr(B^3). Horn's matrix N of a 3x3 cross-covariance S is
/// traceless with tr N^2 = 4 |S|_F^2 and tr N^3 = 24 det S (tests/jacobi_test.cpp checks both).
struct Traces {
    double mean, t2, t3;
};
/// topEigenSym4 with the traces given (the same result up to their rounding).
bool topEigenSym4(const double a[16], double upper, double values[4], double vector[4], const Traces& traces);

}  // namespace quatvk::solve
