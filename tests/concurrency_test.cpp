// Threads: 8 threads issue mixed operations (conversions, SLERP/NLERP, keyframe tracks,
// alignGroups, mean, meanGroups) on ONE Context for a few seconds; every result must equal the
// one-thread result bit for bit, and each thread's Context::lastSubmits() / lastDispatches() must
// be its own operation's (they are kept per thread). Run under ThreadSanitizer by
// `scripts/quick.sh tsan` (build-tsan, -DQUATVK_SANITIZE=thread); any validation message fails
// the process (tests/support.cpp). QUATVK_THREAD_SECONDS sets the duration (default 2).
#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "quatvk/align.hpp"
#include "quatvk/ops.hpp"
#include "quatvk/slerp.hpp"
#include "support.hpp"
#include "vk/vk.hpp"

using namespace quatvk;

namespace {

struct Inputs {
    std::vector<Quat> q, q1;
    std::vector<Vec3> v, a, b;
    std::vector<float> t;
    std::vector<double> keyTimes, queryTimes;
    std::vector<Quat> keys;
    std::vector<std::uint32_t> keyOff, queryOff, groupOff, meanOff;
};

Inputs makeInputs() {
    Inputs in;
    const std::size_t n = 20000;
    in.q = quatvk_test::randomQuats(n, 1);
    in.q1 = quatvk_test::randomQuats(n, 2);
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(-1, 1), u01(0, 1);
    for (std::size_t i = 0; i < n; ++i) {
        in.v.push_back({u(rng) * 3, u(rng) * 3, u(rng) * 3});
        in.t.push_back(u01(rng));
    }
    // 200 tracks of 16 keys, 64 queries each
    in.keyOff.push_back(0);
    in.queryOff.push_back(0);
    auto kq = quatvk_test::randomQuats(200 * 16, 4);
    for (std::size_t j = 0; j < 200; ++j) {
        for (int k = 0; k < 16; ++k) {
            in.keyTimes.push_back(double(k) * 0.5 + double(j % 3));
            in.keys.push_back(kq[j * 16 + std::size_t(k)]);
        }
        in.keyOff.push_back(std::uint32_t(in.keys.size()));
        for (int k = 0; k < 64; ++k) in.queryTimes.push_back(double(j % 3) + 7.5 * double(u01(rng)));
        in.queryOff.push_back(std::uint32_t(in.queryTimes.size()));
    }
    // 500 groups of 16 points for alignGroups
    in.groupOff.push_back(0);
    for (std::size_t g = 0; g < 500; ++g) {
        for (int k = 0; k < 16; ++k) {
            Vec3 p{u(rng) * 5, u(rng) * 5, u(rng) * 5};
            in.a.push_back(p);
            in.b.push_back({p.y + 1 + 0.01f * u(rng), -p.x + 2, p.z - 3});
        }
        in.groupOff.push_back(std::uint32_t(in.a.size()));
    }
    // meanGroups over q: groups of 1..40
    in.meanOff.push_back(0);
    while (in.meanOff.back() < n)
        in.meanOff.push_back(std::min<std::uint32_t>(std::uint32_t(n), in.meanOff.back() + 1 + rng() % 40));
    return in;
}

template <class T> std::string bytesOf(const std::vector<T>& v) {
    return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}
std::string bytesOf(const MeanResult& r) {
    std::string s;
    s.append(reinterpret_cast<const char*>(&r.q), sizeof r.q);
    s.append(reinterpret_cast<const char*>(r.eigenvalues), sizeof r.eigenvalues);
    s.append(reinterpret_cast<const char*>(&r.weight), sizeof r.weight);
    s.append(reinterpret_cast<const char*>(&r.flags), sizeof r.flags);
    return s;
}
std::string bytesOf(const std::vector<AlignResult>& v) {
    std::string s;
    for (const AlignResult& r : v) {
        s.append(reinterpret_cast<const char*>(&r.q), sizeof r.q);
        s.append(reinterpret_cast<const char*>(&r.translation), sizeof r.translation);
        s.append(reinterpret_cast<const char*>(&r.rmsd), sizeof r.rmsd);
        s.append(reinterpret_cast<const char*>(r.eigenvalues), sizeof r.eigenvalues);
        s.append(reinterpret_cast<const char*>(&r.flags), sizeof r.flags);
    }
    return s;
}
std::string bytesOf(const std::vector<MeanResult>& v) {
    std::string s;
    for (const MeanResult& r : v) s += bytesOf(r);
    return s;
}

struct Op {
    const char* name;
    std::function<std::string(Context&)> run;
};

std::vector<Op> operations(const Inputs& in) {
    const std::size_t n = in.q.size();
    return {
        {"toMatrix",
         [&in, n](Context& c) {
             std::vector<Mat3> o(n);
             gpu::toMatrix(c, in.q, o);
             return bytesOf(o);
         }},
        {"fromRotvec",
         [&in, n](Context& c) {
             std::vector<Quat> o(n);
             gpu::fromRotvec(c, in.v, o);
             return bytesOf(o);
         }},
        {"toEuler",
         [&in, n](Context& c) {
             std::vector<Vec3> o(n);
             std::vector<std::uint8_t> g(n);
             gpu::toEuler(c, in.q, EulerSeq::parse("ZYX"), o, g);
             return bytesOf(o) + bytesOf(g);
         }},
        {"slerp",
         [&in, n](Context& c) {
             std::vector<Quat> o(n);
             gpu::slerp(c, in.q, in.q1, in.t, o);
             return bytesOf(o);
         }},
        {"nlerp",
         [&in, n](Context& c) {
             std::vector<Quat> o(n);
             gpu::nlerp(c, in.q, in.q1, in.t, o);
             return bytesOf(o);
         }},
        {"sampleTracks",
         [&in](Context& c) {
             std::vector<Quat> o(in.queryTimes.size());
             KeyframeTracks tr{in.keyOff, in.keyTimes, in.keys};
             gpu::sampleTracks(c, tr, in.queryOff, in.queryTimes, o);
             return bytesOf(o);
         }},
        {"alignGroups",
         [&in](Context& c) {
             std::vector<AlignResult> o(in.groupOff.size() - 1);
             gpu::alignGroups(c, in.a, in.b, in.groupOff, o);
             return bytesOf(o);
         }},
        {"mean", [&in](Context& c) { return bytesOf(gpu::mean(c, in.q)); }},
        {"meanGroups",
         [&in](Context& c) {
             std::vector<MeanResult> o(in.meanOff.size() - 1);
             gpu::meanGroups(c, in.q, in.meanOff, o);
             return bytesOf(o);
         }},
    };
}

}  // namespace

