#include "table.hpp"

#include "format_g9.hpp"

#include <algorithm>
#include <atomic>
#include <bit>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <condition_variable>
#include <deque>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <mutex>
#include <optional>
#include <exception>
#include <system_error>
#include <type_traits>
#include <thread>

#include <csignal>

#include <fcntl.h>
#include <sys/types.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fast_float/fast_float.h>

#include "mapped_file.hpp"
#include "output.hpp"
#include "quatvk/errors.hpp"

namespace quatvk::cli {

// ---- small helpers ----------------------------------------------------------------------------------

namespace {

constexpr std::string_view kNpyMagic{"\x93NUMPY", 6};
constexpr std::size_t kNpyMaxHeader = 1 << 20;  // numpy writes a few hundred bytes; 1 MiB is plenty

bool isStdio(const std::string& path) { return path.empty() || path == "-"; }

bool hasNpyExtension(const std::string& path) {
    if (path.size() < 4) return false;
    std::string ext = path.substr(path.size() - 4);
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return ext == ".npy";
}

/// 'token' for messages: printable ASCII kept, everything else as \xNN, long tokens cut short.
std::string quoteToken(std::string_view s) {
    constexpr std::size_t limit = 40;
    std::string out = "'";
    for (std::size_t i = 0; i < s.size() && i < limit; ++i) {
        const auto c = static_cast<unsigned char>(s[i]);
        if (c >= 0x20 && c < 0x7f) {
            out += static_cast<char>(c);
        } else {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\x%02x", static_cast<unsigned>(c));
            out += buf;
        }
    }
    if (s.size() > limit) out += "...";
    out += "'";
    return out;
}

/// "4 columns", "1 or 2 columns", "3, 4 or 9 columns"
std::string columnChoice(const std::vector<std::size_t>& cols) {
    std::string s;
    for (std::size_t i = 0; i < cols.size(); ++i) {
        if (i > 0) s += (i + 1 == cols.size()) ? " or " : ", ";
        s += std::to_string(cols[i]);
    }
    s += (cols.size() == 1 && cols[0] == 1) ? " column" : " columns";
    return s;
}

std::string forWhat(const ReadSpec& spec) { return spec.what.empty() ? std::string() : " for " + spec.what; }

bool colsAllowed(const ReadSpec& spec, std::size_t n) {
    return spec.cols.empty() || std::find(spec.cols.begin(), spec.cols.end(), n) != spec.cols.end();
}

[[noreturn]] void inputError(const std::string& msg) { throw InputError(msg); }

void checkEmpty(const Table& t, const ReadSpec& spec) {
    if (t.rows == 0 && !spec.allowEmpty)
        inputError(t.source + ": no rows" + (spec.what.empty() ? "" : " (expected " + spec.what + ")"));
}

enum class NumParse { ok, notNumber, outOfRange, outOfFloatRange };

/// One leading '+' is allowed (not "++" or "+-"); false for a token with no number after it.
bool skipPlus(const char*& b, const char* e) {
    if (b != e && *b == '+') {
        ++b;
        if (b != e && (*b == '+' || *b == '-')) return false;
    }
    return b != e;
}

NumParse parseNumber(std::string_view tok, double& out) {
    const char* b = tok.data();
    const char* e = b + tok.size();
    if (!skipPlus(b, e)) return NumParse::notNumber;
    // fast_float (locale-independent, the same grammar as std::from_chars' general format) on
    // the common path; it reports no overflow or underflow, so an infinite or zero result is
    // parsed again by std::from_chars, which does ("1e999" is out of range, "inf" is not).
    // An underflow ("1e-400", 0.000...1 past double's subnormals) is the number it rounds to, a
    // signed zero, as numpy and strtod read it (session 9; it was "out of range" while "1e-50"
    // was 0 for float32 data); an overflow ("1e999") stays out of range.
    double fv = 0;
    auto ff = fast_float::from_chars(b, e, fv, fast_float::chars_format::general);
    const bool ffWhole = ff.ec == std::errc() && ff.ptr == e;
    if (ffWhole && fv != 0 && !std::isinf(fv)) {
        out = fv;
        return NumParse::ok;
    }
    auto [p, ec] = std::from_chars(b, e, out, std::chars_format::general);
    if (ec == std::errc::result_out_of_range && p == e && ffWhole && fv == 0) {
        out = fv;
        return NumParse::ok;
    }
    if (ec == std::errc::result_out_of_range) return p == e ? NumParse::outOfRange : NumParse::notNumber;
    if (ec != std::errc() || p != e) return NumParse::notNumber;
    return NumParse::ok;
}

/// A finite double that rounds to infinity as a float (|x| >= FLT_MAX + half an ulp), and the one
/// message for it (CSV in both parses, float64 .npy): "number out of range: TEXT (beyond float32 ...)".
bool beyondFloat32(double v) { return std::isfinite(v) && std::isinf(static_cast<float>(v)); }
std::string beyondFloat32Message(const std::string& text) {
    return "number out of range: " + text + " (beyond float32: |x| > 3.40282347e+38)";
}

/// The float32 parse (ReadSpec::float32 CSV input): fast_float straight into a float, so the
/// value is the correctly rounded float of the decimal text (a double first, then a float, can
/// round twice: "3.01748788356781" is 3.01748776f read directly, 3.017488f through a double).
/// Which tokens are numbers, and which are out of range, is decided as by the double parse
/// above: a zero, infinite or unparsed float result is parsed again as a double, so "1e-50"
/// stays a number (it becomes 0, as float(double) did), so does "1e-400", "1e999" stays "out of
/// range" (beyond double), "inf" and "nan" stay non-finite values. A number that is finite as a
/// double but rounds to infinity as a float ("1e39", "3.5e38": |x| >= FLT_MAX + half an ulp)
/// is outOfFloatRange: refused with its line and column (the double path let it become an
/// infinite float32 in the caller, a "non-finite norm" message for a quaternion, none at all for
/// a rotation vector).
NumParse parseNumber(std::string_view tok, float& out) {
    const char* b = tok.data();
    const char* e = b + tok.size();
    if (!skipPlus(b, e)) return NumParse::notNumber;
    float f = 0;
    const auto ff = fast_float::from_chars(b, e, f, fast_float::chars_format::general);
    const bool parsed = ff.ec == std::errc() && ff.ptr == e;
    if (parsed && f != 0 && !std::isinf(f)) {
        out = f;
        return NumParse::ok;
    }
    double d = 0;
    const NumParse r = parseNumber(tok, d);
    if (r != NumParse::ok) return r;
    if (ff.ptr != e) f = static_cast<float>(d);  // (fast_float and the double parse take the same text)
    if (std::isinf(f) && std::isfinite(d)) return NumParse::outOfFloatRange;
    out = f;
    return NumParse::ok;
}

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
        const std::size_t len = c >= 0xc2 && c <= 0xdf ? 2 : c >= 0xe0 && c <= 0xef ? 3 : c >= 0xf0 && c <= 0xf4 ? 4 : 0;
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

// ---- .npy header ------------------------------------------------------------------------------------

struct NpyHeader {
    std::string descr;
    bool fortran = false;
    std::vector<std::uint64_t> shape;
};

class NpyHeaderParser {
public:
    NpyHeaderParser(std::string_view text, const std::string& source) : s_(text), source_(source) {}

