#include "skin_stage.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "pipeline.hpp"
#include "qmath.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/skin.hpp"
#include "quatvk/tolerances.hpp"

namespace quatvk::demo {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr std::uint32_t kNone = UINT32_MAX;

double distanceToSegment(const Vec3d& p, const Vec3d& a, const Vec3d& b) {
    const double l2 = vdot(b, b);
    const Vec3d d = vsub(p, a);
    if (!(l2 > 0)) return vnorm(d);
    const double t = std::clamp(vdot(d, b) / l2, 0.0, 1.0);
    return vnorm(vsub(d, vscale(b, t)));
}

Vec3d unit(const Vec3d& v) { return vscale(v, 1 / vnorm(v)); }

}  // namespace

SkinMesh buildSkinMesh(const Skeleton& sk, std::size_t around, double spacing) {
    const std::size_t S = sk.size(), M = std::max<std::size_t>(around, 3);
    SkinMesh m;
    m.bones = S;
    m.ringSize = M;
    m.restJoint.resize(S);
    m.jointRing.assign(S, kNone);
    m.radius.resize(S);
    for (std::size_t s = 0; s < S; ++s)
        m.restJoint[s] = sk.parent[s] < 0 ? Vec3d{0, 0, 0} : vadd(m.restJoint[std::size_t(sk.parent[s])], sk.offset[s]);
    std::vector<Vec3d> pts;  // double positions (weights), rounded into m.vertices
    std::vector<std::uint32_t> owner;
    const int capLevels = 3;
    m.segmentTriangles.push_back(0);
    for (std::size_t s = 0; s < S; ++s) {
        const Vec3d c = m.restJoint[s], b = sk.bone[s];
        const double L = vnorm(b), r = sk.radius[s] > 0 ? sk.radius[s] : 0.03;
        m.radius[s] = r;
        const Vec3d a = L > 0 ? vscale(b, 1 / L) : Vec3d{0, 0, 1};
        const Vec3d h = std::fabs(a.x) < 0.9 ? Vec3d{1, 0, 0} : Vec3d{0, 1, 0};
        const Vec3d e1 = unit(vcross(h, a)), e2 = vcross(a, e1);  // e1 x e2 = a
        // levels along the axis: (u, ring radius), from the start pole to the end pole
        std::vector<std::pair<double, double>> levels;
        for (int k = capLevels; k >= 1; --k) {
            const double phi = kPi / 2 * k / (capLevels + 1);
            levels.push_back({-r * std::sin(phi), r * std::cos(phi)});
        }
        const std::size_t first = pts.size() + 1 + levels.size() * M;  // the ring on the joint (u = 0)
        const std::size_t rings = L > 0 ? std::max<std::size_t>(3, std::size_t(std::ceil(L / (spacing * r))) + 1) : 1;
        for (std::size_t i = 0; i < rings; ++i)
            levels.push_back({rings > 1 ? L * double(i) / double(rings - 1) : 0, r});
        for (int k = 1; k <= capLevels; ++k) {
            const double phi = kPi / 2 * k / (capLevels + 1);
            levels.push_back({L + r * std::sin(phi), r * std::cos(phi)});
        }
        const std::uint32_t base = std::uint32_t(pts.size());
        pts.push_back(vsub(c, vscale(a, r)));
        for (const auto& [u, rho] : levels)
            for (std::size_t j = 0; j < M; ++j) {
                const double al = 2 * kPi * double(j) / double(M);
                const Vec3d out = vadd(vscale(e1, rho * std::cos(al)), vscale(e2, rho * std::sin(al)));
                pts.push_back(vadd(vadd(c, vscale(a, u)), out));
            }
        pts.push_back(vadd(c, vscale(a, L + r)));
        owner.resize(pts.size(), std::uint32_t(s));
        if (sk.parent[s] >= 0) m.jointRing[s] = std::uint32_t(first);
        // triangles, outward: (A, B, C), (A, C, D) between level l (A = j, B = j + 1) and l + 1 (D = j, C = j + 1)
        const std::size_t NL = levels.size();
        const std::uint32_t bottom = base, top = std::uint32_t(base + 1 + NL * M);
        auto at = [&](std::size_t l, std::size_t j) { return std::uint32_t(base + 1 + l * M + j % M); };
        for (std::size_t j = 0; j < M; ++j) m.triangles.push_back({bottom, at(0, j + 1), at(0, j)});
        for (std::size_t l = 0; l + 1 < NL; ++l)
            for (std::size_t j = 0; j < M; ++j) {
                m.triangles.push_back({at(l, j), at(l, j + 1), at(l + 1, j + 1)});
                m.triangles.push_back({at(l, j), at(l + 1, j + 1), at(l + 1, j)});
            }
        for (std::size_t j = 0; j < M; ++j) m.triangles.push_back({at(NL - 1, j), at(NL - 1, j + 1), top});
        m.segmentTriangles.push_back(std::uint32_t(m.triangles.size()));
    }
    // children of each segment
    std::vector<std::vector<std::size_t>> children(S);
    for (std::size_t s = 0; s < S; ++s)
        if (sk.parent[s] >= 0) children[std::size_t(sk.parent[s])].push_back(s);
    const std::size_t V = pts.size(), K = std::min<std::size_t>(4, S);
    m.influences = K;
    m.vertices.resize(V);
    m.boneIndex.assign(V * K, 0);
    m.boneWeight.assign(V * K, 0.0f);
    std::vector<std::pair<double, std::size_t>> cand;
    for (std::size_t i = 0; i < V; ++i) {
        m.vertices[i] = toVf(pts[i]);
        const Vec3d p = toVd(m.vertices[i]);  // the weights of the point as it is stored
        const std::size_t s = owner[i];
        cand.clear();
        auto add = [&](std::size_t k) {
            cand.push_back({std::max(distanceToSegment(p, m.restJoint[k], sk.bone[k]), 1e-9), k});
        };
        add(s);
        if (sk.parent[s] >= 0) add(std::size_t(sk.parent[s]));
        for (std::size_t k : children[s]) add(k);
        double dmin = cand[0].first;
        for (const auto& [d, k] : cand) dmin = std::min(dmin, d);
        for (auto& [d, k] : cand) d = std::pow(std::max(0.0, (dmin / d) * (dmin / d) - 1.0 / 9), 3);
        std::stable_sort(cand.begin(), cand.end(), [](const auto& x, const auto& y) { return x.first > y.first; });
        double sum = 0;
        for (std::size_t k = 0; k < std::min(K, cand.size()); ++k) sum += cand[k].first;
        for (std::size_t k = 0; k < K; ++k) {
            const bool have = k < cand.size();
            m.boneIndex[i * K + k] = std::uint32_t(have ? cand[k].second : s);
            m.boneWeight[i * K + k] = have ? float(cand[k].first / sum) : 0.0f;
        }
    }
    return m;
}