TEST_CASE("threads: 8 threads of mixed operations on one Context give the one-thread results bit for bit",
          "[gpu][threads]") {
    auto& ctx = quatvk_test::gpu();
    const Inputs in = makeInputs();
    const std::vector<Op> ops = operations(in);
    struct Ref {
        std::string bytes;
        std::uint64_t submits, dispatches;
    };
    std::vector<Ref> ref;
    for (const Op& op : ops) {
        std::string b = op.run(ctx);
        ref.push_back({b, ctx.lastSubmits(), ctx.lastDispatches()});
        REQUIRE(ctx.lastDispatches() > 0);
    }
    double seconds = 2;
    if (const char* e = std::getenv("QUATVK_THREAD_SECONDS")) seconds = std::atof(e);
    const int kThreads = 8;
    std::mutex mu;
    std::vector<std::string> problems;
    std::atomic<std::uint64_t> done{0};
    std::vector<std::uint64_t> perOp(ops.size(), 0);
    const auto start = std::chrono::steady_clock::now();
    const auto deadline = start + std::chrono::duration<double>(seconds);
    std::vector<std::thread> threads;
    for (int th = 0; th < kThreads; ++th)
        threads.emplace_back([&, th] {
            std::size_t k = std::size_t(th);
            do {
                const std::size_t i = k++ % ops.size();
                try {
                    std::string got = ops[i].run(ctx);
                    const std::uint64_t s = ctx.lastSubmits(), d = ctx.lastDispatches();
                    std::lock_guard lock(mu);
                    ++perOp[i];
                    if (got != ref[i].bytes)
                        problems.push_back(std::string(ops[i].name) + ": result differs from one thread");
                    if (s != ref[i].submits || d != ref[i].dispatches)
                        problems.push_back(std::string(ops[i].name) + ": lastSubmits/lastDispatches " +
                                           std::to_string(s) + "/" + std::to_string(d) + ", expected " +
                                           std::to_string(ref[i].submits) + "/" + std::to_string(ref[i].dispatches));
                } catch (const std::exception& e) {
                    std::lock_guard lock(mu);
                    problems.push_back(std::string(ops[i].name) + ": threw " + e.what());
                }
                ++done;
            } while (std::chrono::steady_clock::now() < deadline);
        });
    for (auto& t : threads) t.join();
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::string mix;
    for (std::size_t i = 0; i < ops.size(); ++i)
        mix += std::string(i ? ", " : "") + ops[i].name + " " + std::to_string(perOp[i]);
    std::printf("threads: %d threads x %zu operations, %llu calls in %.1f s (%s), %zu mismatches\n", kThreads,
                ops.size(), (unsigned long long)done.load(), took, mix.c_str(), problems.size());
    for (std::size_t i = 0; i < problems.size() && i < 20; ++i) UNSCOPED_INFO(problems[i]);
    CHECK(problems.empty());
    for (std::size_t i = 0; i < ops.size(); ++i) {
        INFO(ops[i].name);
        CHECK(perOp[i] >= 1);
    }
    CHECK(ctx.validationErrors() == 0);
}

