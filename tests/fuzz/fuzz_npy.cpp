// libFuzzer target: the .npy reader, header and body (parseNpy). The first byte picks the read
// spec; the rest is the file. Rejections must be quatvk::InputError (never a crash, a huge
// allocation or another exception); an accepted table must be consistent.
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
    const ReadSpec spec = fuzzReadSpec(mode);
    const std::string_view bytes(reinterpret_cast<const char*>(data + 1), size - 1);
    // The header-only parse (what readTable checks before reading the data) agrees with the
    // full parse: whenever the file is accepted, its layout is too, with the same shape.
    bool layoutOk = false;
    NpyLayout layout;
    try {
        layout = parseNpyLayout(bytes, "fuzz.npy", spec);
        layoutOk = true;
        check(layout.dataStart <= bytes.size());
        check(layout.dataBytes == layout.count * layout.itemSize);
    } catch (const quatvk::InputError&) {}
    try {
        const Table t = parseNpy(bytes, "fuzz.npy", spec);
        check(t.format == TableFormat::npy);
        check(t.values.size() == t.rows * t.cols || (t.rows == 0 && t.values.empty()));
        check(t.lines.size() == t.rows);
        check(t.rows > 0 || spec.allowEmpty);
        // Every value came out of the file: the data cannot be larger than the file.
        check(t.values.size() * 4 <= bytes.size());
        for (std::size_t i = 0; i < t.values.size(); ++i) check(spec.allowNaN || std::isfinite(t.values[i]));
        check(layoutOk && layout.rows == t.rows && layout.dataStart + layout.dataBytes == bytes.size());
    } catch (const quatvk::InputError&) {}
    return 0;
}