std::vector<int> candyJoints(const SkinMesh& m, const Skeleton& sk) {
    std::vector<int> out;
    const std::size_t S = sk.size(), K = m.influences;
    std::vector<int> kids(S, 0);
    for (std::size_t s = 0; s < S; ++s)
        if (sk.parent[s] >= 0) ++kids[std::size_t(sk.parent[s])];
    for (std::size_t c = 0; c < S; ++c) {
        const int p = sk.parent[c];
        if (p < 0 || kids[std::size_t(p)] != 1 || m.jointRing[c] == kNone) continue;
        const Vec3d bp = sk.bone[std::size_t(p)], bc = sk.bone[c];
        const double lp = vnorm(bp), lc = vnorm(bc);
        if (!(lp > 0 && lc > 0) || vnorm(vcross(bp, bc)) > 1e-9 * lp * lc || vdot(bp, bc) <= 0) continue;
        bool pure = true;
        double w0 = -1;
        for (std::size_t j = 0; j < m.ringSize && pure; ++j) {
            const std::size_t i = m.jointRing[c] + j;
            double wc = 0, wp = 0, other = 0;
            for (std::size_t k = 0; k < K; ++k) {
                const std::uint32_t b = m.boneIndex[i * K + k];
                const double w = m.boneWeight[i * K + k];
                (b == c ? wc : b == std::uint32_t(p) ? wp : other) += w;
            }
            if (w0 < 0) w0 = wc;
            pure = other == 0 && wp > 0 && wc > 0 && std::fabs(wc - w0) <= 1e-7;
        }
        if (pure) out.push_back(int(c));
    }
    return out;
}

