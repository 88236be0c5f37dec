// quatvk bench: the JSON schema of a small run (timings are never asserted) and its usage errors.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <regex>
#include <set>

#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>

#include <nlohmann/json.hpp>

#include "quatvk/version.hpp"
#include "support.hpp"

using quatvk_test::runCli;
using quatvk_test::tempDir;

TEST_CASE("cli: bench --quick --ops to_matrix --sizes 1024 writes the documented JSON schema", "[cli][bench]") {
    (void)quatvk_test::gpu();  // no device: exit 77 (skipped), never a pass
    const std::string dir = tempDir("bench");
    const std::string json = dir + "/b.json", svg = dir + "/b.svg";
    auto r = runCli("bench --quick --ops to_matrix --sizes 1024 --json " + json + " --svg " + svg);
    INFO(r.err);
    REQUIRE(r.rc == 0);
    CHECK_THAT(r.out, Catch::Contains("check: matrix entries max error"));
    auto j = nlohmann::json::parse(quatvk_test::readFile(json));

    // Header: every field, with its type.
    REQUIRE(j.contains("header"));
    const auto& h = j["header"];
    for (const char* k : {"device", "driver", "cpu_model", "date", "git_commit", "device_type", "version"}) {
        INFO(k);
        REQUIRE(h.contains(k));
        CHECK(h[k].is_string());
        CHECK(!h[k].get<std::string>().empty());
    }
    CHECK(h["threads"].is_number_integer());
    CHECK(h["threads"].get<int>() >= 1);
    CHECK(h["memcpy_gb_per_s"].is_number());
    CHECK(h["memcpy_gb_per_s"].get<double>() > 0);
    CHECK((h["device_copy_gb_per_s"].is_number() || h["device_copy_gb_per_s"].is_null()));
    CHECK(std::regex_match(h["date"].get<std::string>(), std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ)")));
    CHECK(std::regex_match(h["git_commit"].get<std::string>(), std::regex(R"(([0-9a-f]{40}(-dirty)?)|unknown)")));
    CHECK(h["version"] == quatvk::kVersion);
    CHECK(h["quick"] == true);
    CHECK(h["ops"] == nlohmann::json::array({"to_matrix"}));
    CHECK(h["sizes"] == nlohmann::json::array({1024}));

    // Records: exactly the ten fields, the types right, the backends from the documented set.
    REQUIRE(j["results"].is_array());
    const std::set<std::string> fields = {"op",      "backend", "n",           "device_ms", "wall_ms",
                                          "host_ms", "e2e_ms",  "items_per_s", "gb_per_s",  "roofline_fraction"};
    const std::set<std::string> backends = {"gpu", "cpu_ref", "glm", "eigen", "plain_loop"};
    std::set<std::string> ops, backendsAt1024;
    for (const auto& rec : j["results"]) {
        INFO(rec.dump());
        REQUIRE(rec.is_object());
        std::set<std::string> keys;
        for (auto it = rec.begin(); it != rec.end(); ++it) keys.insert(it.key());
        CHECK(keys == fields);
        REQUIRE(rec["op"].is_string());
        CHECK(std::regex_match(rec["op"].get<std::string>(), std::regex("[a-z][a-z0-9_]*")));
        REQUIRE(rec["backend"].is_string());
        CHECK(backends.count(rec["backend"].get<std::string>()) == 1);
        CHECK((rec["n"].is_null() || (rec["n"].is_number_integer() && rec["n"].get<long long>() >= 1)));
        for (const char* k :
             {"device_ms", "wall_ms", "host_ms", "e2e_ms", "items_per_s", "gb_per_s", "roofline_fraction"})
            CHECK((rec[k].is_null() || (rec[k].is_number() && rec[k].get<double>() >= 0)));
        // host_ms is wall - device wherever both are known, else null
        if (rec["device_ms"].is_number())
            CHECK(rec["host_ms"].get<double>() ==
                  Approx(std::max(0.0, rec["wall_ms"].get<double>() - rec["device_ms"].get<double>())));
        else CHECK(rec["host_ms"].is_null());
        CHECK(rec["wall_ms"].is_number());  // every record has a measured time
        ops.insert(rec["op"].get<std::string>());
        if (rec["op"] == "to_matrix") {
            CHECK(rec["n"] == 1024);
            backendsAt1024.insert(rec["backend"].get<std::string>());
            CHECK(rec["items_per_s"].is_number());
            CHECK(rec["e2e_ms"].is_number());
            if (rec["backend"] != "gpu") CHECK(rec["device_ms"].is_null());  // no device time on the CPU
            else CHECK(rec["roofline_fraction"].is_number());
        }
    }
    CHECK(backendsAt1024 == std::set<std::string>{"gpu", "cpu_ref", "glm"});
    for (const char* fixed :
         {"context_create", "empty_dispatch", "first_dispatch_to_matrix", "to_matrix_1000_calls_of_1000",
          "to_matrix_1_call_of_1000000", "cli_convert_cold_cache", "cli_convert_warm_cache"}) {
        INFO(fixed);
        CHECK(ops.count(fixed) == 1);
    }
    CHECK(ops.count("slerp") == 0);  // --ops limits the run
    CHECK_THAT(quatvk_test::readFile(svg), Catch::StartsWith("<svg"));

    // The README's Performance table comes from this JSON through scripts/perf_table.py.
    const std::string cmd =
        "/usr/bin/python3 " QUATVK_SOURCE_DIR "/scripts/perf_table.py " + json + " > " + dir + "/perf.md";
    REQUIRE(std::system(cmd.c_str()) == 0);
    const std::string md = quatvk_test::readFile(dir + "/perf.md");
    CHECK_THAT(md, Catch::Contains("| to_matrix | 1,024 |"));
    CHECK_THAT(md, Catch::Contains("(glm) |"));
    CHECK_THAT(md, Catch::Contains("| first_dispatch_to_matrix | 1,024 |"));
    CHECK_THAT(md, Catch::Contains("| cli_convert_cold_cache | 1,000 |"));
}

TEST_CASE("cli: bench rejects unknown ops and bad sizes, writing nothing", "[cli][bench]") {
    const std::string dir = tempDir("bench_bad");
    auto r = runCli("bench --ops to_matrix,spin --json " + dir + "/x.json");
    CHECK(r.rc == 2);
    CHECK_THAT(r.err, Catch::Contains("unknown operation 'spin'"));
    r = runCli("bench --ops to_matrix --sizes 1024,0 --json " + dir + "/x.json");
    CHECK(r.rc == 2);
    CHECK_THAT(r.err, Catch::Contains("'0' is not a positive integer"));
    r = runCli("bench --sizes 2^x");
    CHECK(r.rc == 2);
    CHECK(!std::filesystem::exists(dir + "/x.json"));
}

TEST_CASE("cli: bench runs the track sampler modes and rotation splines, checked, with their baselines",
          "[cli][bench]") {
    (void)quatvk_test::gpu();  // no device: exit 77 (skipped), never a pass
    const std::string dir = tempDir("bench_tracks");
    const std::string json = dir + "/t.json";
    auto r = runCli("bench --quick --ops tracks_step,tracks_cubicspline,tracks_spline --sizes 1024 --no-fixed --json " +
                    json);
    INFO(r.err);
    REQUIRE(r.rc == 0);
    CHECK_THAT(r.out, Catch::Contains("check: step sample quaternion components max error"));
    CHECK_THAT(r.out, Catch::Contains("check: cubicspline sample quaternion components max error"));
    CHECK_THAT(r.out, Catch::Contains("check: spline (rotation components / 2e-6, rates and accelerations"));
    auto j = nlohmann::json::parse(quatvk_test::readFile(json));
    std::map<std::string, std::set<std::string>> backends;
    for (const auto& rec : j["results"]) {
        INFO(rec.dump());
        CHECK(rec["n"] == 1024);
        CHECK(rec["wall_ms"].is_number());
        backends[rec["op"].get<std::string>()].insert(rec["backend"].get<std::string>());
    }
    const std::set<std::string> loop = {"gpu", "cpu_ref", "plain_loop"};
    CHECK(backends["tracks_step"] == loop);
    CHECK(backends["tracks_cubicspline"] == loop);
    CHECK(backends["tracks_spline"] == std::set<std::string>{"gpu", "cpu_ref"});
    CHECK(backends.size() == 3);  // --no-fixed: no fixed-cost records
}

namespace {

unsigned benchModeOf(const std::string& path) {
    struct stat st {};
    REQUIRE(::stat(path.c_str(), &st) == 0);
    return st.st_mode & 07777;
}

}  // namespace

TEST_CASE("cli: bench --json/--svg destinations are checked before the run, by the one output writer", "[cli][bench]") {
    // No device needed: a destination that cannot be written ends the run before any timing
    // (exit 3, the writer's message, nothing created); the old writer ran the whole benchmark
    // first, then exited 2, and replaced read-only files.
    const std::string dir = tempDir("bench_dest");
    const std::string bench = "bench --quick --ops to_matrix --sizes 1 --no-fixed ";
    quatvk_test::writeFile(dir, "ro.json", "keep\n");
    REQUIRE(::chmod((dir + "/ro.json").c_str(), 0444) == 0);
    std::filesystem::create_directory(dir + "/sub");
    const std::pair<std::string, std::string> cases[] = {
        {"--json nodir/b.json", "cannot write nodir/b.json: No such file or directory"},
        {"--svg nodir/b.svg", "cannot write nodir/b.svg: No such file or directory"},
        {"--json sub", "cannot write sub: Is a directory"},
        {"--json ro.json", "cannot write ro.json: the file is read-only (mode 0444)"},
        {"--json ok.json --svg ro.json", "cannot write ro.json: the file is read-only (mode 0444)"},
    };
    for (const auto& [opt, msg] : cases) {
        INFO(opt);
        auto r = runCli(bench + opt, "", dir);
        INFO(r.out << r.err);
        CHECK(r.rc == 3);
        CHECK_THAT(r.err, Catch::Contains(msg));
        CHECK(r.out.find("check:") == std::string::npos);  // nothing was measured
        CHECK(quatvk_test::readFile(dir + "/ro.json") == "keep\n");
        CHECK(benchModeOf(dir + "/ro.json") == 0444u);
        CHECK_FALSE(std::filesystem::exists(dir + "/nodir"));
        CHECK_FALSE(std::filesystem::exists(dir + "/ok.json"));
        CHECK(std::filesystem::is_empty(dir + "/sub"));
    }
}

TEST_CASE("cli: bench writes through links and into device nodes and FIFOs, never replacing them", "[cli][bench]") {
    (void)quatvk_test::gpu();  // no device: exit 77 (skipped), never a pass
    const std::string dir = tempDir("bench_special");
    const std::string bench = "bench --quick --ops to_matrix --sizes 1 --no-fixed ";
    // The device node: as root a null device of our own in the folder (a writer that replaced
    // its target would replace the system's /dev/null as root); else /dev/null itself, which a
    // user cannot replace.
    const bool node = ::mknod((dir + "/null").c_str(), S_IFCHR | 0666, makedev(1, 3)) == 0;
    const std::string dev = node ? dir + "/null" : std::string("/dev/null");
    struct stat before {
    }, st{};
    REQUIRE(::stat(dev.c_str(), &before) == 0);
    REQUIRE(S_ISCHR(before.st_mode));
    // A symbolic link is written through (the file it names replaced, its mode kept); the device
    // node and a FIFO are written in place.
    quatvk_test::writeFile(dir, "real.json", "old\n");
    REQUIRE(::chmod((dir + "/real.json").c_str(), 0600) == 0);
    std::filesystem::create_symlink("real.json", dir + "/link.json");
    auto r = runCli(bench + "--json link.json --svg '" + dev + "'", "", dir);
    INFO(r.out << r.err);
    REQUIRE(r.rc == 0);
    CHECK(std::filesystem::is_symlink(dir + "/link.json"));
    CHECK(nlohmann::json::parse(quatvk_test::readFile(dir + "/real.json"))["header"]["ops"] ==
          nlohmann::json::array({"to_matrix"}));
    CHECK(benchModeOf(dir + "/real.json") == 0600u);
    REQUIRE(::lstat(dev.c_str(), &st) == 0);
    CHECK(S_ISCHR(st.st_mode));
    CHECK(st.st_ino == before.st_ino);
    CHECK(st.st_rdev == before.st_rdev);
    REQUIRE(::mkfifo((dir + "/fifo").c_str(), 0644) == 0);
    const std::string cmd = "cd '" + dir + "' && { timeout 120 cat fifo > got & '" QUATVK_CLI_PATH "' " + bench +
                            "--svg fifo --json '" + dev + "' >out 2>err; rc=$?; wait; exit $rc; }";
    const int status = std::system(cmd.c_str());
    INFO(quatvk_test::readFile(dir + "/out") << quatvk_test::readFile(dir + "/err"));
    REQUIRE(WIFEXITED(status));
    REQUIRE(WEXITSTATUS(status) == 0);
    CHECK_THAT(quatvk_test::readFile(dir + "/got"), Catch::StartsWith("<svg"));
    REQUIRE(::lstat((dir + "/fifo").c_str(), &st) == 0);
    CHECK(S_ISFIFO(st.st_mode));
    REQUIRE(::lstat(dev.c_str(), &st) == 0);
    CHECK(S_ISCHR(st.st_mode));
    CHECK(st.st_ino == before.st_ino);
}
