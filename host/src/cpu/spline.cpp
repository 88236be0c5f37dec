// Rotation splines (quatvk/tracks.hpp): scipy 1.10's RotationSpline reimplemented in double, per
// track: rotation vectors between consecutive keys, the angular rates at interior keys from a
// block-tridiagonal system (3x3 blocks, solved by block elimination; the system is block
// diagonally dominant) with the nonlinear acceleration term iterated, then a cubic per segment.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>

#include "common/checks.hpp"
#include "cpu/detail.hpp"
#include "ops/slerp_internal.hpp"
#include "quatvk/tracks.hpp"

namespace quatvk::cpu {

using namespace detail;

namespace {

using M3 = std::array<double, 9>;  // row-major

Vec3d add(const Vec3d& a, const Vec3d& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
Vec3d sub(const Vec3d& a, const Vec3d& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
Vec3d mulS(const Vec3d& a, double s) { return {a.x * s, a.y * s, a.z * s}; }
double dot3(const Vec3d& a, const Vec3d& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
double norm3(const Vec3d& a) { return std::sqrt(dot3(a, a)); }
Vec3d cross(const Vec3d& a, const Vec3d& b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

Vec3d mv(const M3& m, const Vec3d& v) {
    return {m[0] * v.x + m[1] * v.y + m[2] * v.z, m[3] * v.x + m[4] * v.y + m[5] * v.z,
            m[6] * v.x + m[7] * v.y + m[8] * v.z};
}
M3 mm(const M3& a, const M3& b) {
    M3 r{};
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) r[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
    return r;
}
M3 msub(const M3& a, const M3& b) {
    M3 r;
    for (int i = 0; i < 9; ++i) r[i] = a[i] - b[i];
    return r;
}
M3 mscale(const M3& a, double s) {
    M3 r;
    for (int i = 0; i < 9; ++i) r[i] = a[i] * s;
    return r;
}
M3 inverse(const M3& m) {
    const double c0 = m[4] * m[8] - m[5] * m[7], c1 = m[5] * m[6] - m[3] * m[8], c2 = m[3] * m[7] - m[4] * m[6];
    const double inv = 1.0 / (m[0] * c0 + m[1] * c1 + m[2] * c2);
    return {c0 * inv, (m[2] * m[7] - m[1] * m[8]) * inv, (m[1] * m[5] - m[2] * m[4]) * inv,
            c1 * inv, (m[0] * m[8] - m[2] * m[6]) * inv, (m[2] * m[3] - m[0] * m[5]) * inv,
            c2 * inv, (m[1] * m[6] - m[0] * m[7]) * inv, (m[0] * m[4] - m[1] * m[3]) * inv};
}

/// I + a [r]x + b [r]x^2.
M3 skewPoly(const Vec3d& r, double a, double b) {
    const M3 s{0, -r.z, r.y, r.z, 0, -r.x, -r.y, r.x, 0};
    const M3 s2 = mm(s, s);
    M3 m{1, 0, 0, 0, 1, 0, 0, 0, 1};
    for (int i = 0; i < 9; ++i) m[i] += a * s[i] + b * s2[i];
    return m;
}

/// d(rotvec)/dt from the angular rate (scipy's _angular_rate_to_rotvec_dot_matrix).
M3 rateToRotvecDot(const Vec3d& r) {
    const double n = norm3(r);
    const double k = n > 1e-4 ? (1 - 0.5 * n / std::tan(0.5 * n)) / (n * n) : 1.0 / 12 + n * n / 720;
    return skewPoly(r, 0.5, k);
}

/// The angular rate from d(rotvec)/dt (scipy's _rotvec_dot_to_angular_rate_matrix).
M3 rotvecDotToRate(const Vec3d& r) {
    const double n = norm3(r);
    double k1, k2;
    if (n > 1e-4) {
        k1 = (1 - std::cos(n)) / (n * n);
        k2 = (n - std::sin(n)) / (n * n * n);
    } else {
        k1 = 0.5 - n * n / 24;
        k2 = 1.0 / 6 - n * n / 120;
    }
    return skewPoly(r, -k1, k2);
}

/// The part of the angular acceleration quadratic in d(rotvec)/dt.
Vec3d accelNonlinear(const Vec3d& r, const Vec3d& rd) {
    const double n = norm3(r);
    const double dp = dot3(r, rd);
    const Vec3d cp = cross(r, rd), ccp = cross(r, cp), dccp = cross(rd, cp);
    double k1, k2, k3;
    if (n > 1e-4) {
        const double s = std::sin(n), c = std::cos(n), n2 = n * n;
        k1 = (-n * s - 2 * (c - 1)) / (n2 * n2);
        k2 = (-2 * n + 3 * s - n * c) / (n2 * n2 * n);
        k3 = (n - s) / (n2 * n);
    } else {
        k1 = 1.0 / 12 - n * n / 180;
        k2 = -1.0 / 60 + n * n / 12604;  // scipy 1.10's constant
        k3 = 1.0 / 6 - n * n / 120;
    }
    return add(mulS(add(mulS(cp, k1), mulS(ccp, k2)), dp), mulS(dccp, k3));
}

/// Rotation vector of a unit quaternion (angle in [0, pi]).
Vec3d toRotvec(Quatd q) {
    if (q.w < 0) q = scale(q, -1.0);
    const double s = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z);
    const double angle = 2 * std::atan2(s, q.w);
    const double f = s > 1e-12 ? angle / s : 2.0 / q.w;
    return {q.x * f, q.y * f, q.z * f};
}

Quatd fromRotvec(const Vec3d& r) {
    const double a = norm3(r);
    const double f = a > 1e-6 ? std::sin(0.5 * a) / a : 0.5 - a * a / 48;
    return {r.x * f, r.y * f, r.z * f, std::cos(0.5 * a)};
}

void fitTrack(const double* t, const Quatd* q, std::size_t n, Vec3d* coeff) {
    const std::size_t S = n - 1;
    std::vector<Vec3d> r(S), w(S), rd(S);
    std::vector<double> dt(S);
    for (std::size_t s = 0; s < S; ++s) {
        dt[s] = t[s + 1] - t[s];
        r[s] = toRotvec(mul(conj(q[s]), q[s + 1]));
        w[s] = mulS(r[s], 1 / dt[s]);
    }
    std::vector<Vec3d> rates;
    if (n == 2) {
        rd[0] = w[0];
        rates = w;
    } else {
        const Vec3d first = w[0];
        std::vector<M3> A(S), Ai(S);
        for (std::size_t s = 0; s < S; ++s) {
            A[s] = rateToRotvecDot(r[s]);
            Ai[s] = rotvecDotToRate(r[s]);
        }
        const std::size_t m = n - 2;  // unknowns: rates at the interior keys
        std::vector<Vec3d> b0(m);
        for (std::size_t i = 0; i < m; ++i)
            b0[i] = mulS(add(mulS(r[i], 1 / (dt[i] * dt[i])), mulS(r[i + 1], 1 / (dt[i + 1] * dt[i + 1]))), 6.0);
        b0[0] = sub(b0[0], mulS(mv(Ai[0], first), 2 / dt[0]));
        b0[m - 1] = sub(b0[m - 1], mulS(mv(A[S - 1], w[S - 1]), 2 / dt[S - 1]));
        // Block elimination of [L_i D_i U_i]: D_i = 4 (1/dt_i + 1/dt_{i+1}) I, U_i = 2 A_{i+1} / dt_{i+1},
        // L_i = 2 Ai_i / dt_i. The matrix does not change between iterations: factor once.
        std::vector<M3> Cp(m), Dinv(m);
        const M3 I{1, 0, 0, 0, 1, 0, 0, 0, 1};
        for (std::size_t i = 0; i < m; ++i) {
            M3 D = mscale(I, 4 * (1 / dt[i] + 1 / dt[i + 1]));
            if (i > 0) D = msub(D, mm(mscale(Ai[i], 2 / dt[i]), Cp[i - 1]));
            Dinv[i] = inverse(D);
            if (i + 1 < m) Cp[i] = mm(Dinv[i], mscale(A[i + 1], 2 / dt[i + 1]));
        }
        std::vector<Vec3d> dp(m), x(m);
        for (int iter = 0; iter < 10; ++iter) {
            for (std::size_t i = 0; i < m; ++i) {
                const Vec3d rdi = mv(A[i], w[i]);
                Vec3d b = sub(b0[i], accelNonlinear(r[i], rdi));
                if (i > 0) b = sub(b, mv(mscale(Ai[i], 2 / dt[i]), dp[i - 1]));
                dp[i] = mv(Dinv[i], b);
            }
            x[m - 1] = dp[m - 1];
            for (std::size_t i = m - 1; i-- > 0;) x[i] = sub(dp[i], mv(Cp[i], x[i + 1]));
            bool done = true;
            for (std::size_t i = 0; i < m; ++i) {
                const double d[3] = {x[i].x - w[i].x, x[i].y - w[i].y, x[i].z - w[i].z};
                const double v[3] = {x[i].x, x[i].y, x[i].z};
                for (int c = 0; c < 3; ++c) done = done && std::fabs(d[c]) < 1e-9 * (1 + std::fabs(v[c]));
                w[i] = x[i];
            }
            if (done) break;
        }
        for (std::size_t s = 0; s < S; ++s) rd[s] = mv(A[s], w[s]);
        rates.resize(S);
        rates[0] = first;
        for (std::size_t s = 1; s < S; ++s) rates[s] = w[s - 1];
    }
    for (std::size_t s = 0; s < S; ++s) {
        const double h = dt[s];
        coeff[3 * s] = mulS(add(add(mulS(r[s], -2), mulS(rates[s], h)), mulS(rd[s], h)), 1 / (h * h * h));
        coeff[3 * s + 1] = mulS(sub(sub(mulS(r[s], 3), mulS(rates[s], 2 * h)), mulS(rd[s], h)), 1 / (h * h));
        coeff[3 * s + 2] = rates[s];
    }
}

}  // namespace

template <class T> RotationSplines fitRotationSplines(const KeyframeTracksT<T>& tracks) {
    const std::size_t nk = tracks.keys.size();
    std::vector<std::uint32_t> noQueries(tracks.keyOffsets.size(), 0);
    quatvk::detail::checkTracks("fitRotationSplines", tracks, noQueries, 0, 0);
    RotationSplines s;
    const std::size_t nt = tracks.tracks();
    s.keyOffsets.assign(tracks.keyOffsets.begin(), tracks.keyOffsets.end());
    s.times.assign(tracks.times.begin(), tracks.times.end());
    s.keys.resize(nk);
    for (std::size_t k = 0; k < nk; ++k) s.keys[k] = normalized(load(tracks.keys[k]));
    s.coeffs.resize(3 * (nk - nt));
    for (std::size_t j = 0; j < nt; ++j) {
        const std::size_t k0 = s.keyOffsets[j], n = s.keyOffsets[j + 1] - k0;
        if (n < 2)
            throw InvalidArgument("quatvk::fitRotationSplines: track " + std::to_string(j) +
                                  " has one key; a rotation spline needs at least two");
        // The cubic's coefficients are per s^3, s^2, s (c3 ~ angle / dt^3): beyond these spacings they
        // overflow or underflow in double, and the spline no longer passes through its keys.
        for (std::size_t k = k0; k + 1 < k0 + n; ++k) {
            const double dt = s.times[k + 1] - s.times[k];
            if (!(dt >= quatvk::detail::kSplineMinSpacing && dt <= quatvk::detail::kSplineMaxSpacing)) {
                char b[300];
                std::snprintf(b, sizeof b,
                              "quatvk::fitRotationSplines: track %zu: keys %zu and %zu are %.9g s apart; a rotation "
                              "spline needs key spacings from %g to %g s (its cubic is per s^3: beyond, double "
                              "overflows or underflows)",
                              j, k, k + 1, dt, quatvk::detail::kSplineMinSpacing, quatvk::detail::kSplineMaxSpacing);
                throw InvalidArgument(b);
            }
        }
        fitTrack(&s.times[k0], &s.keys[k0], n, &s.coeffs[3 * (k0 - j)]);
    }
    return s;
}

template RotationSplines fitRotationSplines<float>(const KeyframeTracksT<float>&);
template RotationSplines fitRotationSplines<double>(const KeyframeTracksT<double>&);

void sampleRotationSplines(const RotationSplines& s, std::span<const std::uint32_t> qoff, std::span<const double> qt,
                           std::span<Quatd> out, std::span<Vec3d> rates, std::span<Vec3d> accel, Extrapolate ex) {
    const std::size_t nt = s.tracks(), m = qt.size();
    const char* op = "sampleRotationSplines";
    if (qoff.size() != nt + 1 || qoff.front() != 0 || qoff.back() != m)
        throw InvalidArgument(std::string("quatvk::") + op +
                              ": queryOffsets needs tracks + 1 entries from 0 to the number of queries");
    if (out.size() != m || (!rates.empty() && rates.size() != m) || (!accel.empty() && accel.size() != m))
        throw InvalidArgument(std::string("quatvk::") + op +
                              ": out (and rates, accelerations where given) need one element per query");
    for (std::size_t j = 0; j < nt; ++j) {
        if (qoff[j + 1] < qoff[j])
            throw InvalidArgument(std::string("quatvk::") + op + ": queryOffsets decreases at track " +
                                  std::to_string(j));
        for (std::size_t g = qoff[j]; g < qoff[j + 1]; ++g) {
            quatvk::detail::checkSplineQuery(op, s, j, g, qt[g], ex);
            quatvk::detail::sampleSplineAt(s, j, qt[g], ex, out[g], rates.empty() ? nullptr : &rates[g],
                                           accel.empty() ? nullptr : &accel[g]);
        }
    }
}

}  // namespace quatvk::cpu

namespace quatvk::detail {

void checkSplineQuery(const char* op, const RotationSplines& s, std::size_t j, std::size_t g, double t,
                      Extrapolate ex) {
    const std::size_t k0 = s.keyOffsets[j], k1 = s.keyOffsets[j + 1];
    const bool outside = !(t >= s.times[k0] && t <= s.times[k1 - 1]);
    if (!outside) return;
    const KeyframeTracksd view{s.keyOffsets, s.times, s.keys};
    if (std::isnan(t) || ex == Extrapolate::error) throw trackRangeError(op, view, j, g, t);
    if (ex == Extrapolate::extend) {
        // extend's reach, the keyframe tracks' rule: |u| <= kSlerpMaxT end intervals (the cubic grows
        // like u^3; beyond, its double evaluation keeps no accuracy, and at ~1e100 it overflows).
        const double u = extendFraction(s.times, k0, k1, t);
        if (beyondExtend(u)) throw trackRangeError(op, view, j, g, t, u);
    }
}

void sampleSplineAt(const RotationSplines& s, std::size_t j, double t, Extrapolate ex, Quatd& q, Vec3d* rate,
                    Vec3d* acc) {
    using namespace quatvk::cpu;
    using namespace quatvk::cpu::detail;
    const std::size_t k0 = s.keyOffsets[j], k1 = s.keyOffsets[j + 1];
    const double ta = s.times[k0], tb = s.times[k1 - 1];
    const bool held = !(t >= ta && t <= tb) && ex == Extrapolate::clamp;
    if (held) t = std::clamp(t, ta, tb);
    // scipy: searchsorted(times, t, 'right') - 1, clipped to the segments.
    auto first = s.times.begin() + std::ptrdiff_t(k0), last = s.times.begin() + std::ptrdiff_t(k1);
    std::size_t i = std::size_t(std::upper_bound(first, last, t) - s.times.begin());
    i = std::clamp<std::size_t>(i > 0 ? i - 1 : 0, k0, k1 - 2);
    const Vec3d* c = &s.coeffs[3 * (i - j)];
    const double tau = t - s.times[i];
    const Vec3d r = mulS(add(mulS(add(mulS(c[0], tau), c[1]), tau), c[2]), tau);
    q = mul(s.keys[i], fromRotvec(r));
    if (!rate && !acc) return;
    const Vec3d rd = add(mulS(add(mulS(c[0], 3 * tau), mulS(c[1], 2)), tau), c[2]);
    const M3 Ti = rotvecDotToRate(r);
    if (rate) *rate = held ? Vec3d{0, 0, 0} : mv(Ti, rd);
    if (acc) {
        const Vec3d rdd = add(mulS(c[0], 6 * tau), mulS(c[1], 2));
        *acc = held ? Vec3d{0, 0, 0} : add(mv(Ti, rdd), accelNonlinear(r, rd));
    }
}

}  // namespace quatvk::detail