    NpyHeader parse() {
        NpyHeader h;
        bool haveDescr = false, haveFortran = false, haveShape = false;
        expect('{');
        while (true) {
            skipWs();
            if (peek() == '}') {
                ++p_;
                break;
            }
            const std::string key = parseString();
            skipWs();
            expect(':');
            skipWs();
            if (key == "descr") {
                if (peek() != '\'' && peek() != '"')
                    fail("structured or compound dtypes are not supported (need float32 '<f4' or float64 '<f8')");
                h.descr = parseString();
                haveDescr = true;
            } else if (key == "fortran_order") {
                h.fortran = parseBool();
                haveFortran = true;
            } else if (key == "shape") {
                h.shape = parseShape();
                haveShape = true;
            } else {
                fail("unexpected key " + quoteToken(key) + " in the header");
            }
            skipWs();
            if (peek() == ',') {
                ++p_;
            } else if (peek() != '}') {
                fail("malformed header (expected ',' or '}')");
            }
        }
        if (!haveDescr || !haveFortran || !haveShape)
            fail("malformed header (needs 'descr', 'fortran_order' and 'shape')");
        return h;
    }

private:
    [[noreturn]] void fail(const std::string& what) const { inputError(source_ + ": invalid .npy file: " + what); }

    char peek() const { return p_ < s_.size() ? s_[p_] : '\0'; }
    void skipWs() {
        while (p_ < s_.size() && (s_[p_] == ' ' || s_[p_] == '\t' || s_[p_] == '\n' || s_[p_] == '\r')) ++p_;
    }
    void expect(char c) {
        skipWs();
        if (peek() != c) fail(std::string("malformed header (expected '") + c + "')");
        ++p_;
    }
    std::string parseString() {
        const char q = peek();
        if (q != '\'' && q != '"') fail("malformed header (expected a quoted string)");
        ++p_;
        std::string out;
        while (p_ < s_.size() && s_[p_] != q) {
            if (s_[p_] == '\\' && p_ + 1 < s_.size()) ++p_;
            out += s_[p_++];
        }
        if (p_ >= s_.size()) fail("malformed header (unterminated string)");
        ++p_;
        return out;
    }
    bool parseBool() {
        if (s_.substr(p_, 4) == "True") {
            p_ += 4;
            return true;
        }
        if (s_.substr(p_, 5) == "False") {
            p_ += 5;
            return false;
        }
        fail("malformed header ('fortran_order' must be True or False)");
    }
    std::vector<std::uint64_t> parseShape() {
        std::vector<std::uint64_t> shape;
        expect('(');
        while (true) {
            skipWs();
            if (peek() == ')') {
                ++p_;
                break;
            }
            std::uint64_t v = 0;
            const char* b = s_.data() + p_;
            const char* e = s_.data() + s_.size();
            auto [ptr, ec] = std::from_chars(b, e, v);
            if (ec != std::errc()) fail("malformed header (bad 'shape')");
            p_ += static_cast<std::size_t>(ptr - b);
            if (peek() == 'L') ++p_;  // Python 2 long literal
            shape.push_back(v);
            skipWs();
            if (peek() == ',') {
                ++p_;
            } else if (peek() != ')') {
                fail("malformed header (bad 'shape')");
            }
        }
        return shape;
    }

    std::string_view s_;
    const std::string& source_;
    std::size_t p_ = 0;
};

std::string shapeText(const std::vector<std::uint64_t>& shape) {
    std::string s = "(";
    for (std::size_t i = 0; i < shape.size(); ++i) {
        if (i) s += ", ";
        s += std::to_string(shape[i]);
    }
    if (shape.size() == 1) s += ",";
    return s + ")";
}

std::uint64_t loadLE(const char* p, std::size_t n) {
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(static_cast<unsigned char>(p[i])) << (8 * i);
    return v;
}

void storeLE(char* p, std::uint64_t v, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) p[i] = static_cast<char>((v >> (8 * i)) & 0xffu);
}

}  // namespace

// ---- Table ------------------------------------------------------------------------------------------

double Table::at(std::size_t r, std::size_t c) const {
    if (r >= rows || c >= cols)
        throw InvalidArgument("Table::at(" + std::to_string(r) + ", " + std::to_string(c) + ") out of range for a " +
                              std::to_string(rows) + " x " + std::to_string(cols) + " table");
    return values.empty() && !f32.empty() ? double(f32[r * cols + c]) : values[r * cols + c];
}

std::string Table::where(std::size_t row) const {
    const std::size_t line = row < lines.size() ? lines[row] : firstRow + row + 1;
    if (format == TableFormat::npy) return source + ":row " + std::to_string(firstRow + row + 1);
    return source + ":" + std::to_string(line);
}

std::string Table::where(std::size_t row, std::size_t col) const {
    if (format == TableFormat::npy) return where(row) + ", column " + std::to_string(col + 1);
    return where(row) + ":" + std::to_string(col + 1);
}

// ---- reading ----------------------------------------------------------------------------------------