double meshVolume(const SkinMesh& m, std::size_t t0, std::size_t t1, const Vec3* p) {
    if (t0 >= t1) return 0;
    const Vec3d o = toVd(p[m.triangles[t0][0]]);  // relative to one of its points: precision far from the origin
    double v = 0;
    for (std::size_t t = t0; t < t1; ++t) {
        const auto& tr = m.triangles[t];
        const Vec3d a = vsub(toVd(p[tr[0]]), o), b = vsub(toVd(p[tr[1]]), o), c = vsub(toVd(p[tr[2]]), o);
        v += vdot(a, vcross(b, c));
    }
    return v / 6;
}

double lbsLow(double w, double angle) {
    return std::sqrt(std::max(0.0, w * w + (1 - w) * (1 - w) + 2 * w * (1 - w) * std::cos(angle)));
}

double ringAllowance(double pmax, double rest) {
    return 2 * std::sqrt(3.0) * kSkinRelTol * std::max(1.0, pmax) / rest + 1e-5;
}

double ringRadius(const Vec3* ring, std::size_t n) {
    Vec3d c{0, 0, 0};
    for (std::size_t j = 0; j < n; ++j) c = vadd(c, toVd(ring[j]));
    c = vscale(c, 1.0 / double(n));
    double r = 0;
    for (std::size_t j = 0; j < n; ++j) r += vnorm(vsub(toVd(ring[j]), c));
    return r / double(n);
}

namespace {

/// The world translation of every segment of (p, f): stage 1's, or where stage 1 flagged the
/// segment, its joint carried from the parent (the root: the nearest unflagged frame's).
void frameTranslations(const Take& take, const PipelineResult& R, std::size_t p, std::size_t f, Vec3d* t) {
    const std::size_t S = take.segments(), F = take.frames;
    for (std::size_t s = 0; s < S; ++s) {
        const std::size_t g = take.group(p, f, s);
        const int par = take.skeleton.parent[s];
        if (!R.flagged[g]) t[s] = toVd(R.poseT[g]);
        else if (par >= 0)
            t[s] = vadd(t[std::size_t(par)],
                        qrot(qnormalized(toQd(R.filled[take.group(p, f, std::size_t(par))])), take.skeleton.offset[s]));
        else {
            t[s] = {0, 0, 0};
            for (std::size_t d = 1; d < F; ++d) {
                if (f >= d && !R.flagged[take.group(p, f - d, s)]) {
                    t[s] = toVd(R.poseT[take.group(p, f - d, s)]);
                    break;
                }
                if (f + d < F && !R.flagged[take.group(p, f + d, s)]) {
                    t[s] = toVd(R.poseT[take.group(p, f + d, s)]);
                    break;
                }
            }
        }
    }
}

void putTransform(float* o, const Quatd& q, const Vec3d& t) {
    const float v[7] = {float(q.x), float(q.y), float(q.z), float(q.w), float(t.x), float(t.y), float(t.z)};
    std::copy(v, v + 7, o);
}

/// The twist of the child relative to the parent about the child's bone (rad, (-pi, pi]), and the
/// whole angle between them.
void relativeAngles(const Quatd& parent, const Quatd& child, const Vec3d& axis, double& twist, double& angle) {
    Quatd r = qmul(qconj(qnormalized(parent)), qnormalized(child));
    if (r.w < 0) r = {-r.x, -r.y, -r.z, -r.w};
    twist = 2 * std::atan2(vdot({r.x, r.y, r.z}, axis), r.w);
    angle = 2 * std::atan2(std::sqrt(r.x * r.x + r.y * r.y + r.z * r.z), r.w);
}

double relErr(const Vec3& a, const Vec3d& b) {
    const double n = std::sqrt(b.x * b.x + b.y * b.y + b.z * b.z);
    return std::max({std::fabs(a.x - b.x), std::fabs(a.y - b.y), std::fabs(a.z - b.z)}) / std::max(1.0, n);
}

std::string fmt(const char* f, double v) {
    char b[64];
    std::snprintf(b, sizeof b, f, v);
    return b;
}

}  // namespace

