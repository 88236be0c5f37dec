// The robust alignment bench case align_irls: groups of 16 points with a quarter of gross outliers,
// 10 IRLS iterations (Cauchy loss, fixed threshold); baseline a one-thread Eigen loop doing the same.
#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <cmath>
#include <memory>
#include <optional>

#include "lib/cases.hpp"
#include "quatvk/align_robust.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/tolerances.hpp"

namespace quatvk::bench {
namespace {

constexpr int kIterations = 10;
constexpr double kThreshold = 0.05;

RobustOptions irlsOptions() {
    RobustOptions o;
    o.loss = RobustLoss::cauchy;
    o.threshold = kThreshold;
    o.maxIterations = kIterations;
    return o;
}

/// One group's IRLS in Eigen: the weighted Umeyama fit (centred weighted cross-covariance, SVD),
/// kIterations times with Cauchy weights of the residuals.
double eigenIrls(const Vec3* a, const Vec3* b, std::size_t n) {
    Eigen::Map<const Eigen::Matrix<float, 3, Eigen::Dynamic>> Af(&a[0].x, 3, Eigen::Index(n)),
        Bf(&b[0].x, 3, Eigen::Index(n));
    const Eigen::Matrix3Xd A = Af.cast<double>(), B = Bf.cast<double>();
    Eigen::VectorXd w = Eigen::VectorXd::Ones(Eigen::Index(n));
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    for (int it = 0; it <= kIterations; ++it) {
        const double W = w.sum();
        const Eigen::Vector3d ca = A * w / W, cb = B * w / W;
        const Eigen::Matrix3d S = (B.colwise() - cb) * w.asDiagonal() * (A.colwise() - ca).transpose();
        Eigen::JacobiSVD<Eigen::Matrix3d> svd(S, Eigen::ComputeFullU | Eigen::ComputeFullV);
        Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
        if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1;
        R = svd.matrixU() * D * svd.matrixV().transpose();
        t = cb - R * ca;
        const Eigen::ArrayXd r = ((B - ((R * A).colwise() + t)).colwise().norm()).array() / kThreshold;
        w = (1.0 / (1.0 + r * r)).matrix();
    }
    return R(0, 1) + t.x();
}

}  // namespace

const std::vector<std::string>& alignIrlsOps() {
    static const std::vector<std::string> ops = {"align_irls"};
    return ops;
}

bool alignIrlsCase(const std::string& op, Context& ctx, std::size_t n, Case& out) {
    if (op != "align_irls") return false;
    struct Dt {
        std::vector<Vec3> a, b;
        std::vector<std::uint32_t> off{0};
        std::vector<AlignResult> g, c;
    };
    auto d = std::make_shared<Dt>();
    Dt* p = d.get();
    Rng r{31};
    for (std::size_t k = 0; k < n; ++k) {
        Quatd q = unitd(r);
        Mat3d R;
        cpu::toMatrix<double>(std::span<const Quatd>(&q, 1), std::span<Mat3d>(&R, 1));
        for (int i = 0; i < 16; ++i) {
            const Vec3 a{float(r.s()), float(r.s()), float(r.s())};
            double v[3];
            for (int j = 0; j < 3; ++j) v[j] = R(j, 0) * a.x + R(j, 1) * a.y + R(j, 2) * a.z + 0.005 * r.s();
            if (i % 4 == 1) v[0] += 5 + 5 * r.s(), v[1] -= 5 * r.s();  // a quarter of gross outliers
            p->a.push_back(a);
            p->b.push_back({float(v[0] + 1), float(v[1] - 2), float(v[2] + 0.5)});
        }
        p->off.push_back(std::uint32_t(p->a.size()));
    }
    p->g.resize(n), p->c.resize(n);
    Case c;
    c.keep = d;
    c.items = double(n);
    c.bytes = 24.0 * 16 * double(n);
    c.gpu = [p, &ctx] { gpu::alignGroupsRobust(ctx, p->a, p->b, p->off, p->g, {}, {}, irlsOptions()); };
    c.gpuE2e = c.gpu;
    c.check = [p, g = c.gpu] {
        g();
        cpu::alignGroupsRobust<float>(p->a, p->b, p->off, p->c, {}, {}, irlsOptions());
        // the GPU's IRLS stops at 1e-6 rad of change (quatvk/align_robust.hpp)
        CheckResult w{0, 10 * kAlignRotationTol, "rotation angle vs the CPU reference's IRLS (rad)"};
        for (std::size_t k = 0; k < p->c.size(); ++k) {
            if (p->c[k].flags != p->g[k].flags) w.worst = INFINITY;
            else if (p->c[k].flags == 0) {
                const double e = angle(p->g[k].q, p->c[k].q);
                w.worst = std::isnan(e) ? INFINITY : std::max(w.worst, e);
            }
        }
        return w;
    };
    c.baselines.push_back(
        {"cpu_ref", [p] { cpu::alignGroupsRobust<float>(p->a, p->b, p->off, p->c, {}, {}, irlsOptions()); }});
    c.baselines.push_back({"eigen", [p] {
                               for (std::size_t k = 0; k + 1 < p->off.size(); ++k)
                                   gSink = gSink + eigenIrls(&p->a[p->off[k]], &p->b[p->off[k]], 16);
                           }});
    out = std::move(c);
    return true;
}

}  // namespace quatvk::bench
