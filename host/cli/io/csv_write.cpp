#include "csv_write.hpp"

#include <algorithm>
#include <charconv>
#include <exception>
#include <type_traits>

#include "common.hpp"
#include "csv_threads.hpp"
#include "format_g9.hpp"
#include "output.hpp"

namespace quatvk::cli::io {

namespace {

/// Appends whole rows of values to `buf` as CSV text: 9 significant digits (std::to_chars in
/// the general format, the same text as printf's %.9g), ',' between values, '\n' after a row.
template <class T> void formatCsvRows(std::string& buf, std::size_t cols, std::span<const T> values) {
    // A float or double in 9 digits takes at most 16 characters (formatG9's bound; to_chars'
    // longest is "-2.22507386e-308"), and one separator: the room of all rows is made at once
    // (one resize, not a zero-filled resize per row), then cut to what was written.
    constexpr std::size_t kMaxValue = 17;
    const std::size_t rows = cols ? values.size() / cols : 0;
    const std::size_t at = buf.size();
    buf.resize(at + rows * cols * kMaxValue);
    char* p = buf.data() + at;
    char* const end = buf.data() + buf.size();
    for (std::size_t r = 0; r < rows; ++r) {
        for (std::size_t c = 0; c < cols; ++c) {
            if (c) *p++ = ',';
            if constexpr (std::is_same_v<T, float>)
                p = formatG9(p, values[r * cols + c]);  // the same characters, faster (format_g9.hpp)
            else
                p = std::to_chars(p, end, static_cast<double>(values[r * cols + c]), std::chars_format::general, 9).ptr;
        }
        *p++ = '\n';
    }
    buf.resize(static_cast<std::size_t>(p - buf.data()));
}

/// Rows per piece of threaded CSV formatting, and the pieces for `rows` (under 2: one thread).
constexpr std::size_t kCsvRowsPerPiece = 16384;
std::size_t csvPieces(std::size_t rows) { return std::min(csvThreads(), rows / kCsvRowsPerPiece); }

}  // namespace

template <class T>
std::vector<std::string> formatCsvPieces(std::size_t cols, std::span<const T> values, std::string& small) {
    const std::size_t rows = cols ? values.size() / cols : 0;
    const std::size_t parts = csvPieces(rows);
    if (parts < 2) {
        formatCsvRows(small, cols, values);
        return {};
    }
    std::vector<std::string> texts(parts);
    const auto errors = runParts(parts, [&](std::size_t k) {
        const std::size_t r0 = rows * k / parts, r1 = rows * (k + 1) / parts;
        formatCsvRows(texts[k], cols, values.subspan(r0 * cols, (r1 - r0) * cols));
    });
    for (const auto& e : errors)
        if (e) std::rethrow_exception(e);
    return texts;
}

namespace {

/// Writes rows of values as CSV text. Formatting (std::to_chars, most of the time of a CSV
/// output) is split over the cores in pieces of whole rows, each into its own buffer
/// (formatCsvPieces); the pieces are written in order, so the bytes are those of one thread.
/// `buf` holds text still to be written before these rows, and what is left of it afterwards
/// (at most 1 MiB).
template <class T> void appendCsv(OutputFile& out, std::string& buf, std::size_t cols, std::span<const T> values) {
    const std::size_t rows = cols ? values.size() / cols : 0;
    if (csvPieces(rows) < 2) {
        for (std::size_t r0 = 0; r0 < rows; r0 += kCsvRowsPerPiece) {
            const std::size_t n = std::min(kCsvRowsPerPiece, rows - r0);
            formatCsvRows(buf, cols, values.subspan(r0 * cols, n * cols));
            if (buf.size() >= kChunk) {
                out.write(buf);
                buf.clear();
            }
        }
        return;
    }
    const std::vector<std::string> texts = formatCsvPieces(cols, values, buf);
    if (!buf.empty()) {
        out.write(buf);
        buf.clear();
    }
    for (const auto& t : texts) out.write(t);
}

}  // namespace

template <class T> void writeCsv(OutputFile& out, std::size_t rows, std::size_t cols, std::span<const T> values) {
    std::string buf;
    buf.reserve(kChunk + 1024);
    appendCsv(out, buf, cols, values.first(rows * cols));
    out.write(buf);
}

template std::vector<std::string> formatCsvPieces<float>(std::size_t, std::span<const float>, std::string&);
template void writeCsv<float>(OutputFile&, std::size_t, std::size_t, std::span<const float>);
template void writeCsv<double>(OutputFile&, std::size_t, std::size_t, std::span<const double>);

}  // namespace quatvk::cli::io
