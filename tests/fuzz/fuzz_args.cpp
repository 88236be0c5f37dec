// libFuzzer target: the command-line option parser. The input is split at NUL bytes into
// arguments and parsed against the options of `quatvk convert`; every query is then made. The
// only exception allowed is UsageError (a bad command line, exit 2).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "args.hpp"

using namespace quatvk::cli;

namespace {
void check(bool ok) {
    if (!ok) std::abort();
}

const std::vector<OptionSpec>& specs() {
    static const std::vector<OptionSpec> s = {
        {"from", 0, true, "input kind", "KIND"},
        {"to", 0, true, "output kind", "KIND"},
        {"seq", 0, true, "Euler sequence", "SEQ"},
        {"degrees", 0, false, "degrees", ""},
        {"input", 'i', true, "input file", "IN"},
        {"output", 'o', true, "output file", "OUT"},
        {"n", 'n', true, "count", "N"},
        {"angle", 'a', true, "an angle", "RAD"},
        {"device", 0, true, "device\nsecond line", ""},
        {"check", 0, false, "check", ""},
        {"help", 'h', false, "help", ""},
    };
    return s;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    std::vector<std::string> argv;
    std::string cur;
    for (std::size_t i = 0; i < size; ++i) {
        if (data[i] == 0) {
            argv.push_back(cur);
            cur.clear();
        } else {
            cur += static_cast<char>(data[i]);
        }
    }
    if (!cur.empty() || size == 0) argv.push_back(cur);
    try {
        Args args(argv, specs());
        for (const auto& s : specs()) {
            const bool given = args.flag(s.longName);
            if (!s.takesValue) continue;
            const auto v = args.value(s.longName);
            check(given == v.has_value());
            check(args.value(s.longName, "dflt") == (v ? *v : std::string("dflt")));
            try {
                (void)args.integer(s.longName, 7);
            } catch (const UsageError&) {
                check(given);
            }
            try {
                const double d = args.number(s.longName, 0.5);
                check(d == d);  // finite numbers only
            } catch (const UsageError&) {
                check(given);
            }
            try {
                check(args.required(s.longName) == *v);
            } catch (const UsageError&) {
                check(!given);
            }
        }
    } catch (const UsageError&) {}
    static const std::string help = helpText("quatvk convert --from KIND --to KIND", specs());
    check(!help.empty());
    return 0;
}
