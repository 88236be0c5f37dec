#include "csv_read.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <system_error>
#include <type_traits>

#include <fast_float/fast_float.h>

#include "common.hpp"
#include "csv_threads.hpp"
#include "number.hpp"

namespace quatvk::cli::io {

namespace {

/// Header text: valid UTF-8 without control characters; `letter` is set when it holds a letter
/// ('_' and any non-ASCII character count as one).
bool printableText(std::string_view f, bool& letter) {
    for (std::size_t i = 0; i < f.size();) {
        const auto c = static_cast<unsigned char>(f[i]);
        if (c < 0x80) {
            if (c < 0x20 || c == 0x7f) return false;
            if (std::isalpha(c) || c == '_') letter = true;
            ++i;
            continue;
        }
        const std::size_t len = c >= 0xc2 && c <= 0xdf   ? 2
                                : c >= 0xe0 && c <= 0xef ? 3
                                : c >= 0xf0 && c <= 0xf4 ? 4
                                                         : 0;
        if (len == 0 || i + len > f.size()) return false;
        for (std::size_t k = 1; k < len; ++k)
            if ((static_cast<unsigned char>(f[i + k]) & 0xc0) != 0x80) return false;
        letter = true;
        i += len;
    }
    return true;
}

/// A header line holds names: every field printable text (no binary garbage), and some field
/// with a letter ("x,y,z,w", "qx [1]", "angle (deg)"; not "-,-,-" nor "\x00\x01"). Returns the
/// index of the field that disqualifies the line, or nullopt for a header.
std::optional<std::size_t> notHeader(const std::vector<std::string_view>& fields) {
    bool letter = false;
    for (std::size_t k = 0; k < fields.size(); ++k)
        if (!printableText(fields[k], letter)) return k;
    if (!letter) return 0;
    return std::nullopt;
}

bool isBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

/// Splits a (non-blank) line into fields separated by commas and/or white space.
void splitFields(std::string_view line, const std::string& source, std::size_t lineNo,
                 std::vector<std::string_view>& fields) {
    fields.clear();
    bool afterComma = false;
    std::size_t i = 0;
    const std::size_t n = line.size();
    auto emptyField = [&]() {
        inputError(source + ":" + std::to_string(lineNo) + ":" + std::to_string(fields.size() + 1) +
                   ": empty field (two commas in a row, or a comma at the start or end of the line)");
    };
    while (true) {
        while (i < n && isBlank(line[i])) ++i;
        if (i == n) {
            if (afterComma) emptyField();
            break;
        }
        if (line[i] == ',') {
            if (fields.empty() || afterComma) emptyField();
            afterComma = true;
            ++i;
            continue;
        }
        const std::size_t start = i;
        while (i < n && line[i] != ',' && !isBlank(line[i])) ++i;
        fields.push_back(line.substr(start, i - start));
        afterComma = false;
    }
}

/// The common case of a data line after the first one, in one pass: `cols` numbers separated
/// by commas and/or white space, each one fast_float takes whole and finds finite and non-zero
/// (the numbers parseNumber accepts without a second look). Writes them to out and returns
/// true; returns false for anything else (a comment, a blank line, '+', a zero, NaN, a wrong
/// field count, a malformed token...), which csvLine then parses as it always did, with its
/// messages. A field here is what splitFields makes one (a run of characters other than ','
/// and blanks), so the numbers are those of the full path.
template <class T> bool fastRow(std::string_view line, std::size_t cols, T* out) {
    const char* p = line.data();
    const char* const end = p + line.size();
    for (std::size_t k = 0; k < cols; ++k) {
        const char* q = p;
        while (q != end && isBlank(*q)) ++q;
        if (k > 0) {
            if (q != end && *q == ',') {
                ++q;
                while (q != end && isBlank(*q)) ++q;
            } else if (q == p) {
                return false;  // no separator
            }
        }
        if (q == end || *q == '+' || *q == ',' || *q == '#') return false;
        T v;
        const auto r = fast_float::from_chars(q, end, v, fast_float::chars_format::general);
        if (r.ec != std::errc() || v == 0 || !std::isfinite(v)) return false;
        if (r.ptr != end && *r.ptr != ',' && !isBlank(*r.ptr)) return false;  // the field goes on: "1.5x", "1e"
        out[k] = v;
        p = r.ptr;
    }
    while (p != end && isBlank(*p)) ++p;
    return p == end;  // (a ',' or another field: the full path)
}

/// Bytes of CSV text per parse piece: an input under two pieces (1 MiB) is parsed on one thread.
constexpr std::size_t kParseBytesPerPiece = std::size_t(1) << 19;

}  // namespace

template <class T>
void csvLine(std::string_view line, CsvState& st, Table& t, std::vector<T>& vals, const std::string& source,
             const ReadSpec& spec) {
    static_assert(std::is_same_v<T, double> || std::is_same_v<T, float>);
    std::vector<std::string_view>& fields = st.fields;
    std::vector<T>& row = [&]() -> std::vector<T>& {
        if constexpr (std::is_same_v<T, float>) return st.rowF;
        else return st.row;
    }();
    if (constexpr std::size_t kMaxFast = 16; st.firstDataLine != 0 && st.cols <= kMaxFast) {
        T v[kMaxFast];
        bool ok = fastRow(line, st.cols, v);
        if constexpr (std::is_same_v<T, double>)  // a value beyond float32 goes to the full path, which names it
            for (std::size_t k = spec.firstFloat32Col(); ok && k < st.cols; ++k) ok = !beyondFloat32(v[k]);
        if (ok) {
            vals.insert(vals.end(), v, v + st.cols);
            t.lines.push_back(++st.lineNo);
            t.cols = st.cols;
            ++t.rows;
            return;
        }
    }
    const std::size_t lineNo = ++st.lineNo;
    std::size_t first = 0;
    while (first < line.size() && isBlank(line[first])) ++first;
    if (first == line.size() || line[first] == '#') return;

    splitFields(line, source, lineNo, fields);
    auto at = [&] { return source + ":" + std::to_string(lineNo); };

    row.clear();
    std::optional<std::size_t> bad;
    NumParse badKind = NumParse::ok;
    for (std::size_t k = 0; k < fields.size(); ++k) {
        T v = 0;
        const NumParse r = parseNumber(fields[k], v);
        if (r == NumParse::ok) {
            row.push_back(v);
        } else if (!bad) {
            bad = k;
            badKind = r;
        }
    }
    if (bad) {
        const std::optional<std::size_t> notName = notHeader(fields);
        if (!st.seenContent && row.empty() && badKind == NumParse::notNumber && !notName) {  // header line
            st.seenContent = true;
            return;
        }
        if (!st.seenContent && row.empty() && badKind == NumParse::notNumber)
            inputError(at() + ":" + std::to_string(*notName + 1) + ": not a number: " + quoteToken(fields[*notName]) +
                       " (and not a header line either: a header holds names, printable text with letters)");
        std::string msg = at() + ":" + std::to_string(*bad + 1) + ": ";
        if (badKind == NumParse::outOfRange) {
            msg += "number out of range: " + quoteToken(fields[*bad]);
        } else if (badKind == NumParse::outOfFloatRange) {
            msg += beyondFloat32Message(quoteToken(fields[*bad]));
        } else {
            msg += "not a number: " + quoteToken(fields[*bad]);
            if (row.empty())
                msg += st.firstDataLine == 0 ? std::string(" (only one header line is allowed)")
                                             : " (a header line is only allowed before the first data line, line " +
                                                   std::to_string(st.firstDataLine) + ")";
        }
        inputError(msg);
    }
    st.seenContent = true;

    if (st.firstDataLine == 0) {
        if (!colsAllowed(spec, fields.size()))
            inputError(at() + ": expected " + columnChoice(spec.cols) + forWhat(spec) + ", got " +
                       std::to_string(fields.size()));
        st.cols = fields.size();
        st.firstDataLine = lineNo;
    } else if (fields.size() != st.cols) {
        inputError(at() + ": expected " + columnChoice({st.cols}) + forWhat(spec) + " (as in line " +
                   std::to_string(st.firstDataLine) + "), got " + std::to_string(fields.size()));
    }
    if (!spec.allowNaN) {
        for (std::size_t k = 0; k < row.size(); ++k)
            if (!std::isfinite(row[k]))
                inputError(at() + ":" + std::to_string(k + 1) + ": non-finite value " + quoteToken(fields[k]) +
                           " (NaN and infinity are not allowed here)");
    }
    if constexpr (std::is_same_v<T, double>)
        for (std::size_t k = spec.firstFloat32Col(); k < row.size(); ++k)
            if (beyondFloat32(row[k]))
                inputError(at() + ":" + std::to_string(k + 1) + ": " + beyondFloat32Message(quoteToken(fields[k])));
    t.cols = st.cols;
    vals.insert(vals.end(), row.begin(), row.end());
    t.lines.push_back(lineNo);
    ++t.rows;
}

template <class T>
void parseCsvLinesParallel(std::string_view text, CsvState& st, Table& t, std::vector<T>& vals,
                           const std::string& source, const ReadSpec& spec) {
    const std::size_t parts = std::min(csvThreads(), text.size() / kParseBytesPerPiece);
    auto oneThread = [&] {
        std::size_t pos = 0;
        while (pos < text.size()) {
            const std::size_t nl = text.find('\n', pos);
            csvLine(text.substr(pos, nl - pos), st, t, vals, source, spec);
            pos = nl + 1;
        }
    };
    if (parts < 2) return oneThread();
    std::vector<std::size_t> cut(parts + 1, text.size());
    cut[0] = 0;
    for (std::size_t k = 1; k < parts; ++k) {
        const std::size_t nl = text.find('\n', std::max(cut[k - 1], text.size() * k / parts));
        cut[k] = nl == std::string_view::npos ? text.size() : nl + 1;
    }
    struct Piece {
        Table t;
        std::vector<T> vals;
        CsvState st;
    };
    std::vector<Piece> pieces(parts);
    const auto errors = runParts(parts, [&](std::size_t k) {
        Piece& p = pieces[k];
        p.st = st;
        p.st.lineNo = 0;
        p.vals.reserve((cut[k + 1] - cut[k]) / 4);
        p.t.lines.reserve((cut[k + 1] - cut[k]) / 16);
        std::size_t pos = cut[k];
        while (pos < cut[k + 1]) {
            const std::size_t nl = text.find('\n', pos);
            csvLine(text.substr(pos, nl - pos), p.st, p.t, p.vals, source, spec);
            pos = nl + 1;
        }
    });
    for (const auto& e : errors)
        if (e) return oneThread();
    std::size_t base = st.lineNo, rows = 0;
    for (const Piece& p : pieces) rows += p.t.rows;
    vals.reserve(vals.size() + rows * st.cols);
    t.lines.reserve(t.lines.size() + rows);
    for (Piece& p : pieces) {
        vals.insert(vals.end(), p.vals.begin(), p.vals.end());
        for (const std::size_t l : p.t.lines) t.lines.push_back(base + l);
        t.rows += p.t.rows;
        base += p.st.lineNo;
    }
    if (t.rows > 0) t.cols = st.cols;
    st.lineNo = base;
}

template void csvLine<double>(std::string_view, CsvState&, Table&, std::vector<double>&, const std::string&,
                              const ReadSpec&);
template void csvLine<float>(std::string_view, CsvState&, Table&, std::vector<float>&, const std::string&,
                             const ReadSpec&);
template void parseCsvLinesParallel<double>(std::string_view, CsvState&, Table&, std::vector<double>&,
                                            const std::string&, const ReadSpec&);
template void parseCsvLinesParallel<float>(std::string_view, CsvState&, Table&, std::vector<float>&, const std::string&,
                                           const ReadSpec&);

}  // namespace quatvk::cli::io

