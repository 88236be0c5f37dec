#include "bvh_take.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <numbers>

#include "qmath.hpp"
#include "quatvk/compare.hpp"
#include "quatvk/cpu.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/slerp.hpp"
#include "quatvk/tolerances.hpp"

namespace quatvk::demo {

namespace {

double ms(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

/// Rest-pose height of the skeleton (file units): vertical (y) extent of joints and end sites.
double restHeight(const Bvh& b) {
    std::vector<Vec3d> p(b.joints.size());
    double lo = 0, hi = 0;
    for (std::size_t j = 0; j < b.joints.size(); ++j) {
        const auto& J = b.joints[j];
        p[j] = J.parent < 0 ? J.offset : vadd(p[std::size_t(J.parent)], J.offset);
        lo = std::min(lo, p[j].y), hi = std::max(hi, p[j].y);
        if (J.hasEnd) {
            double y = p[j].y + J.endOffset.y;
            lo = std::min(lo, y), hi = std::max(hi, y);
        }
    }
    return hi - lo;
}

}  // namespace

Take takeFromBvh(Context& ctx, const Bvh& bvh, const BvhTakeOptions& o) {
    if (o.performers < 1) throw InvalidArgument("a take needs at least one performer");
    const std::size_t J = bvh.joints.size();
    std::size_t F = bvh.frames;
    const double rate = 1 / bvh.frameTime;
    if (o.seconds > 0)
        F = std::size_t(std::min(double(F), std::floor(o.seconds * rate + 1e-9) + 1));  // in double: any rate
    double unit = o.metresPerUnit;
    std::string unitNote;
    if (!(unit > 0)) {
        double h = restHeight(bvh);
        if (!(h > 0)) throw InputError(bvh.source + ": the rest pose has no height; cannot guess the unit");
        unit = 1.75 / h;
        char b[200];
        std::snprintf(b, sizeof b,
                      "BVH units taken as %.4g m (rest-pose height %.4g units scaled to 1.75 m); Y-up turned to Z-up",
                      unit, h);
        unitNote = b;
    }

    Take take;
    take.source = bvh.source;
    take.performers = o.performers;
    take.frames = F;
    take.rate = rate;
    take.noise = o.noise;
    take.note = unitNote;
    take.forward = {0, 0, 1};  // BVH characters face +z
    if (bvh.extraFrames)
        take.note += "; " + std::to_string(bvh.extraFrames) + " frame line(s) after the " + std::to_string(bvh.frames) +
                     " declared in Frames: ignored";
    // Skeleton: one segment per joint; its bone: the longest child offset (or the End Site).
    Skeleton& sk = take.skeleton;
    for (std::size_t j = 0; j < J; ++j) {
        const auto& B = bvh.joints[j];
        sk.names.push_back(B.name);
        sk.parent.push_back(B.parent);
        sk.offset.push_back(vscale(B.offset, unit));
        sk.bone.push_back(B.hasEnd ? vscale(B.endOffset, unit) : Vec3d{0, 0, 0});
    }
    for (std::size_t j = 0; j < J; ++j)
        if (int p = sk.parent[j]; p >= 0 && vnorm(sk.offset[j]) > vnorm(sk.bone[std::size_t(p)]))
            sk.bone[std::size_t(p)] = sk.offset[j];
    for (std::size_t j = 0; j < J; ++j) sk.radius.push_back(std::clamp(0.3 * vnorm(sk.bone[j]), 0.03, 0.10));
    // the skeleton in the demo's world is the BVH's turned Y-up -> Z-up; offsets stay in the joint frames
    const Quatd up = qaxis(1, 0, 0, std::numbers::pi / 2);  // (x, y, z) -> (x, -z, y)

    {  // warm-up: the first dispatch of a pipeline compiles it; keep that out of the timings
        std::vector<Vec3> a(1, Vec3{0, 0, 0}), r(1);
        std::vector<Quat> q(1, Quat::identity()), out(1);
        gpu::fromEuler(ctx, a, EulerSeq::parse("ZXY"), out);
        gpu::multiply(ctx, q, q, out);
        gpu::rotate(ctx, q, a, r);
    }
    // ---- Euler channels -> local quaternions: one fromEuler per channel order -----------------------
    const double d2r = std::numbers::pi / 180;
    std::map<std::string, std::vector<std::size_t>> byOrder;
    for (std::size_t j = 0; j < J; ++j)
        if (!bvh.joints[j].rotationOrder().empty()) byOrder[bvh.joints[j].rotationOrder()].push_back(j);
    std::vector<Quat> local(J * F, Quat::identity());  // [j * F + f]
    std::vector<Quatd> localD(J * F, Quatd::identity());
    std::vector<Vec3d> trans(J * F);  // local translation (offset + position channels), metres
    StageRow row;
    row.name = "0 BVH -> poses";
    row.calls = "fromEuler, multiply, rotate";
    row.items = J * F;
    double errQ = 0, errP = 0, worst = 0;
    for (const auto& [order, joints] : byOrder) {
        EulerSeq seq = EulerSeq::parse(order);
        std::vector<Vec3> ang(joints.size() * F);
        std::vector<Vec3d> angD(ang.size());
        for (std::size_t k = 0; k < joints.size(); ++k) {
            const auto& B = bvh.joints[joints[k]];
            for (std::size_t f = 0; f < F; ++f) {
                double a[3] = {0, 0, 0};
                int n = 0;
                for (std::size_t c = 0; c < B.channels.size(); ++c) {
                    BvhChannel ch = B.channels[c];
                    if (ch == BvhChannel::Xrotation || ch == BvhChannel::Yrotation || ch == BvhChannel::Zrotation)
                        a[n++] = bvh.at(f, B.firstChannel + c) * d2r;
                }
                ang[k * F + f] = {float(a[0]), float(a[1]), float(a[2])};
                angD[k * F + f] = {double(ang[k * F + f].x), double(ang[k * F + f].y), double(ang[k * F + f].z)};
            }
        }
        std::vector<Quat> q(ang.size());
        std::vector<Quatd> qd(ang.size());
        auto t0 = std::chrono::steady_clock::now();
        gpu::fromEuler(ctx, ang, seq, q);
        row.gpuMs += ms(t0);
        row.deviceMs += ctx.lastDeviceTimeNs() / 1e6;
        t0 = std::chrono::steady_clock::now();
        cpu::fromEuler<double>(angD, seq, qd);
        row.cpuMs += ms(t0);
        for (std::size_t k = 0; k < joints.size(); ++k)
            for (std::size_t f = 0; f < F; ++f) {
                local[joints[k] * F + f] = q[k * F + f];
                localD[joints[k] * F + f] = qd[k * F + f];
            }
    }
    for (std::size_t j = 0; j < J; ++j) {
        const auto& B = bvh.joints[j];
        for (std::size_t f = 0; f < F; ++f) {
            Vec3d t = B.offset;
            for (std::size_t c = 0; c < B.channels.size(); ++c) {
                double v = bvh.at(f, B.firstChannel + c);
                if (B.channels[c] == BvhChannel::Xposition) t.x += v;
                if (B.channels[c] == BvhChannel::Yposition) t.y += v;
                if (B.channels[c] == BvhChannel::Zposition) t.z += v;
            }
            trans[j * F + f] = vscale(t, unit);
        }
    }

    // ---- forward kinematics, level by level: global = parent global * local; p = p_parent + R_parent t
    std::vector<int> depth = sk.depth();
    int maxDepth = *std::max_element(depth.begin(), depth.end());
    std::vector<Quat> global(J * F);
    std::vector<Vec3> pos(J * F);
    std::vector<Quatd> globalD(J * F);
    std::vector<Vec3d> posD(J * F);
    for (int d = 0; d <= maxDepth; ++d) {
        std::vector<std::size_t> at;
        for (std::size_t j = 0; j < J; ++j)
            if (depth[j] == d) at.push_back(j);
        const std::size_t n = at.size() * F;
        std::vector<Quat> a(n), b(n), out(n);
        std::vector<Quatd> ad(n), bd(n), outd(n);
        std::vector<Vec3> t(n), r(n);
        std::vector<Vec3d> td(n), rd(n);
        for (std::size_t k = 0; k < at.size(); ++k) {
            std::size_t j = at[k];
            for (std::size_t f = 0; f < F; ++f) {
                std::size_t i = k * F + f;
                if (d == 0) {
                    a[i] = toQf(up), ad[i] = up;
                } else {
                    std::size_t p = std::size_t(sk.parent[j]) * F + f;
                    a[i] = global[p], ad[i] = globalD[p];
                }
                b[i] = local[j * F + f], bd[i] = localD[j * F + f];
                t[i] = toVf(trans[j * F + f]), td[i] = trans[j * F + f];
            }
        }
        auto t0 = std::chrono::steady_clock::now();
        gpu::multiply(ctx, a, b, out);
        row.deviceMs += ctx.lastDeviceTimeNs() / 1e6;
        gpu::rotate(ctx, a, t, r);  // the parent's orientation (the world turn for roots) applied to the offset
        row.deviceMs += ctx.lastDeviceTimeNs() / 1e6;
        row.gpuMs += ms(t0);
        t0 = std::chrono::steady_clock::now();
        cpu::multiply<double>(ad, bd, outd);
        cpu::rotate<double>(ad, td, rd);
        row.cpuMs += ms(t0);
        for (std::size_t k = 0; k < at.size(); ++k) {
            std::size_t j = at[k];
            for (std::size_t f = 0; f < F; ++f) {
                std::size_t i = k * F + f, g = j * F + f;
                global[g] = out[i];
                globalD[g] = qnormalized(outd[i]);
                if (d == 0) {
                    pos[g] = r[i], posD[g] = rd[i];
                } else {
                    std::size_t p = std::size_t(sk.parent[j]) * F + f;
                    pos[g] = {pos[p].x + r[i].x, pos[p].y + r[i].y, pos[p].z + r[i].z};
                    posD[g] = vadd(posD[p], rd[i]);
                }
                // GPU vs CPU: errors grow with the depth (one multiply per level)
                double eq = compare::quat(global[g], globalD[g], false), ep = vnorm(vsub(toVd(pos[g]), posD[g]));
                double tolq = kQuatTol * (d + 1), tolp = kPointRelTol * std::max(1.0, vnorm(posD[g])) * (d + 1) * 2;
                errQ = std::max(errQ, eq), errP = std::max(errP, ep);
                worst = std::max({worst, eq / tolq, ep / tolp});
            }
        }
    }
    row.maxErrVsCpu = errQ;
    row.tolVsCpu = kQuatTol;
    row.worstCpuRatio = worst;
    row.errUnit = "component";
    row.ok = worst <= 1;
    char nb[300];
    std::snprintf(nb, sizeof nb,
                  "%zu joints x %zu frames at %.4g Hz, %zu channel order(s), %d levels; joint positions max err vs CPU "
                  "%.2g m%s%s",
                  J, F, rate, byOrder.size(), maxDepth + 1, errP, unitNote.empty() ? "" : "; ", unitNote.c_str());
    row.note = nb;
    if (!row.ok) row.note += "; OUT OF TOLERANCE vs the CPU reference";
    take.prepRows.push_back(row);

    // ---- truth (the double reference) per group, replicated over the performers ----------------------
    take.trueQ.resize(take.groups());
    take.trueT.resize(take.groups());
    for (std::size_t p = 0; p < o.performers; ++p)
        for (std::size_t f = 0; f < F; ++f)
            for (std::size_t j = 0; j < J; ++j) {
                std::size_t g = take.group(p, f, j);
                take.trueQ[g] = globalD[j * F + f];
                take.trueT[g] = posD[j * F + f];
            }
    // between frames the truth is the SLERP of the frames' global orientations
    auto frames = std::make_shared<std::vector<Quatd>>(globalD);
    take.truthAt = [frames, J, F, rate](std::size_t, double t, Quatd* out) {
        double x = std::clamp(t * rate, 0.0, double(F - 1));
        std::size_t k = std::min(std::size_t(x), F >= 2 ? F - 2 : 0);
        double u = F >= 2 ? x - double(k) : 0;
        for (std::size_t j = 0; j < J; ++j)
            out[j] = F >= 2 ? cpu::slerpOne((*frames)[j * F + k], (*frames)[j * F + k + 1], u) : (*frames)[j * F];
    };
    // stage 3 hints: knee, hip, shoulder of the left side under common names; the first's channel order
    for (const auto& names : {std::vector<const char*>{"LeftLeg", "LeftKnee", "LeftShin", "lknee"},
                              std::vector<const char*>{"LeftUpLeg", "LeftHip", "LeftThigh", "lfemur"},
                              std::vector<const char*>{"LeftArm", "LeftShoulder", "LeftUpArm", "lhumerus"}})
        for (const char* n : names)
            if (int s = sk.find(n); s > 0) {
                take.eulerSegments.push_back(s);
                break;
            }
    if (!take.eulerSegments.empty()) take.eulerSeq = bvh.joints[std::size_t(take.eulerSegments[0])].rotationOrder();
    if (take.eulerSeq.empty()) take.eulerSeq = "ZXY";
    placeMarkers(take, o.seed ^ 0xb5bull);
    return take;
}

}  // namespace quatvk::demo
