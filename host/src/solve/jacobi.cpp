// Cyclic Jacobi for a symmetric 4x4 (see jacobi.hpp). Each rotation zeroes one off-diagonal
// entry a_pq with the angle from theta = (a_qq - a_pp) / (2 a_pq), taking the smaller root
// t = tan(angle) so that |angle| <= pi/4 (the form that converges quadratically and keeps the
// accumulated rotation orthogonal to rounding).
#include "solve/jacobi.hpp"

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
                double t = std::fabs(theta) > 1e150 ? 0.5 / theta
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

}  // namespace quatvk::solve
