#include "take.hpp"

#include <cmath>
#include <memory>
#include <numbers>
#include <stdexcept>

#include "qmath.hpp"
#include "quatvk/errors.hpp"

namespace quatvk::demo {

std::uint64_t Rng::next() {
    std::uint64_t z = (s_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

double Rng::normal() {
    if (have_) {
        have_ = false;
        return spare_;
    }
    double u = 0;
    while (u <= 0) u = uniform();
    double v = uniform(), r = std::sqrt(-2.0 * std::log(u)), a = 2.0 * std::numbers::pi * v;
    spare_ = r * std::sin(a);
    have_ = true;
    return r * std::cos(a);
}

std::vector<int> Skeleton::depth() const {
    std::vector<int> d(size(), 0);
    for (std::size_t s = 0; s < size(); ++s) d[s] = parent[s] < 0 ? 0 : d[std::size_t(parent[s])] + 1;
    return d;
}

int Skeleton::find(const std::string& name) const {
    for (std::size_t s = 0; s < size(); ++s)
        if (names[s] == name) return int(s);
    return -1;
}

std::size_t Take::visible(std::size_t g) const {
    std::size_t n = 0;
    for (std::uint32_t i = offsets[g]; i < offsets[g + 1]; ++i) n += weight[i] > 0;
    return n;
}

namespace {

struct SegDef {
    const char* name;
    int parent;
    Vec3d offset, bone;
    double radius;
};
// x forward, y left, z up; metres; rest pose: standing, arms hanging.
const SegDef kSegments[kBuiltinSegments] = {
    {"pelvis", -1, {0, 0, 0}, {0, 0, 0.10}, 0.12},
    {"abdomen", 0, {0, 0, 0.10}, {0, 0, 0.20}, 0.12},
    {"left_thigh", 0, {0, 0.09, -0.05}, {0, 0, -0.42}, 0.07},
    {"right_thigh", 0, {0, -0.09, -0.05}, {0, 0, -0.42}, 0.07},
    {"chest", 1, {0, 0, 0.20}, {0, 0, 0.25}, 0.13},
    {"left_shank", 2, {0, 0, -0.42}, {0, 0, -0.41}, 0.05},
    {"right_shank", 3, {0, 0, -0.42}, {0, 0, -0.41}, 0.05},
    {"neck", 4, {0, 0, 0.25}, {0, 0, 0.08}, 0.05},
    {"left_clavicle", 4, {0, 0.03, 0.20}, {0, 0.16, 0}, 0.04},
    {"right_clavicle", 4, {0, -0.03, 0.20}, {0, -0.16, 0}, 0.04},
    {"left_foot", 5, {0, 0, -0.41}, {0.14, 0, -0.05}, 0.04},
    {"right_foot", 6, {0, 0, -0.41}, {0.14, 0, -0.05}, 0.04},
    {"head", 7, {0, 0, 0.08}, {0, 0, 0.20}, 0.09},
    {"left_upper_arm", 8, {0, 0.16, 0}, {0, 0, -0.29}, 0.045},
    {"right_upper_arm", 9, {0, -0.16, 0}, {0, 0, -0.29}, 0.045},
    {"left_toes", 10, {0.14, 0, -0.05}, {0.06, 0, 0}, 0.025},
    {"right_toes", 11, {0.14, 0, -0.05}, {0.06, 0, 0}, 0.025},
    {"left_forearm", 13, {0, 0, -0.29}, {0, 0, -0.26}, 0.035},
    {"right_forearm", 14, {0, 0, -0.29}, {0, 0, -0.26}, 0.035},
    {"left_hand", 17, {0, 0, -0.26}, {0, 0, -0.18}, 0.03},
    {"right_hand", 18, {0, 0, -0.26}, {0, 0, -0.18}, 0.03},
};

constexpr double kPi = std::numbers::pi;

/// One degree of freedom: centre + sum of sines (+ reaching bumps), clamped smoothly to limits.
struct Dof {
    double centre = 0;
    double gaitAmp = 0, gaitPhase = 0, gaitHarm = 1;  // amp * sin(harm * gaitPhase(t) + phase)
    double amp[2] = {0, 0}, freq[2] = {0, 0}, phase[2] = {0, 0};
    double reachAmp = 0;
    double lo = -kPi, hi = kPi;
    double at(double gait, double reach, double t) const {
        double v = centre + gaitAmp * std::sin(gaitHarm * gait + gaitPhase) + reachAmp * reach;
        for (int k = 0; k < 2; ++k) v += amp[k] * std::sin(2 * kPi * freq[k] * t + phase[k]);
        // smooth limit: tanh squash into (lo, hi) around the middle (identity near the centre)
        double mid = (lo + hi) / 2, half = (hi - lo) / 2;
        return mid + half * std::tanh((v - mid) / half);
    }
};

struct Performer {
    double gaitFreq, gaitPhase0;
    double heading0, turnRate, turnAmp, turnFreq, turnPhase;
    double speed;
    Vec3d start;
    double reachTimes[8];
    int reaches = 0;
    std::vector<Dof> dof;  // 3 per segment: flex (about y), abduction (about x), twist (about z)

    double gait(double t) const { return 2 * kPi * gaitFreq * t + gaitPhase0; }
    double heading(double t) const {
        return heading0 + turnRate * t + turnAmp * std::sin(2 * kPi * turnFreq * t + turnPhase);
    }
    double reach(double t) const {  // smooth bumps of 2.4 s
        double r = 0;
        for (int k = 0; k < reaches; ++k) {
            double u = (t - reachTimes[k]) / 2.4;
            if (u > 0 && u < 1) r += std::pow(std::sin(kPi * u), 2);
        }
        return r;
    }
};

struct Motion {
    Skeleton skeleton;
    std::vector<Performer> perf;

    /// Local joint rotation of segment s (root: the pelvis's world orientation).
    Quatd local(const Performer& P, std::size_t s, double t) const {
        double g = P.gait(t), r = P.reach(t);
        const Dof* d = &P.dof[3 * s];
        Quatd q = qmul(qmul(qaxis(0, 1, 0, d[0].at(g, r, t)), qaxis(1, 0, 0, d[1].at(g, r, t))),
                       qaxis(0, 0, 1, d[2].at(g, r, t)));
        if (s == 0) q = qmul(qaxis(0, 0, 1, P.heading(t)), q);
        return q;
    }
    void orientations(std::size_t p, double t, Quatd* out) const {
        const Performer& P = perf[p];
        for (std::size_t s = 0; s < skeleton.size(); ++s) {
            Quatd l = local(P, s, t);
            out[s] = skeleton.parent[s] < 0 ? l : qmul(out[std::size_t(skeleton.parent[s])], l);
        }
    }
};

void setDof(Dof& d, Rng& rng, double centre, double gaitAmp, double gaitPhase, double lo, double hi, double wiggle) {
    d.centre = centre;
    d.gaitAmp = gaitAmp;
    d.gaitPhase = gaitPhase;
    d.lo = lo;
    d.hi = hi;
    for (int k = 0; k < 2; ++k) {
        d.amp[k] = wiggle * rng.uniform(0.3, 1.0);
        d.freq[k] = rng.uniform(0.15, 1.3);
        d.phase[k] = rng.uniform(0, 2 * kPi);
    }
}

Performer makePerformer(const Skeleton& sk, Rng& rng, std::size_t p, std::size_t count, double seconds) {
    Performer P;
    P.gaitFreq = rng.uniform(0.8, 1.1);
    P.gaitPhase0 = rng.uniform(0, 2 * kPi);
    P.heading0 = rng.uniform(-kPi, kPi);
    P.turnRate = rng.uniform(-0.35, 0.35);
    P.turnAmp = rng.uniform(0.2, 0.8);
    P.turnFreq = rng.uniform(0.03, 0.12);
    P.turnPhase = rng.uniform(0, 2 * kPi);
    P.speed = rng.uniform(0.9, 1.4);
    std::size_t side = std::size_t(std::ceil(std::sqrt(double(count))));
    P.start = {3.0 * double(p % side), 3.0 * double(p / side), 0.95};
    P.reaches = 0;
    for (double t0 = rng.uniform(0.0, 1.5); t0 < seconds && P.reaches < 8; t0 += rng.uniform(3.0, 6.0))
        P.reachTimes[P.reaches++] = t0;
    P.dof.resize(3 * sk.size());
    for (std::size_t s = 0; s < sk.size(); ++s) {
        const std::string& n = sk.names[s];
        bool left = n.rfind("left_", 0) == 0;
        double side_phase = left ? 0 : kPi, sgn = left ? 1 : -1;
        Dof* d = &P.dof[3 * s];
        std::string base = n.substr(n.find('_') == std::string::npos ? 0 : n.find('_') + 1);
        if (n == "pelvis") {
            setDof(d[0], rng, 0.05, 0.04, 0, -0.4, 0.4, 0.02);
            setDof(d[1], rng, 0, 0.05, 0.5, -0.4, 0.4, 0.02);
            setDof(d[2], rng, 0, 0.12, 0, -0.6, 0.6, 0.03);
        } else if (base == "thigh") {  // hip: flexion forward is negative about y
            setDof(d[0], rng, -0.15, 0.45, side_phase, -1.9, 0.5, 0.05);
            setDof(d[1], rng, 0.05 * sgn, 0.05, side_phase, -0.5, 0.7, 0.04);
            setDof(d[2], rng, 0, 0.08, side_phase, -0.6, 0.6, 0.05);
        } else if (base == "shank") {  // knee: flexion backwards, positive about y
            setDof(d[0], rng, 0.55, 0.5, side_phase + 0.9, 0.0, 2.3, 0.04);
            setDof(d[1], rng, 0, 0, 0, -0.08, 0.08, 0.01);
            setDof(d[2], rng, 0, 0.04, side_phase, -0.3, 0.3, 0.02);
        } else if (base == "foot") {
            setDof(d[0], rng, -0.05, 0.25, side_phase + 1.8, -0.8, 0.6, 0.04);
            setDof(d[1], rng, 0, 0.05, side_phase, -0.4, 0.4, 0.03);
            setDof(d[2], rng, 0, 0.03, side_phase, -0.3, 0.3, 0.02);
        } else if (base == "toes") {
            setDof(d[0], rng, -0.1, 0.3, side_phase + 2.5, -0.9, 0.5, 0.03);
            setDof(d[1], rng, 0, 0, 0, -0.1, 0.1, 0.01);
            setDof(d[2], rng, 0, 0, 0, -0.1, 0.1, 0.01);
        } else if (base == "clavicle") {
            setDof(d[0], rng, 0, 0.03, side_phase, -0.3, 0.3, 0.02);
            setDof(d[1], rng, -0.05 * sgn, 0.02, side_phase, -0.4, 0.4, 0.02);
            setDof(d[2], rng, 0, 0.05, side_phase, -0.3, 0.3, 0.02);
        } else if (base == "upper_arm") {  // shoulder: swing against the legs, reach forward and up
            setDof(d[0], rng, 0.0, 0.35, side_phase + kPi, -2.8, 1.0, 0.06);
            setDof(d[1], rng, -0.2 * sgn, 0.05, side_phase, -1.6, 1.6, 0.06);
            setDof(d[2], rng, 0.1 * sgn, 0.1, side_phase, -1.2, 1.2, 0.08);
            d[0].reachAmp = left ? -1.3 : -0.2;  // the left arm reaches forward (and the right a little)
            d[1].reachAmp = left ? -2.2 : 0.0;   // and out to the side: the middle angle near -85 degrees
        } else if (base == "forearm") {          // elbow: flexion forward is negative about y
            setDof(d[0], rng, -0.4, 0.2, side_phase + kPi, -2.5, 0.0, 0.08);
            setDof(d[1], rng, 0, 0, 0, -0.05, 0.05, 0.01);
            setDof(d[2], rng, 0, 0.1, side_phase, -1.4, 1.4, 0.1);
            d[0].reachAmp = left ? 0.35 : 0.0;
        } else if (base == "hand") {
            setDof(d[0], rng, 0, 0.1, side_phase, -1.0, 1.0, 0.1);
            setDof(d[1], rng, 0, 0.05, side_phase, -0.4, 0.4, 0.05);
            setDof(d[2], rng, 0, 0.05, side_phase, -0.5, 0.5, 0.05);
        } else if (n == "head" || n == "neck") {
            setDof(d[0], rng, 0.05, 0.03, 0, -0.6, 0.6, 0.08);
            setDof(d[1], rng, 0, 0.02, 0, -0.4, 0.4, 0.05);
            setDof(d[2], rng, 0, 0.05, 0, -0.9, 0.9, 0.25);
        } else {  // abdomen, chest
            setDof(d[0], rng, 0.03, 0.03, 0, -0.5, 0.5, 0.04);
            setDof(d[1], rng, 0, 0.03, 0.3, -0.4, 0.4, 0.03);
            setDof(d[2], rng, 0, 0.08, kPi, -0.5, 0.5, 0.04);
        }
    }
    return P;
}

}  // namespace

Skeleton builtinSkeleton(std::size_t segments) {
    if (segments < 1 || segments > kBuiltinSegments)
        throw InvalidArgument("the built-in skeleton has 1.." + std::to_string(kBuiltinSegments) +
                              " segments, asked for " + std::to_string(segments));
    Skeleton sk;
    for (std::size_t s = 0; s < segments; ++s) {
        sk.names.push_back(kSegments[s].name);
        sk.parent.push_back(kSegments[s].parent);
        sk.offset.push_back(kSegments[s].offset);
        sk.bone.push_back(kSegments[s].bone);
        sk.radius.push_back(kSegments[s].radius);
    }
    return sk;
}

Take generateTake(const TakeOptions& o) {
    if (o.performers < 1) throw InvalidArgument("a take needs at least one performer");
    if (!(o.seconds > 0) || !(o.rate > 0)) throw InvalidArgument("a take needs a positive duration and rate");
    Take take;
    take.source = "built-in crowd (seed " + std::to_string(o.seed) + ")";
    take.skeleton = builtinSkeleton(o.segments);
    take.performers = o.performers;
    take.rate = o.rate;
    take.frames = std::size_t(std::llround(o.seconds * o.rate)) + 1;
    take.noise = o.noise;
    auto motion = std::make_shared<Motion>();
    motion->skeleton = take.skeleton;
    Rng rng(o.seed);
    for (std::size_t p = 0; p < o.performers; ++p)
        motion->perf.push_back(makePerformer(take.skeleton, rng, p, o.performers, o.seconds));

    const std::size_t S = take.segments(), F = take.frames;
    take.trueQ.resize(take.groups());
    take.trueT.resize(take.groups());
    std::vector<Quatd> q(S);
    for (std::size_t p = 0; p < o.performers; ++p) {
        const Performer& P = motion->perf[p];
        Vec3d root = P.start;
        for (std::size_t f = 0; f < F; ++f) {
            double t = double(f) / o.rate;
            if (f > 0) {  // walk along the heading (trapezoid rule between frames)
                double h0 = P.heading(t - 1 / o.rate), h1 = P.heading(t);
                double step = P.speed / o.rate / 2;
                root.x += step * (std::cos(h0) + std::cos(h1));
                root.y += step * (std::sin(h0) + std::sin(h1));
            }
            motion->orientations(p, t, q.data());
            std::size_t g0 = take.group(p, f, 0);
            for (std::size_t s = 0; s < S; ++s) {
                take.trueQ[g0 + s] = q[s];
                int par = take.skeleton.parent[s];
                if (par < 0) take.trueT[g0 + s] = {root.x, root.y, root.z + 0.02 * std::cos(2 * P.gait(t))};
                else
                    take.trueT[g0 + s] =
                        vadd(take.trueT[g0 + std::size_t(par)], qrot(q[std::size_t(par)], take.skeleton.offset[s]));
            }
        }
    }
    take.truthAt = [motion](std::size_t p, double t, Quatd* out) { motion->orientations(p, t, out); };
    placeMarkers(take, o.seed ^ 0x5eedull, o.occlusionRate, o.dropoutRate);
    if (o.faultRate > 0) injectFaults(take, o.seed ^ 0xfa017ull, o.faultRate, o.faultRate / 4);
    return take;
}

void placeMarkers(Take& take, std::uint64_t seed, double occlusionRate, double dropoutRate) {
    const Skeleton& sk = take.skeleton;
    const std::size_t S = sk.size(), F = take.frames, P = take.performers;
    Rng rng(seed);
    take.markerOffsets.assign(1, 0);
    take.markerLocal.clear();
    for (std::size_t s = 0; s < S; ++s) {
        Vec3d bone = sk.bone[s];
        double len = vnorm(bone);
        if (len < 1e-3) bone = {0, 0, 0.1}, len = 0.1;
        Vec3d axis = vscale(bone, 1 / len);
        Vec3d helper = std::fabs(axis.z) < 0.9 ? Vec3d{0, 0, 1} : Vec3d{1, 0, 0};
        Vec3d e1 = vcross(axis, helper);
        e1 = vscale(e1, 1 / vnorm(e1));
        Vec3d e2 = vcross(axis, e1);
        int m = 4 + int(rng.next() % 5);
        double r = sk.radius[s] > 0 ? sk.radius[s] : 0.05;
        for (int k = 0; k < m; ++k) {
            double phi = 2 * kPi * (k + rng.uniform(-0.2, 0.2)) / m;
            double u = (k % 2 ? 0.7 : 0.3) + rng.uniform(-0.1, 0.1);
            take.markerLocal.push_back(
                vadd(vscale(bone, u), vadd(vscale(e1, r * std::cos(phi)), vscale(e2, r * std::sin(phi)))));
        }
        take.markerOffsets.push_back(std::uint32_t(take.markerLocal.size()));
    }
    const std::size_t perFrame = take.markerLocal.size();
    const std::size_t points = P * F * perFrame;
    if (points > 0xFFFFFFF0ull)
        throw InvalidArgument("the take is too large: " + std::to_string(points) + " marker points (at most 2^32)");
    take.offsets.resize(take.groups() + 1);
    take.src.resize(points);
    take.dst.resize(points);
    take.weight.resize(points);

    // Occlusion: per marker, spells of 0.03..0.3 s (occlusionRate per second); per segment, rarer
    // spells (dropoutRate per second, 0.04..0.25 s) in which only 0..2 of its markers stay visible.
    const double dt = 1 / take.rate;
    std::vector<double> markerUntil(perFrame), segUntil(S);
    std::vector<int> segKeep(S);
    std::size_t i = 0;
    for (std::size_t p = 0; p < P; ++p) {
        std::fill(markerUntil.begin(), markerUntil.end(), -1.0);
        std::fill(segUntil.begin(), segUntil.end(), -1.0);
        Rng occ(seed + 1000003ull * (p + 1));
        for (std::size_t f = 0; f < F; ++f) {
            double t = double(f) * dt;
            for (std::size_t s = 0; s < S; ++s) {
                std::size_t g = take.group(p, f, s);
                take.offsets[g] = std::uint32_t(i);
                if (t >= segUntil[s] && occ.uniform() < dropoutRate * dt) {
                    segUntil[s] = t + occ.uniform(0.04, 0.25);
                    segKeep[s] = int(occ.next() % 3);
                }
                const Quatd& q = take.trueQ[g];
                const Vec3d& T = take.trueT[g];
                for (std::uint32_t k = take.markerOffsets[s]; k < take.markerOffsets[s + 1]; ++k, ++i) {
                    if (t >= markerUntil[k] && occ.uniform() < occlusionRate * dt)
                        markerUntil[k] = t + occ.uniform(0.03, 0.3);
                    bool hidden =
                        t < markerUntil[k] || (t < segUntil[s] && int(k - take.markerOffsets[s]) >= segKeep[s]);
                    const Vec3d& a = take.markerLocal[k];
                    Vec3d b = vadd(T, qrot(q, a));
                    b = {b.x + take.noise * rng.normal(), b.y + take.noise * rng.normal(),
                         b.z + take.noise * rng.normal()};
                    take.src[i] = toVf(a);
                    take.dst[i] = toVf(b);
                    take.weight[i] = hidden ? 0.0f : 1.0f;
                }
            }
        }
    }
    take.offsets[take.groups()] = std::uint32_t(i);
}

}  // namespace quatvk::demo
