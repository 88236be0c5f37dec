// Tests for the CLI's option parser (host/cli/args.*).
#include <catch2/catch.hpp>

#include <regex>
#include <stdexcept>
#include <string>
#include <vector>

#include "args.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/version.hpp"
#include "support.hpp"

using Catch::Matchers::Contains;
using Catch::Matchers::Equals;
using quatvk::cli::Args;
using quatvk::cli::helpText;
using quatvk::cli::OptionSpec;
using quatvk::cli::UsageError;

namespace {

std::vector<OptionSpec> specs() {
    return {
        {"from", 'i', true, "input file (CSV or .npy)", "FILE"},
        {"out", 'o', true, "output file, - for stdout", "FILE"},
        {"count", 'n', true, "how many", "N"},
        {"angle", 0, true, "angle in radians", ""},
        {"verbose", 'v', false, "print more", ""},
        {"double", 0, false, "use float64", ""},
    };
}

Args parse(std::vector<std::string> argv) { return Args(std::move(argv), specs()); }

}  // namespace

TEST_CASE("args: accepted forms", "[cli]") {
    SECTION("--name value, --name=value, -i value, -ivalue") {
        const Args a = parse({"--from", "in.csv", "--out=o.npy", "-n", "12", "--verbose"});
        CHECK(a.value("from") == std::optional<std::string>("in.csv"));
        CHECK(a.value("out", "x") == "o.npy");
        CHECK(a.integer("count", 0) == 12);
        CHECK(a.flag("verbose"));
        CHECK_FALSE(a.flag("double"));
        CHECK_FALSE(a.value("angle").has_value());
        CHECK(a.value("angle", "0.5") == "0.5");
        CHECK(a.number("angle", 0.25) == 0.25);
        CHECK(a.flag("from"));
        CHECK_FALSE(a.flag("angle"));

        const Args b = parse({"-iin.csv", "-o=out.csv", "-v", "--double"});
        CHECK(b.required("from") == "in.csv");
        CHECK(b.required("out") == "out.csv");
        CHECK(b.flag("verbose"));
        CHECK(b.flag("double"));
    }
    SECTION("a lone - is a value") {
        const Args a = parse({"-o", "-", "--from", "-"});
        CHECK(a.required("out") == "-");
        CHECK(a.required("from") == "-");
    }
    SECTION("negative numbers are values") {
        const Args a = parse({"--angle", "-0.5", "-n", "-3"});
        CHECK(a.number("angle", 0) == -0.5);
        CHECK(a.integer("count", 0) == -3);
        CHECK(parse({"--angle", "-1e-3"}).number("angle", 0) == -1e-3);
        CHECK(parse({"--angle=-.5"}).number("angle", 0) == -0.5);
    }
    SECTION("values with '=' or starting with '-' via --name=") {
        CHECK(parse({"--from=a=b.csv"}).required("from") == "a=b.csv");
        CHECK(parse({"--from=--odd"}).required("from") == "--odd");
        // An empty value is refused: "empty values" below.
    }
    SECTION("nothing given") {
        const Args a = parse({});
        CHECK_FALSE(a.flag("verbose"));
        CHECK(a.integer("count", 7) == 7);
        CHECK(a.value("out", "-") == "-");
    }
    SECTION("integer forms") {
        CHECK(parse({"-n", "+5"}).integer("count", 0) == 5);
        CHECK(parse({"-n", "9223372036854775807"}).integer("count", 0) == 9223372036854775807LL);
    }
}