void stageSkin(Context& ctx, const Take& take, const SkinOptions& opt, PipelineResult& R) {
    SkinResult& out = R.skin;
    const Skeleton& sk = take.skeleton;
    const std::size_t P = take.performers, F = take.frames, S = sk.size();
    const SkinMesh mesh = buildSkinMesh(sk, opt.around, opt.spacing);
    const std::size_t V = mesh.vertices.size(), K = mesh.influences;
    out.ran = true;
    out.vertices = V, out.influences = K, out.bones = S;
    // frames: performer 1 every stride1-th frame (a third of the budget: the plot's curve), the others
    // every stride-th, each stride the smallest that keeps its characters x V within its share
    // (and at most opt.maxRate frames per second)
    const double minStride = opt.maxRate > 0 ? std::round(take.rate / opt.maxRate) : 1;
    auto strideFor = [&](double performers, double share) {
        const double all = performers * double(F) * double(V);
        const double k = std::max({1.0, minStride, std::ceil(all / std::max(share, 1.0))});
        return k >= double(std::max<std::size_t>(F, 1)) ? std::max<std::size_t>(F, 1) : std::size_t(k);
    };
    const std::size_t stride1 = strideFor(1, P > 1 ? opt.budget / 3 : opt.budget);
    const std::size_t stride = P > 1 ? strideFor(double(P - 1), opt.budget * 2 / 3) : stride1;
    std::vector<std::size_t> frames1, frames;
    for (std::size_t f = 0; f < F; f += stride1) frames1.push_back(f);
    for (std::size_t f = 0; f < F; f += stride) frames.push_back(f);
    out.frameStride1 = stride1, out.frameStride = stride;
    out.framesSkinned1 = frames1.size(), out.framesSkinned = frames.size();
    const std::size_t n1 = frames1.size();
    auto character = [&](std::size_t ch, std::size_t& p, std::size_t& f) {  // ch < takeChars
        if (ch < n1) p = 0, f = frames1[ch];
        else p = 1 + (ch - n1) / frames.size(), f = frames[(ch - n1) % frames.size()];
    };

    // the measured joint: of the candy joints, the one performer 1 twists most (over the frames skinned)
    const std::vector<int> cands = candyJoints(mesh, sk);
    {
        double best = -1;
        for (int c : cands) {
            const std::size_t p = std::size_t(sk.parent[std::size_t(c)]);
            const Vec3d a = unit(sk.bone[std::size_t(c)]);
            double most = 0;
            for (std::size_t f : frames1) {
                double tw, an;
                relativeAngles(toQd(R.filled[take.group(0, f, p)]), toQd(R.filled[take.group(0, f, std::size_t(c))]), a,
                               tw, an);
                most = std::max(most, std::fabs(tw));
            }
            if (most > best) best = most, out.joint = c;
        }
    }
    const int J = out.joint;
    const std::size_t sweepN = J >= 0 ? 37 : 0;  // 0, 5, ..., 180 degrees
    const std::size_t takeChars = n1 + (P - 1) * frames.size(), C = takeChars + sweepN;
    out.characters = C;
    std::vector<std::uint8_t> inSweep(S, 0);  // the joint's child and everything below it
    if (J >= 0) {
        inSweep[std::size_t(J)] = 1;
        for (std::size_t s = 0; s < S; ++s)
            if (sk.parent[s] >= 0 && inSweep[std::size_t(sk.parent[s])]) inSweep[s] = 1;
        const std::uint32_t r0 = mesh.jointRing[std::size_t(J)];
        out.ringRest = ringRadius(mesh.vertices.data() + r0, mesh.ringSize);
        out.ringWeight = 0;
        for (std::size_t k = 0; k < K; ++k)
            if (mesh.boneIndex[r0 * K + k] == std::uint32_t(J)) out.ringWeight += mesh.boneWeight[r0 * K + k];
    }
    const Vec3d axisJ = J >= 0 ? unit(sk.bone[std::size_t(J)]) : Vec3d{0, 0, 1};

    // the rig, in float (GPU) and double (CPU reference on the same values)
    const SkinRig rig{mesh.vertices, mesh.boneIndex, mesh.boneWeight, K, S};
    std::vector<Vec3d> vd(V);
    for (std::size_t i = 0; i < V; ++i) vd[i] = toVd(mesh.vertices[i]);
    const std::vector<double> wd(mesh.boneWeight.begin(), mesh.boneWeight.end());
    const SkinRigT<double> rigD{vd, mesh.boneIndex, wd, K, S};
    {  // the first dispatch compiles the kernel: keep it out of the timings
        std::vector<float> t(S * kSkinPoseSize, 0.0f);
        for (std::size_t s = 0; s < S; ++s) t[s * kSkinPoseSize + 3] = 1;
        const std::size_t n = std::min<std::size_t>(V, 64);
        const SkinRig small{std::span<const Vec3>(mesh.vertices.data(), n),
                            std::span<const std::uint32_t>(mesh.boneIndex.data(), n * K),
                            std::span<const float>(mesh.boneWeight.data(), n * K), K, S};
        std::vector<Vec3> o(n);
        gpu::skin(ctx, SkinMethod::linear, small, t, o);
        gpu::skin(ctx, SkinMethod::dualQuaternion, small, t, o);
    }

    if (opt.keepInputs) {
        for (const Vec3& v : mesh.vertices) out.rigVertices.insert(out.rigVertices.end(), {v.x, v.y, v.z});
        out.rigIndices.assign(mesh.boneIndex.begin(), mesh.boneIndex.end());
        out.rigWeights = mesh.boneWeight;
    }
    StageRow rl, rd;
    rl.name = "5 skin LBS";
    rd.name = "5 skin DQS";
    rl.calls = rd.calls = "skin";
    rl.items = rd.items = C * V;
    double errMax[2] = {0, 0}, worst[2] = {0, 0};
    std::size_t over[2] = {0, 0};
    std::size_t ringBad[2] = {0, 0};
    double ringWorst[2] = {0, 0};  // the worst ring deviation / its allowance
    const std::size_t chunk = std::max<std::size_t>(1, (std::size_t(1) << 19) / std::max<std::size_t>(V, 1));
    std::vector<float> tf;
    std::vector<double> td;
    std::vector<Vec3> og[2];
    std::vector<Vec3d> oc[2];
    std::vector<Vec3d> tr(S);
    std::vector<double> sweepLow;
    std::vector<double> charTwist, charLow;
    for (std::size_t c0 = 0; c0 < C; c0 += chunk) {
        const std::size_t nc = std::min(chunk, C - c0);
        tf.assign(nc * S * kSkinPoseSize, 0.0f);
        charTwist.assign(nc, 0);
        charLow.assign(nc, 1);
        for (std::size_t c = 0; c < nc; ++c) {
            const std::size_t ch = c0 + c;
            float* o = tf.data() + c * S * kSkinPoseSize;
            if (ch < takeChars) {
                std::size_t p, f;
                character(ch, p, f);
                frameTranslations(take, R, p, f, tr.data());
                for (std::size_t s = 0; s < S; ++s) {
                    const Quatd q = qnormalized(toQd(R.filled[take.group(p, f, s)]));
                    putTransform(o + s * kSkinPoseSize, q, vsub(tr[s], qrot(q, mesh.restJoint[s])));
                }
                if (J >= 0) {
                    double tw, an;
                    relativeAngles(toQd(R.filled[take.group(p, f, std::size_t(sk.parent[std::size_t(J)]))]),
                                   toQd(R.filled[take.group(p, f, std::size_t(J))]), axisJ, tw, an);
                    charTwist[c] = tw;
                    charLow[c] = lbsLow(out.ringWeight, an);
                }
            } else {  // the sweep: the rest pose, the joint's child turned about its bone through the joint
                const double th = kPi * double(ch - takeChars) / double(sweepN - 1);
                const Quatd q = qaxis(axisJ.x, axisJ.y, axisJ.z, th);
                const Vec3d cj = mesh.restJoint[std::size_t(J)];
                for (std::size_t s = 0; s < S; ++s)
                    putTransform(o + s * kSkinPoseSize, inSweep[s] ? q : Quatd::identity(),
                                 inSweep[s] ? vsub(cj, qrot(q, cj)) : Vec3d{0, 0, 0});
                charTwist[c] = th;
                charLow[c] = lbsLow(out.ringWeight, th);
            }
        }
        if (opt.keepInputs) out.transforms.insert(out.transforms.end(), tf.begin(), tf.end());
        td.assign(tf.begin(), tf.end());
        for (int m = 0; m < 2; ++m) {
            const SkinMethod sm = m == 0 ? SkinMethod::linear : SkinMethod::dualQuaternion;
            StageRow& row = m == 0 ? rl : rd;
            og[m].resize(nc * V);
            oc[m].resize(nc * V);
            row.gpuMs += timeMs([&] { gpu::skin(ctx, sm, rig, tf, og[m]); });
            row.deviceMs += ctx.lastDeviceTimeNs() / 1e6;
            row.cpuMs += timeMs([&] { cpu::skin<double>(sm, rigD, td, oc[m]); });
            for (std::size_t i = 0; i < nc * V; ++i) {
                const double e = relErr(og[m][i], oc[m][i]);
                if (!(e <= errMax[m])) errMax[m] = e;
                const double r = e / kSkinRelTol;
                if (!(r <= 1)) ++over[m];
                if (!(r <= worst[m])) worst[m] = r;
            }
        }
        if (J < 0) continue;
        // the ring on the joint: its radius against what each method must give
        const std::uint32_t r0 = mesh.jointRing[std::size_t(J)];
        for (std::size_t c = 0; c < nc; ++c) {
            const std::size_t ch = c0 + c;
            double ratio[2], pmax = 1;
            for (int m = 0; m < 2; ++m) {
                const Vec3* ring = og[m].data() + c * V + r0;
                ratio[m] = ringRadius(ring, mesh.ringSize) / out.ringRest;
                for (std::size_t j = 0; j < mesh.ringSize; ++j) pmax = std::max(pmax, vnorm(oc[m][c * V + r0 + j]));
            }
            const double eps = ringAllowance(pmax, out.ringRest);
            const bool sweep = ch >= takeChars;
            const double lo = charLow[c];
            const double devL = sweep ? std::fabs(ratio[0] - lo) : std::max({lo - ratio[0], ratio[0] - 1, 0.0});
            const double devD = std::fabs(ratio[1] - 1);
            const double dev[2] = {devL, devD};
            for (int m = 0; m < 2; ++m) {
                if (!(dev[m] <= eps)) ++ringBad[m];
                if (!(dev[m] / eps <= ringWorst[m])) ringWorst[m] = dev[m] / eps;
            }
            if (!sweep) {
                std::size_t p, f;
                character(ch, p, f);
                out.allTwist.push_back(std::fabs(charTwist[c]));
                out.allLbs.push_back(ratio[0]);
                out.lbsRingMin = std::min(out.lbsRingMin, ratio[0]);
                out.dqsRingDev = std::max(out.dqsRingDev, devD);
                out.maxTwist = std::max(out.maxTwist, std::fabs(charTwist[c]));
                if (p == 0) {
                    out.time.push_back(double(f) / take.rate);
                    out.twist.push_back(charTwist[c]);
                    out.lbsRing.push_back(ratio[0]);
                    out.dqsRing.push_back(ratio[1]);
                    out.lbsLow.push_back(lo);
                }
            } else {
                out.dqsRingDev = std::max(out.dqsRingDev, devD);
                out.sweepAngle.push_back(charTwist[c]);
                out.sweepLbs.push_back(ratio[0]);
                out.sweepDqs.push_back(ratio[1]);
            }
        }
    }
    out.ringFailures = ringBad[0] + ringBad[1];
    for (int m = 0; m < 2; ++m) {
        StageRow& row = m == 0 ? rl : rd;
        row.maxErrVsCpu = errMax[m];
        row.tolVsCpu = kSkinRelTol;
        row.worstCpuRatio = worst[m];
        row.errUnit = "rel";
        if (over[m]) {
            row.ok = false;
            row.note = std::to_string(over[m]) + " point(s) out of tolerance vs the CPU reference";
        }
    }
    auto nth = [](std::size_t k) {
        return k == 1 ? std::string("every") : "every " + std::to_string(k) + (k == 2 ? "nd" : k == 3 ? "rd" : "th");
    };
    std::string who = "performer 1: " + std::to_string(n1) + " frames (" + nth(stride1) + " frame)";
    if (P > 1)
        who += (P == 2 ? std::string(", performer 2: ") : ", performers 2-" + std::to_string(P) + ": ") +
               std::to_string(frames.size()) + " frames each (" + nth(stride) + " frame)";
    char b[500];
    std::snprintf(b, sizeof b,
                  "%zu characters (%s%s) x %zu vertices (a capsule per segment, %zu influences, weights by distance), "
                  "%zu characters per call at most; error relative to max(1, |p|)",
                  C, who.c_str(), sweepN ? (" + " + std::to_string(sweepN) + " of a twist sweep").c_str() : "", V, K,
                  chunk);
    rl.note = std::string(b) + (rl.note.empty() ? "" : "; " + rl.note);
    if (J >= 0) {
        const std::string jn = sk.names[std::size_t(sk.parent[std::size_t(J)])] + "/" + sk.names[std::size_t(J)];
        const double sweep90 = out.sweepLbs.size() > 18 ? out.sweepLbs[18] : NAN;
        std::string lbs =
            "ring on the " + jn + " joint (largest twist of performer 1, " + fmt("%.0f", out.maxTwist * 180 / kPi) +
            " deg at most in the take): radius down to " + fmt("%.3f", out.lbsRingMin) + " of its rest, " +
            fmt("%.3f", sweep90) + " at a 90 deg twist (sweep; theory " + fmt("%.3f", lbsLow(out.ringWeight, kPi / 2)) +
            "), " + fmt("%.3f", out.sweepLbs.empty() ? NAN : out.sweepLbs.back()) +
            " at 180 deg (the candy wrapper); worst deviation " + fmt("%.2g", ringWorst[0]) + " of its allowance";
        std::string dqs = "ring on the " + jn + " joint: radius within " + fmt("%.1e", out.dqsRingDev) +
                          " of its rest in the take and the sweep to 180 deg; worst deviation " +
                          fmt("%.2g", ringWorst[1]) + " of its allowance";
        if (ringBad[0]) rl.ok = false, lbs += ": " + std::to_string(ringBad[0]) + " character(s) OUT OF BOUNDS";
        if (ringBad[1]) rd.ok = false, dqs += ": " + std::to_string(ringBad[1]) + " character(s) OUT OF BOUNDS";
        rl.note += "; " + lbs;
        rd.note = dqs + (rd.note.empty() ? "" : "; " + rd.note);
    } else {
        rl.note += "; no joint between two collinear bones with one child: the ring is not measured";
    }
    R.rows.push_back(rl);
    R.rows.push_back(rd);
}

}  // namespace quatvk::demo
