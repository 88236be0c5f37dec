// quatvk align --robust / --threshold: a motion recovered despite outliers, the JSON inlier count
// and flags, bad options exit 2.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <string>

#include "support.hpp"

using quatvk_test::numbers;
using quatvk_test::runCli;
using quatvk_test::tempDir;
using quatvk_test::writeFile;

namespace {

/// 16 points moved by Rz(90) + (1, 2, 3), 4 of them moved 8 further (outliers); rows prefixed
/// with `id,` when given.
void makeFiles(const std::string& dir, std::string& a, std::string& b, const std::string& id = "") {
    for (int i = 0; i < 16; ++i) {
        const double p[3] = {std::sin(1.3 * i), std::cos(0.7 * i + 0.3), std::sin(0.9 * i + 1.1)};
        double q[3] = {-p[1] + 1, p[0] + 2, p[2] + 3};
        if (i % 4 == 1) q[0] += 8, q[1] -= 3;
        char la[128], lb[128];
        std::snprintf(la, sizeof la, "%s%.9g,%.9g,%.9g\n", id.c_str(), p[0], p[1], p[2]);
        std::snprintf(lb, sizeof lb, "%s%.9g,%.9g,%.9g\n", id.c_str(), q[0], q[1], q[2]);
        a += la;
        b += lb;
    }
    (void)dir;
}

}  // namespace

TEST_CASE("cli: align --robust recovers the motion despite outliers", "[cli][gpu]") {
    const std::string dir = tempDir("align_robust");
    std::string a, b;
    makeFiles(dir, a, b);
    writeFile(dir, "a.csv", a);
    writeFile(dir, "b.csv", b);
    const double s = std::sqrt(0.5);
    auto plain = runCli("align --src a.csv --dst b.csv", "", dir);
    REQUIRE(plain.rc == 0);
    auto vp = numbers(plain.out);
    REQUIRE(vp.size() == 10);
    CHECK(std::fabs(vp[2] - s) > 1e-2);  // the plain fit is pulled off
    for (const char* loss : {"huber", "cauchy", "geman_mcclure", "tls"})
        for (const char* dev : {"", " --device cpu"}) {
            INFO(loss << dev);
            auto r = runCli(std::string("align --src a.csv --dst b.csv --robust ") + loss + " --threshold 0.01" + dev,
                            "", dir);
            REQUIRE(r.rc == 0);
            auto v = numbers(r.out);
            REQUIRE(v.size() == 10);
            const double tol = std::string(loss) == "huber" ? 2e-2 : 1e-5;
            CHECK(v[2] == Approx(s).margin(tol));
            CHECK(v[3] == Approx(s).margin(tol));
            CHECK(v[9] == 0);
        }
    auto j = runCli("align --src a.csv --dst b.csv --robust tls --threshold 0.01 --json", "", dir);
    REQUIRE(j.rc == 0);
    CHECK_THAT(j.out, Catch::Contains("\"inliers\": 12"));
    CHECK_THAT(j.out, Catch::Contains("\"flags\": 0"));
    auto chk = runCli("align --src a.csv --dst b.csv --robust cauchy --check", "", dir);
    CHECK(chk.rc == 0);
    // Groups: a two-point group is flagged 32 (with the plain fit's flags) and the others fitted.
    std::string ga, gb, sa, sb;
    makeFiles(dir, ga, gb, "1,");
    makeFiles(dir, sa, sb, "2,");
    ga += sa.substr(0, sa.find('\n', sa.find('\n') + 1) + 1);
    gb += sb.substr(0, sb.find('\n', sb.find('\n') + 1) + 1);
    writeFile(dir, "ga.csv", ga);
    writeFile(dir, "gb.csv", gb);
    auto g = runCli("align --src ga.csv --dst gb.csv --groups --robust cauchy --threshold 0.01 --json", "", dir);
    REQUIRE(g.rc == 0);
    CHECK_THAT(g.out, Catch::Contains("\"inliers\": 12"));
    CHECK_THAT(g.out, Catch::Contains("\"flags\": 35"));  // 1 + 2 + 32
    CHECK_THAT(g.err, Catch::Contains("1 problem(s) flagged"));
}

TEST_CASE("cli: align rejects bad robust options with exit 2", "[cli]") {
    const std::string dir = tempDir("align_robust_bad");
    std::string a, b;
    makeFiles(dir, a, b);
    writeFile(dir, "a.csv", a);
    writeFile(dir, "b.csv", b);
    for (const char* bad : {"--robust bisquare", "--robust huber --threshold 0", "--robust huber --threshold -1",
                            "--robust huber --threshold nan", "--robust huber --threshold inf",
                            "--robust huber --threshold 1x", "--threshold 0.1"}) {
        INFO(bad);
        auto r = runCli(std::string("align --src a.csv --dst b.csv ") + bad, "", dir);
        CHECK(r.rc == 2);
        CHECK(r.out.empty());
        CHECK_THAT(r.err,
                   Catch::Contains(std::string(bad).find("threshold") != std::string::npos ? "threshold" : "robust"));
    }
}
