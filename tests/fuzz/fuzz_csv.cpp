// libFuzzer target: the CSV reader. The first byte picks the read spec (column counts, NaN and
// empty tables allowed or not); the rest is the file. A rejection must be quatvk::InputError;
// an accepted table must be consistent with the spec.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "io/table.hpp"
#include "quatvk/errors.hpp"
#include "spec.hpp"

using namespace quatvk::cli;

namespace {
void check(bool ok) {
    if (!ok) std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) return 0;
    const std::uint8_t mode = data[0];
    ReadSpec spec = fuzzReadSpec(mode);
    spec.what = "fuzz rows";
    const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
    try {
        const Table t = parseCsv(text, "fuzz.csv", spec);
        check(t.format == TableFormat::csv);
        check(t.values.size() == t.rows * t.cols);
        check(t.lines.size() == t.rows);
        check(t.rows > 0 || spec.allowEmpty);
        for (std::size_t r = 0; r < t.rows; ++r) {
            check(r == 0 || t.lines[r] > t.lines[r - 1]);
            for (std::size_t c = 0; c < t.cols; ++c) check(spec.allowNaN || std::isfinite(t.at(r, c)));
            check(!t.where(r).empty() && !t.where(r, t.cols ? t.cols - 1 : 0).empty());
        }
        if (t.rows > 0 && !spec.cols.empty()) {
            bool allowed = false;
            for (std::size_t c : spec.cols) allowed = allowed || c == t.cols;
            check(allowed);
        }
    } catch (const quatvk::InputError&) {
        // rejected with a message: fine
    }
    return 0;
}