TEST_CASE("args: rejections name the offending argument", "[cli]") {
    SECTION("unknown options") {
        CHECK_THROWS_AS(parse({"--frm", "x"}), UsageError);
        CHECK_THROWS_AS(parse({"--frm", "x"}), quatvk::InvalidArgument);
        CHECK_THROWS_WITH(parse({"--frm", "x"}), Equals("unknown option '--frm' (did you mean --from?)"));
        CHECK_THROWS_WITH(parse({"--zzzzzz"}), Equals("unknown option '--zzzzzz'"));
        CHECK_THROWS_WITH(parse({"-x"}), Equals("unknown option '-x'"));
        CHECK_THROWS_WITH(parse({"--bogus=1"}), Contains("'--bogus=1'"));
    }
    SECTION("missing values") {
        CHECK_THROWS_WITH(parse({"--from"}), Equals("option '--from' needs a value (--from FILE)"));
        CHECK_THROWS_WITH(parse({"-i"}), Equals("option '-i' needs a value (--from FILE)"));
        CHECK_THROWS_WITH(parse({"--from", "--out", "x"}),
                          Contains("option '--from' needs a value, got option '--out'") && Contains("--from=FILE"));
        CHECK_THROWS_WITH(parse({"-o", "-v"}), Contains("option '-o' needs a value, got option '-v'"));
        CHECK_THROWS_WITH(parse({"--angle"}), Contains("--angle VALUE"));
    }
    SECTION("empty values (a script's unset variable) are refused, never read as stdin or stdout") {
        CHECK_THROWS_WITH(parse({"--from", ""}),
                          Equals("option --from got an empty value (FILE; '-' means stdin or stdout)"));
        CHECK_THROWS_WITH(parse({"-i", ""}), Contains("option --from got an empty value"));
        CHECK_THROWS_WITH(parse({"--from="}), Contains("option --from got an empty value"));
        CHECK_THROWS_WITH(parse({"-i="}), Contains("option --from got an empty value"));
        CHECK(parse({"-i", "-"}).value("from", "") == "-");
    }
    SECTION("values given to flags") {
        CHECK_THROWS_WITH(parse({"--verbose=yes"}), Equals("option --verbose takes no value (got '--verbose=yes')"));
        CHECK_THROWS_WITH(parse({"-vx"}), Contains("takes no value") && Contains("'-vx'"));
    }
    SECTION("repeated options, also mixing long and short names") {
        CHECK_THROWS_WITH(parse({"--from", "a", "--from", "b"}), Contains("option --from given more than once"));
        CHECK_THROWS_WITH(parse({"--from", "a", "-i", "b"}),
                          Contains("--from given more than once") && Contains("'-i'"));
        CHECK_THROWS_WITH(parse({"-v", "--verbose"}), Contains("--verbose given more than once"));
    }
    SECTION("stray positional arguments") {
        CHECK_THROWS_WITH(parse({"in.csv"}), Equals("unexpected argument 'in.csv'"));
        CHECK_THROWS_WITH(parse({"--from", "a", "b"}), Equals("unexpected argument 'b'"));
        CHECK_THROWS_WITH(parse({"-"}), Equals("unexpected argument '-'"));
        CHECK_THROWS_WITH(parse({"--"}), Equals("unexpected argument '--'"));
        CHECK_THROWS_WITH(parse({"-5"}), Equals("unexpected argument '-5'"));
    }
    SECTION("bad integers and numbers") {
        CHECK_THROWS_WITH(parse({"-n", "abc"}).integer("count", 0),
                          Equals("option --count expects an integer, got 'abc'"));
        CHECK_THROWS_WITH(parse({"-n", "1.5"}).integer("count", 0), Contains("expects an integer, got '1.5'"));
        CHECK_THROWS_WITH(parse({"-n", ""}), Contains("option --count got an empty value"));
        CHECK_THROWS_WITH(parse({"-n", "+-1"}).integer("count", 0), Contains("expects an integer"));
        CHECK_THROWS_WITH(parse({"-n", "99999999999999999999"}).integer("count", 0), Contains("out of range"));
        CHECK_THROWS_AS(parse({"-n", "x"}).integer("count", 0), UsageError);
        CHECK_THROWS_WITH(parse({"--angle", "nan"}).number("angle", 0), Contains("expects a finite number"));
        CHECK_THROWS_WITH(parse({"--angle", "1x"}).number("angle", 0), Contains("got '1x'"));
        CHECK_THROWS_WITH(parse({"--angle", "+-1"}).number("angle", 0), Contains("got '+-1'"));
    }
    SECTION("missing required option") {
        CHECK_THROWS_AS(parse({}).required("from"), UsageError);
        CHECK_THROWS_WITH(parse({}).required("from"), Equals("missing required option --from"));
    }
    SECTION("programming errors are logic errors") {
        CHECK_THROWS_AS(parse({}).flag("nope"), std::logic_error);
        CHECK_THROWS_AS(parse({}).value("verbose"), std::logic_error);
        CHECK_THROWS_AS(Args({}, {{"a", 'x', false, "", ""}, {"b", 'x', false, "", ""}}), std::logic_error);
        CHECK_THROWS_AS(Args({}, {{"a", 0, false, "", ""}, {"a", 0, true, "", ""}}), std::logic_error);
    }
}

TEST_CASE("args: help text", "[cli]") {
    const std::string h = helpText("quatvk rotate --from FILE [options]", specs());
    CHECK_THAT(h, Contains("usage: quatvk rotate --from FILE [options]\n\noptions:\n"));
    CHECK_THAT(h, Contains("  -i, --from FILE    input file (CSV or .npy)\n"));
    CHECK_THAT(h, Contains("      --angle VALUE  angle in radians\n"));
    CHECK_THAT(h, Contains("  -v, --verbose      print more\n"));
    CHECK(h.back() == '\n');

    // Long help is wrapped and aligned; '\n' starts a new line.
    const std::vector<OptionSpec> s{
        {"x", 0, false, std::string(30, 'a') + " " + std::string(30, 'b') + " " + std::string(30, 'c') + "\nsecond",
         ""}};
    const std::string w = helpText("", s);
    CHECK(w.rfind("options:\n", 0) == 0);
    CHECK_THAT(w, Contains("  --x  ") && Contains("\n" + std::string(11, ' ') + std::string(30, 'c') + "\n") &&
                      Contains("\n" + std::string(11, ' ') + "second\n"));
    for (std::size_t p = 0, q; (q = w.find('\n', p)) != std::string::npos; p = q + 1) CHECK(q - p <= 80);
    CHECK(helpText("tool", {}) == "usage: tool\n");
}

TEST_CASE("cli: --version prints the version of the build", "[cli]") {
    const std::string expected = std::string("quatvk ") + quatvk::kVersion + "\n";
    CHECK(std::regex_match(quatvk::kVersion, std::regex(R"(\d+\.\d+\.\d+)")));
    for (const char* form : {"--version", "version"}) {
        INFO(form);
        auto r = quatvk_test::runCli(form);
        CHECK(r.rc == 0);
        CHECK(r.out == expected);
        CHECK(r.err.empty());
    }
    auto help = quatvk_test::runCli("--help");
    CHECK(help.rc == 0);
    CHECK_THAT(help.out, Contains("quatvk --version"));
}