namespace {

/// What the CSV reader knows between lines (and between chunks of a TableReader).
struct CsvState {
    std::size_t lineNo = 0, firstDataLine = 0, cols = 0;
    bool seenContent = false;  // a header or data line was seen
    std::vector<std::string_view> fields;
    std::vector<double> row;
    std::vector<float> rowF;  // the row of a float32 parse
};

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

/// One line of CSV text (without its '\n'): a data row is appended to `vals` (t.values, or the
/// float32 values of a ReadSpec::float32 reader) and to t (lines, rows).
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


std::atomic<std::size_t> gThreadsForTesting{0};

/// Threads for parsing and formatting CSV text: hardware_concurrency() (read once: glibc reads
/// /sys on every call), at most 16; QUATVK_CSV_THREADS (a test hook, 1..16, read once) or
/// setCsvThreadsForTesting() override it.
std::size_t csvThreads() {
    static const std::size_t cores = [] {
        if (const char* e = std::getenv("QUATVK_CSV_THREADS")) {
            char* end = nullptr;
            const unsigned long v = std::strtoul(e, &end, 10);
            if (end != e && *end == '\0' && v > 0) return static_cast<std::size_t>(std::min<unsigned long>(v, 16));
        }
        return std::min<std::size_t>(16, std::max(1u, std::thread::hardware_concurrency()));
    }();
    const std::size_t forced = gThreadsForTesting.load(std::memory_order_relaxed);
    return forced ? forced : cores;
}

/// Calls fn(k) for k in [0, parts): parts - 1 new threads and the calling thread (part 0).
/// Returns what each part threw (null where it did not).
template <class F> std::vector<std::exception_ptr> runParts(std::size_t parts, F&& fn) {
    std::vector<std::exception_ptr> errors(parts);
    auto call = [&](std::size_t k) {
        try {
            fn(k);
        } catch (...) {
            errors[k] = std::current_exception();
        }
    };
    std::vector<std::thread> threads;
    threads.reserve(parts);
    try {
        for (std::size_t k = 1; k < parts; ++k) threads.emplace_back(call, k);
    } catch (...) {  // no thread to be had: the parts not started run here
        for (std::size_t k = threads.size() + 1; k < parts; ++k) call(k);
    }
    call(0);
    for (auto& th : threads) th.join();
    return errors;
}

/// Bytes of CSV text per parse piece: an input under two pieces (1 MiB) is parsed on one thread.
constexpr std::size_t kParseBytesPerPiece = std::size_t(1) << 19;
/// Lines a TableReader chunk needs before it tries the threaded parse.
constexpr std::size_t kParseMinLines = 16384;

/// Parses complete lines of CSV text (each ending in '\n'), all after the first data line, into
/// t and vals: split over the cores in pieces at line boundaries (about kParseBytesPerPiece or
/// more each), each parsed into its own table with a copy of the state (line numbers counted
/// from the piece's start), then joined in order with the line numbers shifted by the lines of
/// the pieces before. Any error sends the whole text through the one-thread parser again, so
/// the message is that of the first bad line in the file, with its exact line number (a piece
/// cannot name its lines before the pieces ahead of it are counted, and an error is rare).
template <class T>
void parseCsvLinesParallel(std::string_view text, CsvState& st, Table& t, std::vector<T>& vals, const std::string& source,
                           const ReadSpec& spec) {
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

}  // namespace

void setCsvThreadsForTesting(std::size_t threads) { gThreadsForTesting.store(threads, std::memory_order_relaxed); }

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

NpyLayout parseNpyLayout(std::string_view bytes, const std::string& source, const ReadSpec& spec) {
    auto fail = [&](const std::string& what) { inputError(source + ": " + what); };

    const std::size_t magicLen = std::min(kNpyMagic.size(), bytes.size());
    if (bytes.substr(0, magicLen) != kNpyMagic.substr(0, magicLen)) fail("not a NumPy .npy file (bad magic bytes)");
    if (bytes.size() < 10) fail("truncated .npy file (" + std::to_string(bytes.size()) + " bytes)");
    const auto major = static_cast<unsigned char>(bytes[6]);
    const auto minor = static_cast<unsigned char>(bytes[7]);
    std::size_t headerStart = 0, headerLen = 0;
    if (major == 1) {
        headerStart = 10;
        headerLen = static_cast<std::size_t>(loadLE(bytes.data() + 8, 2));
    } else if (major == 2 || major == 3) {
        if (bytes.size() < 12) fail("truncated .npy file (" + std::to_string(bytes.size()) + " bytes)");
        headerStart = 12;
        headerLen = static_cast<std::size_t>(loadLE(bytes.data() + 8, 4));
        if (headerLen > kNpyMaxHeader)
            fail("the .npy header claims " + std::to_string(headerLen) + " bytes (at most " + std::to_string(kNpyMaxHeader) +
                 " are accepted)");
    } else {
        fail("unsupported .npy format version " + std::to_string(major) + "." + std::to_string(minor) +
             " (supported: 1.0, 2.0, 3.0)");
    }
    if (bytes.size() - headerStart < headerLen)
        fail("truncated .npy file (the header is " + std::to_string(headerLen) + " bytes, the file has " +
             std::to_string(bytes.size() - headerStart) + " after the preamble)");

    const NpyHeader h = NpyHeaderParser(bytes.substr(headerStart, headerLen), source).parse();

    NpyLayout l;
    if (h.descr == "<f8") {
        l.itemSize = 8;
    } else if (h.descr == "<f4") {
        l.itemSize = 4;
    } else {
        fail("unsupported dtype " + quoteToken(h.descr) +
             " (need little-endian float32 '<f4' or float64 '<f8'; convert with a.astype(numpy.float64))");
    }
    if (h.shape.size() > 2 || h.shape.empty())
        fail("expected a 1-D or 2-D array, got shape " + shapeText(h.shape));
    if (h.fortran)
        fail("fortran_order True is not supported (save a C-ordered array, e.g. numpy.ascontiguousarray(a))");

    l.rows = h.shape[0];
    l.cols = h.shape.size() == 2 ? h.shape[1] : 1;
    l.oneDim = h.shape.size() == 1;
    l.shape = shapeText(h.shape);
    // Rows without columns hold no data but would still cost a line entry each (a 20-byte header
    // claiming (10^9, 0) asked for 8 GB: found by fuzz_npy).
    if (l.cols == 0 && l.rows != 0) fail("a 2-D array needs at least one column, got shape " + l.shape);
    constexpr std::uint64_t maxU = std::numeric_limits<std::uint64_t>::max();
    if ((l.cols != 0 && l.rows > maxU / l.cols) || (l.rows * l.cols > maxU / l.itemSize) ||
        l.rows * l.cols * l.itemSize > std::numeric_limits<std::size_t>::max() / 2)
        fail("array too large: shape " + l.shape);
    l.count = l.rows * l.cols;
    l.dataBytes = l.count * l.itemSize;
    l.dataStart = headerStart + headerLen;

    const bool emptyVector = l.oneDim && l.rows == 0;
    if (!emptyVector && !colsAllowed(spec, static_cast<std::size_t>(l.cols)))
        fail("expected " + columnChoice(spec.cols) + forWhat(spec) + ", got " + std::to_string(l.cols) + " (shape " +
             l.shape + ")");
    return l;
}

namespace {

void checkNpyDataSize(const NpyLayout& l, std::uint64_t have, const std::string& source) {
    if (have < l.dataBytes)
        inputError(source + ": truncated .npy file (shape " + l.shape + " " + (l.itemSize == 8 ? "float64" : "float32") +
                   " needs " + std::to_string(l.dataBytes) + " data bytes, the file has " + std::to_string(have) + ")");
    if (have > l.dataBytes)
        inputError(source + ": " + std::to_string(have - l.dataBytes) +
                   " unexpected bytes after the array data (only one array per file is supported)");
}

std::uint64_t npyTableBytes(const NpyLayout& l) { return l.count * sizeof(double) + l.rows * sizeof(std::size_t); }

}  // namespace

namespace {

/// count values of itemSize bytes (little-endian float32/float64) into t.values and t.lines
/// (t.rows, t.cols, t.firstRow set); non-finite values are refused unless allowed.
void npyValues(const char* data, std::size_t count, std::size_t itemSize, Table& t, const ReadSpec& spec) {
    t.values.resize(count);
    for (std::size_t i = 0; i < count; ++i) {
        const std::uint64_t bits = loadLE(data + i * itemSize, itemSize);
        const double v = itemSize == 8 ? std::bit_cast<double>(bits)
                                       : static_cast<double>(std::bit_cast<float>(static_cast<std::uint32_t>(bits)));
        if (!spec.allowNaN && !std::isfinite(v))
            inputError(t.where(i / t.cols, i % t.cols) + ": non-finite value " + formatDouble(v) +
                       " (NaN and infinity are not allowed here)");
        if (i % t.cols >= spec.firstFloat32Col() && beyondFloat32(v))
            inputError(t.where(i / t.cols, i % t.cols) + ": " + beyondFloat32Message(formatDouble(v)));
        t.values[i] = v;
    }
    t.lines.resize(t.rows);
    for (std::size_t r = 0; r < t.rows; ++r) t.lines[r] = t.firstRow + r + 1;
}

/// count little-endian float32 values at data as t.f32: in place where data is aligned for float
/// (on a little-endian host), else copied into `copy`. Non-finite values are refused unless
/// allowed: a vectorised scan of the exponent bits, then the first bad value named as npyValues
/// does.
void npyFloats(const char* data, std::size_t count, Table& t, const ReadSpec& spec, std::vector<float>& copy) {
    static_assert(std::endian::native == std::endian::little || std::endian::native == std::endian::big);
    if (std::endian::native == std::endian::little && reinterpret_cast<std::uintptr_t>(data) % alignof(float) == 0) {
        t.f32 = std::span<const float>(reinterpret_cast<const float*>(data), count);
    } else {
        copy.resize(count);
        for (std::size_t i = 0; i < count; ++i)
            copy[i] = std::bit_cast<float>(static_cast<std::uint32_t>(loadLE(data + i * 4, 4)));
        t.f32 = copy;
    }
    if (!spec.allowNaN) {
        constexpr std::size_t kBlock = 4096;
        for (std::size_t first = 0; first < count; first += kBlock) {
            const std::size_t n = std::min(kBlock, count - first);
            std::uint32_t bad = 0;
            for (std::size_t i = 0; i < n; ++i)
                bad |= std::uint32_t((std::bit_cast<std::uint32_t>(t.f32[first + i]) & 0x7f800000u) == 0x7f800000u);
            if (!bad) continue;
            for (std::size_t i = first; i < first + n; ++i)
                if (!std::isfinite(t.f32[i]))
                    inputError(t.where(i / t.cols, i % t.cols) + ": non-finite value " + formatDouble(double(t.f32[i])) +
                               " (NaN and infinity are not allowed here)");
        }
    }
    t.lines.resize(t.rows);
    for (std::size_t r = 0; r < t.rows; ++r) t.lines[r] = t.firstRow + r + 1;
}

}  // namespace

Table parseNpy(std::string_view bytes, const std::string& source, const ReadSpec& spec) {
    Table t;
    t.source = source;
    t.format = TableFormat::npy;
    const NpyLayout l = parseNpyLayout(bytes, source, spec);
    checkNpyDataSize(l, bytes.size() - l.dataStart, source);

    const bool emptyVector = l.oneDim && l.rows == 0;
    const std::size_t count = static_cast<std::size_t>(l.count), itemSize = l.itemSize;
    t.rows = static_cast<std::size_t>(l.rows);
    t.cols = emptyVector ? (spec.cols.size() == 1 ? spec.cols[0] : 0) : static_cast<std::size_t>(l.cols);
    npyValues(bytes.data() + l.dataStart, count, itemSize, t, spec);
    checkEmpty(t, spec);
    return t;
}

namespace {

/// Reads from fd until `want` bytes are in `out` (or end of file).
void readUpTo(int fd, std::string& out, std::size_t want, const std::string& name) {
    char buf[1 << 16];
    while (out.size() < want) {
        const std::size_t n = std::min(sizeof buf, want - out.size());
        const ssize_t got = ::read(fd, buf, n);
        if (got < 0) {
            if (errno == EINTR) continue;
            const int err = errno;
            throw InputError("cannot read " + name + ": " + std::strerror(err));
        }
        if (got == 0) return;
        out.append(buf, static_cast<std::size_t>(got));
    }
}

std::string mib(std::uint64_t bytes) {
    char b[48];
    std::snprintf(b, sizeof b, "%.1f MiB", static_cast<double>(bytes) / (1024.0 * 1024.0));
    return b;
}

}  // namespace

namespace {

/// Reads a table from an open descriptor; `path` names it in messages ("<stdin>" for fd 0).
Table readFd(int fd, const std::string& path, bool npyName, const ReadSpec& spec) {
    struct stat st {};
    if (::fstat(fd, &st) != 0) {
        const int err = errno;
        throw InputError("cannot read " + path + ": " + std::strerror(err));
    }
    if (S_ISDIR(st.st_mode)) throw InputError("cannot read " + path + ": " + std::strerror(EISDIR));
    const bool regular = S_ISREG(st.st_mode);
    // A regular file read from its start (stdin may have been read from before: use the offset).
    std::uint64_t fileSize = 0;
    if (regular) {
        const off_t pos = ::lseek(fd, 0, SEEK_CUR);
        fileSize = static_cast<std::uint64_t>(st.st_size) - std::min<std::uint64_t>(static_cast<std::uint64_t>(st.st_size),
                                                                                     pos > 0 ? static_cast<std::uint64_t>(pos) : 0);
    }

    // The preamble first: a .npy header says how much memory the table needs before any of
    // the data is read, and a regular file's real size is checked against it.
    std::string data;
    readUpTo(fd, data, 12, path);
    const bool magic = std::string_view(data).substr(0, 6) == kNpyMagic;
    const bool npy = npyName || magic;
    if (magic && data.size() >= 10) {
        const auto major = static_cast<unsigned char>(data[6]);
        const std::size_t headerEnd =
            major == 1        ? 10 + static_cast<std::size_t>(loadLE(data.data() + 8, 2))
            : data.size() >= 12 ? 12 + std::min<std::size_t>(static_cast<std::size_t>(loadLE(data.data() + 8, 4)), kNpyMaxHeader + 1)
                                : 12;
        readUpTo(fd, data, headerEnd, path);
        const NpyLayout l = parseNpyLayout(data, path, spec);
        if (regular) checkNpyDataSize(l, fileSize - std::min<std::uint64_t>(fileSize, l.dataStart), path);
        requireMemory(l.dataStart + l.dataBytes + npyTableBytes(l),
                      "reading " + path + " (shape " + l.shape + ", " + (l.itemSize == 8 ? "float64" : "float32") + ")");
        // One byte more than the data: trailing bytes in a pipe are found too.
        const std::uint64_t want = l.dataStart + l.dataBytes + 1;
        data.reserve(static_cast<std::size_t>(want));
        readUpTo(fd, data, static_cast<std::size_t>(want), path);
        if (!regular && data.size() == want)
            inputError(path + ": unexpected bytes after the array data (only one array per file is supported)");
        return parseNpy(data, path, spec);
    }
    // CSV: the text and the numbers it becomes (8 bytes for each value of at least 2 characters,
    // one line number per row) need about twice the file's size.
    if (regular) {
        requireMemory(2 * fileSize, "reading " + path + " (" + mib(fileSize) + " of CSV text)");
        data.reserve(static_cast<std::size_t>(fileSize) + 1);
    }
    readUpTo(fd, data, std::numeric_limits<std::size_t>::max(), path);
    if (npy) return parseNpy(data, path, spec);  // a short or damaged .npy: parseNpy names what is wrong
    return parseCsv(data, path, spec);
}

}  // namespace

Table readTable(const std::string& path, const ReadSpec& spec) {
    if (isStdio(path)) {
        if (stdioWasClosed(0)) throw InputError("cannot read <stdin>: stdin is closed");
        return readFd(STDIN_FILENO, "<stdin>", false, spec);  // .npy piped in is recognised by its magic
    }
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        const int err = errno;
        throw InputError("cannot open " + path + ": " + std::strerror(err));
    }
    struct Closer {
        int fd;
        ~Closer() { ::close(fd); }
    } closer{fd};
    return readFd(fd, path, hasNpyExtension(path), spec);
}

