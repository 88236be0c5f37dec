#include "quatvk/compare.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <span>

#include "cpu/detail.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/tolerances.hpp"

namespace quatvk::compare {
namespace {

constexpr double kPi = std::numbers::pi;
// NaN anywhere (result or reference) makes a measure NaN, which every caller counts as out of
// tolerance (std::max/min would drop it).
using cpu::detail::maxNan;
using cpu::detail::minNan;

double diff4(const Quat& a, const Quatd& b, double s) {
    return maxNan(maxNan(std::fabs(a.x - s * b.x), std::fabs(a.y - s * b.y)),
                  maxNan(std::fabs(a.z - s * b.z), std::fabs(a.w - s * b.w)));
}
double diff3(const Vec3& a, const Vec3d& b, double s) {
    return maxNan(maxNan(std::fabs(a.x - s * b.x), std::fabs(a.y - s * b.y)), std::fabs(a.z - s * b.z));
}
double angleDiff(double a, double b) {
    double d = std::fabs(a - b);
    return minNan(d, std::fabs(d - 2 * kPi));
}

}  // namespace

double quat(const Quat& got, const Quatd& ref, bool canonicalSign) {
    double e = diff4(got, ref, 1);
    if (canonicalSign && std::fabs(ref.w) <= kQuatTol) e = minNan(e, diff4(got, ref, -1));
    return e;
}

double matrix(const Mat3& got, const Mat3d& ref) {
    double e = 0;
    for (int k = 0; k < 9; ++k) e = maxNan(e, std::fabs(got.m[k] - ref.m[k]));
    return e;
}

double rotvec(const Vec3& got, const Vec3d& ref) {
    double e = diff3(got, ref, 1);
    double angle = std::sqrt(ref.x * ref.x + ref.y * ref.y + ref.z * ref.z);
    if (kPi - angle < kAntipodalEps) e = minNan(e, diff3(got, ref, -1));
    return e;
}

double axisAngle(const AxisAngle& got, const AxisAngled& ref) {
    auto d = [&](double s) {
        return maxNan(maxNan(std::fabs(got.x - s * ref.x), std::fabs(got.y - s * ref.y)),
                      maxNan(std::fabs(got.z - s * ref.z), std::fabs(got.angle - ref.angle)));
    };
    double e = d(1);
    if (kPi - ref.angle < kAntipodalEps) e = minNan(e, d(-1));
    return e;
}

double euler(const Vec3& got, bool gotGimbal, const Vec3d& ref, bool refGimbal, const EulerSeq& seq) {
    if (!gotGimbal && !refGimbal)
        return maxNan(maxNan(angleDiff(got.x, ref.x), angleDiff(got.y, ref.y)), angleDiff(got.z, ref.z));
    Vec3d a{got.x, got.y, got.z};
    Quatd r1, r2;
    cpu::fromEuler<double>(std::span(&a, 1), seq, std::span(&r1, 1));
    cpu::fromEuler<double>(std::span(&ref, 1), seq, std::span(&r2, 1));
    return rotationAngle(r1, r2);
}

double point(const Vec3& got, const Vec3d& ref) {
    double mag = maxNan(1.0, std::sqrt(ref.x * ref.x + ref.y * ref.y + ref.z * ref.z));
    return diff3(got, ref, 1) / mag;
}

double rotationAngle(const Quatd& a, const Quatd& b) {
    const double s = a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w < 0 ? -1 : 1;
    const double x[4] = {a.x, a.y, a.z, a.w}, y[4] = {b.x, b.y, b.z, b.w};
    double m = 0, p = 0;  // |a - s b|^2, |a + s b|^2
    for (int k = 0; k < 4; ++k) {
        m += (x[k] - s * y[k]) * (x[k] - s * y[k]);
        p += (x[k] + s * y[k]) * (x[k] + s * y[k]);
    }
    return 4 * std::atan2(std::sqrt(m), std::sqrt(p));
}

double alignAllowance(const double* eigenvalues) {
    if (!eigenvalues) return 1.0;
    // The gap relative to the matrix's norm max |lambda_i|: float32 sums perturb Horn's matrix in
    // proportion to its norm, and the eigenvector moves by about perturbation / gap. The norm is
    // lambda0 unless a reflection fits better than any rotation (swapped labels: |lambda3| > lambda0).
    double norm = 0;
    for (int k = 0; k < 4; ++k) norm = std::max(norm, std::fabs(eigenvalues[k]));
    const double relgap = (eigenvalues[0] - eigenvalues[1]) / std::max(norm, 1e-300);
    return std::max(1.0, kAlignWellConditionedGap / std::max(relgap, 1e-300));
}

double alignRotation(const Quatd& got, const Quatd& ref, const double* eigenvalues) {
    return rotationAngle(got, ref) / alignAllowance(eigenvalues);
}

double splineRate(const Vec3& got, const Vec3d& ref) {
    return diff3(got, ref, 1) / (kRateAbsTol + kRateRelTol * std::sqrt(ref.x * ref.x + ref.y * ref.y + ref.z * ref.z));
}

double splineAcceleration(const Vec3& got, const Vec3d& ref, const Vec3d& refRate) {
    const double scale = maxNan(std::sqrt(ref.x * ref.x + ref.y * ref.y + ref.z * ref.z),
                                refRate.x * refRate.x + refRate.y * refRate.y + refRate.z * refRate.z);
    return diff3(got, ref, 1) / (kRateAbsTol + kRateRelTol * scale);
}

}  // namespace quatvk::compare