namespace quatvk::cli {

using namespace io;

Table parseCsv(std::string_view text, const std::string& source, const ReadSpec& spec) {
    Table t;
    t.source = source;
    t.format = TableFormat::csv;
    if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // UTF-8 byte order mark

    CsvState st;
    std::size_t pos = 0;
    // Line by line up to the first data line (header, comments, the column count), then the
    // complete lines after it on all cores, then a last line without its '\n'.
    while (pos < text.size() && st.firstDataLine == 0) {
        const std::size_t nl = text.find('\n', pos);
        std::string_view line = text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
        pos = (nl == std::string_view::npos) ? text.size() : nl + 1;
        csvLine(line, st, t, t.values, source, spec);
    }
    const std::size_t lastNl = text.rfind('\n');
    if (pos < text.size() && lastNl != std::string_view::npos && lastNl >= pos) {
        parseCsvLinesParallel(text.substr(pos, lastNl + 1 - pos), st, t, t.values, source, spec);
        pos = lastNl + 1;
    }
    if (pos < text.size()) csvLine(text.substr(pos), st, t, t.values, source, spec);
    if (t.rows == 0 && spec.cols.size() == 1) t.cols = spec.cols[0];
    checkEmpty(t, spec);
    return t;
}

}  // namespace quatvk::cli