namespace {

/// The longest CSV line a streamed read accepts (a row of numbers is far shorter; without a
/// bound, a file without newlines would be read into memory whole).
constexpr std::size_t kMaxLineBytes = std::size_t(64) << 20;

}  // namespace

// ---- reading chunk after chunk ----------------------------------------------------------------------

struct TableReader::State {
    std::string source;
    ReadSpec spec;
    int fd = -1;
    bool ownsFd = false, regular = false, npy = false, eof = false;
    std::uint64_t fileSize = 0;
    NpyLayout layout;
    std::uint64_t npyRowsLeft = 0, npyDataRead = 0;
    std::string buf;      // bytes read and not yet parsed start at pos
    std::size_t pos = 0;
    CsvState csv;
    std::size_t rowsSoFar = 0;
    std::vector<float> f32copy;  // Table::f32 of a chunk that was not aligned in buf
    std::vector<float> csvF32;   // Table::f32 of a CSV chunk (ReadSpec::float32)
    bool clearBeforeRead = false;  // buf holds the last chunk's data (Table::f32 of the caller)
    // Memory the whole input needs (checked at the first next() that reads it all at once).
    std::uint64_t wholeBytes = 0;
    std::string wholeWhat;
    bool memoryChecked = false;
    // A float32 .npy file read through a mapping (mapped_file.hpp): chunks are views of it.
    std::unique_ptr<MappedFile> map;
    std::vector<char> mapCopy;  // a chunk of a mapping without a lease
    // Test hook QUATVK_TEST_STOP_NPY=before:K or after:K (optionally :PATH, for that input only):
    // the reader of a mapped input stops itself (SIGSTOP) once, before chunk K (0-based) is
    // touched, or after its values were checked (tests/cli_mmap_test.cpp truncates the file then).
    long stopChunk = -1;
    bool stopAfter = false;
    std::size_t chunksOut = 0;
    void stopHook(bool after) {
        if (stopChunk >= 0 && after == stopAfter && chunksOut == static_cast<std::size_t>(stopChunk)) {
            stopChunk = -1;
            ::raise(SIGSTOP);
        }
    }
    ~State() {
        map.reset();  // unmapped (and the lease released) before the descriptor is closed
        if (ownsFd && fd >= 0) ::close(fd);
    }
};