TEST_CASE("threads: 4 threads on one staged Context with batches in flight give the one-thread results bit for bit",
          "[gpu][threads]") {
    // forceStaging and 16 KiB batches: every thread's run loops keep up to 3 batches in flight
    // (vk::BatchRing) while the others submit to the same queue and share the free lists.
    ContextOptions o;
    o.forceStaging = true;
    o.maxBatchBytes = 16 << 10;
    Context ctx = quatvk_test::makeContext(o);
    const Inputs in = makeInputs();
    const std::vector<Op> all = operations(in);
    std::vector<Op> ops;
    for (const Op& op : all)
        if (std::string(op.name) == "toMatrix" || std::string(op.name) == "toEuler" ||
            std::string(op.name) == "slerp" || std::string(op.name) == "nlerp" || std::string(op.name) == "fromRotvec")
            ops.push_back(op);
    std::vector<std::string> ref;
    for (const Op& op : ops) ref.push_back(op.run(ctx));
    REQUIRE(quatvk::detail::implOf(ctx).counters.maxBatchesInFlight == Context::Impl::kStagingPipelineDepth);
    double seconds = 1;
    if (const char* e = std::getenv("QUATVK_THREAD_SECONDS")) seconds = std::atof(e) / 2;
    std::mutex mu;
    std::vector<std::string> problems;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    std::vector<std::thread> threads;
    for (int th = 0; th < 4; ++th)
        threads.emplace_back([&, th] {
            std::size_t k = std::size_t(th);
            do {
                const std::size_t i = k++ % ops.size();
                try {
                    if (ops[i].run(ctx) != ref[i]) {
                        std::lock_guard lock(mu);
                        problems.push_back(std::string(ops[i].name) + ": result differs from one thread");
                    }
                } catch (const std::exception& e) {
                    std::lock_guard lock(mu);
                    problems.push_back(std::string(ops[i].name) + ": threw " + e.what());
                }
            } while (std::chrono::steady_clock::now() < deadline);
        });
    for (auto& t : threads) t.join();
    for (std::size_t i = 0; i < problems.size() && i < 20; ++i) UNSCOPED_INFO(problems[i]);
    CHECK(problems.empty());
    CHECK(ctx.validationErrors() == 0);
}
