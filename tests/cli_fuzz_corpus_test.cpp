// The fuzz seeds and every kept regression input (tests/fuzz/corpus/<target>/,
// tests/fuzz/regressions/<target>/) replayed in the ordinary suite, so that they run on every
// build (also under ASan + UBSan) without clang: the readers may only reject with InputError,
// the option parser only with UsageError. The byte layout is the fuzz targets' own (first byte =
// read spec for csv/npy; NUL-separated arguments for args).
#include <catch2/catch.hpp>

#include <filesystem>
#include <string>
#include <vector>

#include "args.hpp"
#include "fuzz/spec.hpp"
#include "io/table.hpp"
#include "quatvk/errors.hpp"
#include "support.hpp"

namespace fs = std::filesystem;
using namespace quatvk::cli;

namespace {

std::vector<fs::path> inputs(const std::string& target) {
    std::vector<fs::path> out;
    for (const char* kind : {"corpus", "regressions"}) {
        const fs::path dir = fs::path(QUATVK_SOURCE_DIR) / "tests" / "fuzz" / kind / target;
        if (!fs::exists(dir)) continue;
        for (const auto& e : fs::directory_iterator(dir))
            if (e.is_regular_file()) out.push_back(e.path());
    }
    return out;
}

/// true = accepted, false = rejected with InputError; anything else fails the test.
template <class F> bool acceptedOrInputError(F&& f) {
    try {
        f();
        return true;
    } catch (const quatvk::InputError&) {
        return false;
    }
}

}  // namespace

TEST_CASE("fuzz corpus: CSV and .npy seeds and regression inputs are accepted or rejected cleanly", "[cli]") {
    std::size_t csvAccepted = 0, npyAccepted = 0;
    const auto csv = inputs("csv"), npy = inputs("npy");
    REQUIRE(csv.size() >= 10);
    REQUIRE(npy.size() >= 12);
    for (const auto& p : csv) {
        INFO(p.string());
        const std::string bytes = quatvk_test::readFile(p.string());
        if (bytes.empty()) continue;
        const std::string_view body = std::string_view(bytes).substr(1);
        csvAccepted += acceptedOrInputError([&] { (void)parseCsv(body, "fuzz.csv", fuzzReadSpec(bytes[0])); });
    }
    for (const auto& p : npy) {
        INFO(p.string());
        const std::string bytes = quatvk_test::readFile(p.string());
        if (bytes.empty()) continue;
        const std::string_view body = std::string_view(bytes).substr(1);
        const bool layout =
            acceptedOrInputError([&] { (void)parseNpyLayout(body, "fuzz.npy", fuzzReadSpec(bytes[0])); });
        const bool full = acceptedOrInputError([&] { (void)parseNpy(body, "fuzz.npy", fuzzReadSpec(bytes[0])); });
        CHECK((layout || !full));  // whatever parseNpy accepts, the header-only parse accepts
        npyAccepted += full;
    }
    // The seeds hold both kinds: valid files and rejections.
    CHECK(csvAccepted > 0);
    CHECK(csvAccepted < csv.size());
    CHECK(npyAccepted > 0);
    CHECK(npyAccepted < npy.size());
}

TEST_CASE("fuzz corpus: option-parser seeds and regression inputs parse or throw UsageError", "[cli]") {
    const std::vector<OptionSpec> specs = {
        {"from", 0, true, "", ""},     {"to", 0, true, "", ""},      {"seq", 0, true, "", ""},
        {"degrees", 0, false, "", ""}, {"input", 'i', true, "", ""}, {"output", 'o', true, "", ""},
        {"n", 'n', true, "", ""},      {"angle", 'a', true, "", ""}, {"device", 0, true, "", ""},
        {"check", 0, false, "", ""},   {"help", 'h', false, "", ""},
    };
    const auto files = inputs("args");
    REQUIRE(files.size() >= 10);
    std::size_t parsed = 0;
    for (const auto& p : files) {
        INFO(p.string());
        const std::string bytes = quatvk_test::readFile(p.string());
        std::vector<std::string> argv;
        std::string cur;
        for (char c : bytes) {
            if (c == '\0') {
                argv.push_back(cur);
                cur.clear();
            } else {
                cur += c;
            }
        }
        if (!cur.empty() || bytes.empty()) argv.push_back(cur);
        try {
            Args args(argv, specs);
            ++parsed;
            for (const auto& s : specs) {
                if (!s.takesValue) continue;
                try {
                    (void)args.integer(s.longName, 1);
                } catch (const UsageError&) {}
                try {
                    (void)args.number(s.longName, 1);
                } catch (const UsageError&) {}
            }
        } catch (const UsageError&) {}
    }
    CHECK(parsed > 0);
    CHECK(parsed < files.size());
}