TableReader::TableReader(const std::string& path, const ReadSpec& spec) : s_(std::make_unique<State>()) {
    State& s = *s_;
    s.spec = spec;
    bool npyName = false;
    if (isStdio(path)) {
        if (stdioWasClosed(0)) throw InputError("cannot read <stdin>: stdin is closed");
        s.source = "<stdin>";
        s.fd = STDIN_FILENO;
    } else {
        s.source = path;
        s.fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
        if (s.fd < 0) {
            const int err = errno;
            throw InputError("cannot open " + path + ": " + std::strerror(err));
        }
        s.ownsFd = true;
        npyName = hasNpyExtension(path);
    }
    struct stat st {};
    if (::fstat(s.fd, &st) != 0) {
        const int err = errno;
        throw InputError("cannot read " + s.source + ": " + std::strerror(err));
    }
    if (S_ISDIR(st.st_mode)) throw InputError("cannot read " + s.source + ": " + std::strerror(EISDIR));
    s.regular = S_ISREG(st.st_mode);
    if (s.regular) {
        const off_t p = ::lseek(s.fd, 0, SEEK_CUR);
        s.fileSize = static_cast<std::uint64_t>(st.st_size) -
                     std::min<std::uint64_t>(static_cast<std::uint64_t>(st.st_size), p > 0 ? static_cast<std::uint64_t>(p) : 0);
    }
    readUpTo(s.fd, s.buf, 12, s.source);
    const bool magic = std::string_view(s.buf).substr(0, 6) == kNpyMagic;
    s.npy = npyName || magic;
    if (magic && s.buf.size() >= 10) {
        const auto major = static_cast<unsigned char>(s.buf[6]);
        const std::size_t headerEnd =
            major == 1         ? 10 + static_cast<std::size_t>(loadLE(s.buf.data() + 8, 2))
            : s.buf.size() >= 12 ? 12 + std::min<std::size_t>(static_cast<std::size_t>(loadLE(s.buf.data() + 8, 4)), kNpyMaxHeader + 1)
                                 : 12;
        readUpTo(s.fd, s.buf, headerEnd, s.source);
        s.layout = parseNpyLayout(s.buf, s.source, spec);
        const NpyLayout& l = s.layout;
        if (s.regular) checkNpyDataSize(l, s.fileSize - std::min<std::uint64_t>(s.fileSize, l.dataStart), s.source);
        // The memory check waits for the first next(): a whole-input read needs it all, a streamed
        // one a chunk's worth.
        s.wholeBytes = l.dataStart + l.dataBytes + npyTableBytes(l);
        s.wholeWhat = "reading " + s.source + " (shape " + l.shape + ", " + (l.itemSize == 8 ? "float64" : "float32") + ")";
        s.npyRowsLeft = l.rows;
        s.pos = l.dataStart;  // the data read with the header (if any) starts here
        // A named regular float32 file: mapped, its chunks handed out in place (no read(), no
        // copy; the device imports the pages). The size was checked against the header above.
        if (s.ownsFd && s.regular && l.itemSize == 4 && l.dataBytes > 0 && npyMmapEnabled() &&
            s.fileSize == l.dataStart + l.dataBytes && s.fileSize == static_cast<std::uint64_t>(st.st_size)) {
            s.map = std::make_unique<MappedFile>(s.fd, static_cast<std::size_t>(s.fileSize), s.source);
            if (!s.map->data()) s.map.reset();  // mmap refused: read() as before
        }
        if (s.map)
            if (const char* e = std::getenv("QUATVK_TEST_STOP_NPY")) {  // WHEN:K or WHEN:K:PATH (that input only)
                const std::string v = e;
                const std::size_t c1 = v.find(':'), c2 = c1 == std::string::npos ? c1 : v.find(':', c1 + 1);
                const std::string when = v.substr(0, c1);
                const bool thisInput = c2 == std::string::npos || v.substr(c2 + 1) == s.source;
                if (c1 != std::string::npos && thisInput && (when == "before" || when == "after")) {
                    s.stopAfter = when == "after";
                    s.stopChunk = std::strtol(v.c_str() + c1 + 1, nullptr, 10);
                }
            }
        return;
    }
    if (s.npy) {  // a short or damaged .npy: parseNpy names what is wrong
        readUpTo(s.fd, s.buf, std::numeric_limits<std::size_t>::max(), s.source);
        (void)parseNpy(s.buf, s.source, spec);
        inputError(s.source + ": not a NumPy .npy file (bad magic bytes)");  // not reached: parseNpy throws
    }
    if (s.regular) {
        s.wholeBytes = 2 * s.fileSize;
        s.wholeWhat = "reading " + s.source + " (" + mib(s.fileSize) + " of CSV text)";
    }
    if (std::string_view(s.buf).substr(0, 3) == "\xEF\xBB\xBF") s.pos = 3;  // UTF-8 byte order mark
}

