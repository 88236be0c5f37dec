// The catalog of element-wise operations (host/src/catalog/elementwise.def) against every place that
// lists the operations: the shader ids and kernels, the host path, the validation rows, the bench.
// (The Python module's table: tests/python/test_catalog.py.)
#include <catch2/catch.hpp>

#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "bench_lib.hpp"
#include "catalog/catalog.hpp"
#include "hostpath/policy.hpp"
#include "lib/cases.hpp"
#include "ops/elementwise.hpp"
#include "quatvk/validate.hpp"
#include "support.hpp"

using namespace quatvk;

TEST_CASE("catalog: one row per shader op id, each with its own kernels, in the CMake order") {
    REQUIRE(catalog::kCount == std::size_t(QVK_OP_COUNT));
    // generated/shaders/convert_ops.inc: the kernel list CMake read from shaders/ops.h.
    std::ifstream f(QUATVK_BINARY_DIR "/generated/shaders/convert_ops.inc");
    REQUIRE(f);
    std::vector<std::string> cmake;
    for (std::string line; std::getline(f, line);)
        if (!line.empty()) cmake.push_back(line);
    REQUIRE(cmake.size() == catalog::kCount);
    std::set<vk::ShaderId> fast, plain;
    std::set<std::string> snake, api;
    for (std::size_t i = 0; i < catalog::kCount; ++i) {
        const catalog::Entry& e = catalog::kElementwise[i];
        INFO(e.snake);
        CHECK(e.id == std::int32_t(i));
        CHECK(cmake[i] == std::string("QUATVK_CONVERT_OP(") + e.snake + ")");
        CHECK(catalog::find(e.snake) == &e);
        fast.insert(ops::convertShader(e.id, true));
        plain.insert(ops::convertShader(e.id, false));
        snake.insert(e.snake), api.insert(e.api);
        CHECK(e.tolerance > 0);
        CHECK(e.bytesPerItem() >= 28);
    }
    CHECK(fast.size() == catalog::kCount);
    CHECK(plain.size() == catalog::kCount);
    CHECK(snake.size() == catalog::kCount);
    CHECK(api.size() == catalog::kCount);
    CHECK_THROWS(ops::convertShader(QVK_OP_COUNT, true));
}

TEST_CASE("catalog: the automatic policy's crossovers are the catalog's") {
    for (const catalog::Entry& e : catalog::kElementwise) {
        INFO(e.snake);
        CHECK(hostpath::builtinCrossover(e.op, "cpu") == e.cpuCrossover);
        CHECK(hostpath::builtinCrossover(e.op, "discrete-gpu") == (std::uint64_t(1) << 16));
    }
    // The values docs/design/auto_policy.md gives (measured on lavapipe).
    using O = catalog::Op;
    CHECK(catalog::entry(O::normalize).cpuCrossover == catalog::kNever);
    CHECK(catalog::entry(O::multiply).cpuCrossover == std::uint64_t(1) << 19);
    CHECK(catalog::entry(O::rotate).cpuCrossover == std::uint64_t(1) << 17);
    CHECK(catalog::entry(O::toEuler).cpuCrossover == 4096);
}

TEST_CASE("catalog: the bench times the catalog rows marked bench, first, in catalog order") {
    const auto& all = bench::allOps();
    std::vector<std::string> want;
    for (const catalog::Entry& e : catalog::kElementwise)
        if (e.bench) want.push_back(e.snake);
    REQUIRE(all.size() > want.size());
    CHECK(std::vector<std::string>(all.begin(), all.begin() + std::ptrdiff_t(want.size())) == want);
    for (const catalog::Entry& e : catalog::kElementwise) {
        INFO(e.snake);
        CHECK(bench::bytesPerItem(e.snake) == (e.bench ? e.bytesPerItem() : 0.0));
    }
    // Bytes per item as the bench JSON reported them before the catalog (bytes_per_item).
    CHECK(bench::bytesPerItem("normalize") == 32);
    CHECK(bench::bytesPerItem("multiply") == 48);
    CHECK(bench::bytesPerItem("rotate") == 40);
    CHECK(bench::bytesPerItem("to_matrix") == 52);
    CHECK(bench::bytesPerItem("from_euler") == 28);
}

TEST_CASE("catalog: the bench's pose rows hold the catalog's tolerance, with a one-thread baseline", "[gpu][bench]") {
    const std::pair<const char*, const char*> rows[] = {{"pose_apply", "glm"},
                                                        {"pose_compose", "glm"},
                                                        {"pose_to_exp_coords", "plain_loop"},
                                                        {"pose_from_exp_coords", "plain_loop"}};
    for (const auto& [op, loop] : rows) {
        INFO(op);
        bench::Case c = bench::makeCase(op, quatvk_test::gpu(), 1027);
        const bench::CheckResult r = c.check();
        CHECK(r.tol == catalog::find(op)->tolerance);
        CHECK(r.worst <= r.tol);
        REQUIRE(c.baselines.size() == 2);
        CHECK(c.baselines[0].first == "cpu_ref");
        CHECK(c.baselines[1].first == loop);
        CHECK(c.bytes == bench::bytesPerItem(op) * 1027);
        for (const auto& b : c.baselines) b.second();
    }
}

TEST_CASE("catalog: every row has its validation row, held to the catalog's tolerance", "[gpu][validate]") {
    auto rows = validate(quatvk_test::gpu(), {200, 3});
    for (const catalog::Entry& e : catalog::kElementwise) {
        INFO(e.api);
        int found = 0;
        for (const auto& r : rows) {
            const std::string op = r.op;
            if (op == e.api || op.rfind(std::string(e.api) + " ", 0) == 0) {
                ++found;
                CHECK(r.tolerance == e.tolerance);
            }
        }
        CHECK(found >= 1);
    }
}
