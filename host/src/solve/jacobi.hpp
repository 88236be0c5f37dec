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

}  // namespace quatvk::solve