TableReader::~TableReader() = default;

const std::string& TableReader::source() const { return s_->source; }

std::optional<std::size_t> TableReader::totalRows() const {
    if (s_->npy) return static_cast<std::size_t>(s_->layout.rows);
    return std::nullopt;
}

std::span<const char> TableReader::mapping() const {
    if (!s_->map) return {};
    return {s_->map->data(), s_->map->size()};
}

namespace {

/// The CSV rows of one TableReader::next(): at most maxRows rows into t (lines, rows, cols) and
/// vals, reading more of the input as needed.
template <class T> void readCsvRows(TableReader::State& s, Table& t, std::vector<T>& vals, std::size_t maxRows) {
    constexpr std::size_t kBlock = 1 << 24;
    while (t.rows < maxRows) {
        // After the first data line, many complete lines at once are parsed on all cores (no
        // more lines than rows still wanted: a chunk never holds more than maxRows rows).
        const std::size_t need = maxRows - t.rows;
        if (s.csv.firstDataLine != 0 && need >= kParseMinLines) {
            std::size_t end = s.pos, lines = 0;
            const char* const data = s.buf.data();
            while (lines < need) {
                const void* nlp = std::memchr(data + end, '\n', s.buf.size() - end);
                if (!nlp) break;
                end = static_cast<std::size_t>(static_cast<const char*>(nlp) - data) + 1;
                ++lines;
            }
            if (lines > 0) {  // (under two pieces' worth: parsed on one thread)
                parseCsvLinesParallel(std::string_view(data + s.pos, end - s.pos), s.csv, t, vals, s.source, s.spec);
                s.pos = end;
                continue;
            }
        }
        const std::size_t nl = s.buf.find('\n', s.pos);
        if (nl != std::string::npos) {
            const std::string_view line(s.buf.data() + s.pos, nl - s.pos);
            s.pos = nl + 1;
            csvLine(line, s.csv, t, vals, s.source, s.spec);
            continue;
        }
        if (s.eof) {
            if (s.pos < s.buf.size()) {
                const std::string_view line(s.buf.data() + s.pos, s.buf.size() - s.pos);
                s.pos = s.buf.size();
                csvLine(line, s.csv, t, vals, s.source, s.spec);
                continue;
            }
            break;
        }
        s.buf.erase(0, s.pos);
        s.pos = 0;
        if (s.buf.size() > kMaxLineBytes)
            inputError(s.source + ":" + std::to_string(s.csv.lineNo + 1) + ": line longer than " +
                       std::to_string(kMaxLineBytes >> 20) + " MiB (is this a CSV text file?)");
        const std::size_t before = s.buf.size();
        readUpTo(s.fd, s.buf, before + kBlock, s.source);
        if (s.buf.size() == before) s.eof = true;
    }
}

}  // namespace

bool TableReader::next(Table& t, std::size_t maxRows) {
    State& s = *s_;
    maxRows = std::max<std::size_t>(maxRows, 1);
    t.source = s.source;
    t.format = s.npy ? TableFormat::npy : TableFormat::csv;
    t.rows = 0;
    t.values.clear();
    t.f32 = {};
    t.lines.clear();
    t.firstRow = s.rowsSoFar;
    if (s.clearBeforeRead) {
        s.buf.clear();
        s.clearBeforeRead = false;
    }
    if (!s.memoryChecked) {
        // Read whole (all rows at once): all of the input must fit, checked before anything is
        // read. Streamed (fewer rows a chunk): memory is taken a chunk at a time, so only what a
        // chunk needs counts (the CSV reader also refuses lines longer than kMaxLineBytes).
        s.memoryChecked = true;
        const bool whole = s.npy ? maxRows >= s.npyRowsLeft : maxRows == std::numeric_limits<std::size_t>::max();
        if (whole) requireMemory(s.wholeBytes, s.wholeWhat);
    }
    if (s.npy) {
        const NpyLayout& l = s.layout;
        const bool emptyVector = l.oneDim && l.rows == 0;
        t.cols = emptyVector ? (s.spec.cols.size() == 1 ? s.spec.cols[0] : 0) : static_cast<std::size_t>(l.cols);
        const std::size_t rows = static_cast<std::size_t>(std::min<std::uint64_t>(maxRows, s.npyRowsLeft));
        if (s.map) {
            // The caller is done with the last chunk: its pages leave this process (streamed
            // reads keep about one chunk resident), this chunk's are read ahead and mapped.
            const std::size_t at = static_cast<std::size_t>(l.dataStart + s.npyDataRead);
            s.map->releaseBefore(at);
            if (rows == 0) {
                s.map->releaseBefore(s.map->size());
                if (s.rowsSoFar == 0) checkEmpty(t, s.spec);
                return false;
            }
            const std::size_t bytes = rows * t.cols * l.itemSize;
            s.stopHook(false);
            // Under the lease a truncation waits for us: the chunks handed out so far were the
            // file's, the next ones would not be.
            if (s.map->changed())
                inputError(s.source + ": the file was truncated or opened for writing by another process while being read");
            s.map->prefetch(at, at + bytes);
            t.rows = rows;
            const char* data = s.map->data() + at;
            if (s.spec.float32 && !s.map->leased()) {
                // No lease: only this thread touches the mapping (a fault here is caught and
                // named, mapped_file.hpp); the chunk goes on as a copy.
                s.mapCopy.resize(bytes);
                std::memcpy(s.mapCopy.data(), data, bytes);
                data = s.mapCopy.data();
            }
            if (s.spec.float32)
                npyFloats(data, rows * t.cols, t, s.spec, s.f32copy);  // Table::f32 in the mapping (or the copy)
            else
                npyValues(data, rows * t.cols, l.itemSize, t, s.spec);
            s.stopHook(true);
            ++s.chunksOut;
            s.npyRowsLeft -= rows;
            s.npyDataRead += bytes;
            s.rowsSoFar += rows;
            return true;
        }
        if (rows > 0) {
            const std::size_t bytes = rows * t.cols * l.itemSize;
            readUpTo(s.fd, s.buf, s.pos + bytes, s.source);
            if (s.buf.size() < s.pos + bytes) checkNpyDataSize(l, s.npyDataRead + (s.buf.size() - s.pos), s.source);
            t.rows = rows;
            if (s.spec.float32 && l.itemSize == 4) {
                // Table::f32 points into buf until the next call, which clears buf first.
                npyFloats(s.buf.data() + s.pos, rows * t.cols, t, s.spec, s.f32copy);
                s.clearBeforeRead = true;
            } else {
                npyValues(s.buf.data() + s.pos, rows * t.cols, l.itemSize, t, s.spec);
                s.buf.clear();
            }
            s.pos = 0;
            s.npyRowsLeft -= rows;
            s.npyDataRead += bytes;
            s.rowsSoFar += rows;
            if (s.npyRowsLeft == 0 && !s.regular) {  // one byte more: trailing bytes in a pipe are found too
                std::string more;  // (not into buf: it may hold this chunk's Table::f32)
                readUpTo(s.fd, more, 1, s.source);
                if (!more.empty())
                    inputError(s.source + ": unexpected bytes after the array data (only one array per file is supported)");
            }
            return true;
        }
        if (s.rowsSoFar == 0 && !s.regular) {
            readUpTo(s.fd, s.buf, s.pos + 1, s.source);
            if (s.buf.size() > s.pos)
                inputError(s.source + ": unexpected bytes after the array data (only one array per file is supported)");
        }
        if (s.rowsSoFar == 0) checkEmpty(t, s.spec);
        return false;
    }
    // CSV: float32 values parsed as floats (ReadSpec::float32; Table::f32 points into csvF32
    // until the next call), or doubles into values.
    if (s.spec.float32) {
        s.csvF32.clear();
        readCsvRows(s, t, s.csvF32, maxRows);
        t.f32 = s.csvF32;
    } else {
        readCsvRows(s, t, t.values, maxRows);
    }
    s.rowsSoFar += t.rows;
    if (t.rows > 0) return true;
    t.cols = s.csv.cols;
    if (s.rowsSoFar == 0 && s.spec.cols.size() == 1) t.cols = s.spec.cols[0];
    if (s.rowsSoFar == 0) checkEmpty(t, s.spec);
    return false;
}

// ---- writing ----------------------------------------------------------------------------------------

namespace {

constexpr std::size_t kChunk = 1 << 20;

/// Appends whole rows of values to `buf` as CSV text: 9 significant digits (std::to_chars in
/// the general format, the same text as printf's %.9g), ',' between values, '\n' after a row.
template <class T>
void formatCsvRows(std::string& buf, std::size_t cols, std::span<const T> values) {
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

/// CSV text of whole rows, formatted on the CSV threads in pieces of at least 16,384 rows (one
/// string per piece, in order); under two pieces' worth, appended to `small` on this thread.
/// Returns the pieces (empty when the rows went to `small`).
template <class T> std::vector<std::string> formatCsvPieces(std::size_t cols, std::span<const T> values, std::string& small) {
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

/// Writes rows of values as CSV text. Formatting (std::to_chars, most of the time of a CSV
/// output) is split over the cores in pieces of whole rows, each into its own buffer
/// (formatCsvPieces); the pieces are written in order, so the bytes are those of one thread.
/// `buf` holds text still to be written before these rows, and what is left of it afterwards
/// (at most 1 MiB).
template <class T>
void appendCsv(OutputFile& out, std::string& buf, std::size_t cols, std::span<const T> values) {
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

template <class T>
void writeCsv(OutputFile& out, std::size_t rows, std::size_t cols, std::span<const T> values) {
    std::string buf;
    buf.reserve(kChunk + 1024);
    appendCsv(out, buf, cols, values.first(rows * cols));
    out.write(buf);
}

/// The .npy v1.0 preamble and header of a rows x cols array of float32 (4) or float64 (8).
std::string npyHeaderBytes(std::size_t itemSize, std::size_t rows, std::size_t cols) {
    std::string dict = std::string("{'descr': '") + (itemSize == 8 ? "<f8" : "<f4") +
                       "', 'fortran_order': False, 'shape': (" + std::to_string(rows) + ", " + std::to_string(cols) +
                       "), }";
    const std::size_t unpadded = 10 + dict.size() + 1;
    dict.append((64 - unpadded % 64) % 64, ' ');
    dict += '\n';
    std::string buf(kNpyMagic);
    buf += '\x01';
    buf += '\x00';
    char len[2];
    storeLE(len, dict.size(), 2);
    buf.append(len, 2);
    buf += dict;
    return buf;
}

/// The array data of a .npy file: on a little-endian host the values' own bytes, written as
/// they are (no copy); elsewhere converted in 1 MiB pieces.
template <class T>
void appendNpyData(OutputFile& out, std::span<const T> values) {
    static_assert(sizeof(T) == 4 || sizeof(T) == 8);
    if constexpr (std::endian::native == std::endian::little) {
        out.write(std::string_view(reinterpret_cast<const char*>(values.data()), values.size_bytes()));
    } else {
        using Bits = std::conditional_t<sizeof(T) == 8, std::uint64_t, std::uint32_t>;
        std::string buf;
        for (const T v : values) {
            char b[sizeof(T)];
            storeLE(b, std::bit_cast<Bits>(v), sizeof(T));
            buf.append(b, sizeof(T));
            if (buf.size() >= kChunk) {
                out.write(buf);
                buf.clear();
            }
        }
        out.write(buf);
    }
}

template <class T>
void writeNpy(OutputFile& out, std::size_t rows, std::size_t cols, std::span<const T> values) {
    out.write(npyHeaderBytes(sizeof(T), rows, cols));
    appendNpyData(out, values);
}

template <class T>
void writeTableImpl(const std::string& path, std::size_t rows, std::size_t cols, std::span<const T> values) {
    if ((cols != 0 && rows > std::numeric_limits<std::size_t>::max() / cols) || values.size() != rows * cols)
        throw InvalidArgument("writeTable(" + path + "): " + std::to_string(values.size()) + " values for a " +
                              std::to_string(rows) + " x " + std::to_string(cols) + " table");
    const bool npy = !isStdio(path) && hasNpyExtension(path);
    OutputFile out(path);
    if (npy) {
        writeNpy(out, rows, cols, values);
    } else {
        writeCsv(out, rows, cols, values);
    }
    out.commit();
}

}  // namespace

void writeTable(const std::string& path, std::size_t rows, std::size_t cols, std::span<const double> values) {
    writeTableImpl(path, rows, cols, values);
}

void writeTable(const std::string& path, std::size_t rows, std::size_t cols, std::span<const float> values) {
    writeTableImpl(path, rows, cols, values);
}

namespace {

/// Writes batches of text to an OutputFile on its own thread, in order, so that the kernel's
/// copy of one chunk's text into the page cache overlaps the parsing, conversion and formatting
/// of the next. At most one batch waits while another is written (bounded memory). A write
/// error is kept and thrown by the next push() or drain() (the same SystemError as a direct
/// write). The OutputFile is only touched by this thread between start and stop().
class AsyncWriter {
public:
    explicit AsyncWriter(OutputFile& out) : out_(out), thread_([this] { run(); }) {}
    ~AsyncWriter() { stop(); }
    AsyncWriter(const AsyncWriter&) = delete;
    AsyncWriter& operator=(const AsyncWriter&) = delete;

    void push(std::vector<std::string>&& batch) {
        std::unique_lock lk(m_);
        cv_.wait(lk, [&] { return queue_.empty() || error_; });
        if (error_) std::rethrow_exception(error_);
        queue_.push_back(std::move(batch));
        cv_.notify_all();
    }
    /// Waits until everything pushed is written; throws a write error.
    void drain() {
        std::unique_lock lk(m_);
        cv_.wait(lk, [&] { return (queue_.empty() && !busy_) || error_; });
        if (error_) std::rethrow_exception(error_);
    }
    /// Ends the thread; batches not yet written are dropped (drain() first to keep them).
    void stop() {
        {
            std::lock_guard lk(m_);
            stop_ = true;
            queue_.clear();
        }
        cv_.notify_all();
        if (thread_.joinable()) thread_.join();
    }

private:
    void run() {
        std::unique_lock lk(m_);
        while (true) {
            cv_.wait(lk, [&] { return stop_ || !queue_.empty(); });
            if (stop_) return;
            std::vector<std::string> batch = std::move(queue_.front());
            queue_.pop_front();
            busy_ = true;
            lk.unlock();
            std::exception_ptr err;
            try {
                for (const auto& t : batch) out_.write(t);
            } catch (...) {
                err = std::current_exception();
            }
            batch.clear();
            lk.lock();
            busy_ = false;
            if (err && !error_) error_ = err;
            cv_.notify_all();
        }
    }

    OutputFile& out_;
    std::mutex m_;
    std::condition_variable cv_;
    std::deque<std::vector<std::string>> queue_;
    bool stop_ = false, busy_ = false;
    std::exception_ptr error_;
    std::thread thread_;  // last: started once the members above exist
};

}  // namespace

struct TableWriter::State {
    explicit State(const std::string& target) : out(target) {}
    OutputFile out;
    std::string path, buf;
    std::size_t cols = 0, written = 0;
    std::optional<std::size_t> rows;
    bool npy = false;
    // CSV: the writer thread (declared after `out`: stopped before it is destroyed); null where
    // no thread could be had (then written here).
    std::unique_ptr<AsyncWriter> async;
    bool asyncTried = false;
    void send(std::vector<std::string>&& batch) {
        if (!asyncTried) {
            asyncTried = true;
            try {
                async = std::make_unique<AsyncWriter>(out);
            } catch (const std::system_error&) {  // no thread: written on this one
            }
        }
        if (async) {
            async->push(std::move(batch));
        } else {
            for (const auto& t : batch) out.write(t);
        }
    }
};

bool TableWriter::isNpy(const std::string& path) { return !isStdio(path) && hasNpyExtension(path); }

TableWriter::TableWriter(const std::string& path, std::size_t cols, std::optional<std::size_t> rows)
    : s_(std::make_unique<State>(path)) {
    State& s = *s_;
    s.path = path;
    s.cols = cols;
    s.rows = rows;
    s.npy = isNpy(path);
    if (s.npy) {
        if (!rows) throw InvalidArgument("TableWriter(" + path + "): a .npy output needs the row count first");
        s.out.write(npyHeaderBytes(4, *rows, cols));
    }
}

TableWriter::~TableWriter() = default;

void TableWriter::append(std::span<const float> values) {
    State& s = *s_;
    if (s.cols == 0 ? !values.empty() : values.size() % s.cols != 0)
        throw InvalidArgument("TableWriter(" + s.path + "): " + std::to_string(values.size()) +
                              " values are not whole rows of " + std::to_string(s.cols));
    const std::size_t rows = s.cols ? values.size() / s.cols : 0;
    if (s.rows && s.written + rows > *s.rows)
        throw InvalidArgument("TableWriter(" + s.path + "): more than the " + std::to_string(*s.rows) + " rows announced");
    s.written += rows;
    if (s.npy) {
        appendNpyData(s.out, values);
        return;
    }
    // CSV: small appends gather in buf (sent at 1 MiB); large ones are formatted on all cores
    // and sent with what buf held before them, in order.
    std::vector<std::string> texts = formatCsvPieces(s.cols, values, s.buf);
    if (!texts.empty()) {
        if (!s.buf.empty()) texts.insert(texts.begin(), std::move(s.buf));
        s.buf = std::string();
        s.send(std::move(texts));
    } else if (s.buf.size() >= kChunk) {
        std::vector<std::string> one;
        one.push_back(std::move(s.buf));
        s.buf = std::string();
        s.send(std::move(one));
    }
}

void TableWriter::commit() {
    State& s = *s_;
    if (s.rows && s.written != *s.rows)
        throw InvalidArgument("TableWriter(" + s.path + "): " + std::to_string(s.written) + " rows written, " +
                              std::to_string(*s.rows) + " announced");
    if (s.async) {  // everything sent is written (or its error thrown), then the thread ends
        s.async->drain();
        s.async->stop();
    }
    if (!s.buf.empty()) s.out.write(s.buf);
    s.buf.clear();
    s.out.commit();
}

// ---- streaming policy --------------------------------------------------------------------------------

/// Rows per chunk of a streamed command: QUATVK_CHUNK_ROWS (a test hook) or 2^16 (every buffer
/// of a chunk stays under glibc's 32 MiB mmap threshold and in the caches; chunks reuse the heap).
std::size_t streamChunkRows() {
    if (const char* e = std::getenv("QUATVK_CHUNK_ROWS")) {
        char* end = nullptr;
        const unsigned long long v = std::strtoull(e, &end, 10);
        if (end != e && *end == '\0' && v > 0) return static_cast<std::size_t>(std::max<unsigned long long>(v, 2));
    }
    return std::size_t(1) << 16;
}

/// Output that may be written chunk after chunk: a regular file, or a path that does not exist
/// yet (written atomically by OutputFile, so nothing is visible before the run succeeded).
/// Stdout, the descriptors under /dev and /proc and existing special files (a FIFO) are written
/// in place; there the whole input is read and checked first, so a bad row never leaves half an
/// output behind.
bool streamableOutput(const std::string& out) {
    if (out.empty() || out == "-" || out.rfind("/dev/", 0) == 0 || out.rfind("/proc/", 0) == 0) return false;
    struct stat st {};
    return !(::stat(out.c_str(), &st) == 0 && !S_ISREG(st.st_mode));  // a FIFO, a device: written in place
}

std::string formatDouble(double v) {
    char buf[64];
    auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 9);
    return std::string(buf, res.ptr);
}

}  // namespace quatvk::cli
