#include "table.hpp"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <optional>
#include <system_error>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "output.hpp"
#include "quatvk/errors.hpp"

namespace quatvk::cli {

// ---- small helpers ----------------------------------------------------------------------------------

namespace {

constexpr std::string_view kNpyMagic{"\x93NUMPY", 6};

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

std::string formatDouble(double v) {
    char buf[64];
    auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 9);
    return std::string(buf, res.ptr);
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

enum class NumParse { ok, notNumber, outOfRange };

NumParse parseNumber(std::string_view tok, double& out) {
    const char* b = tok.data();
    const char* e = b + tok.size();
    if (b != e && *b == '+') {
        ++b;
        if (b != e && (*b == '+' || *b == '-')) return NumParse::notNumber;
    }
    if (b == e) return NumParse::notNumber;
    auto [p, ec] = std::from_chars(b, e, out, std::chars_format::general);
    if (ec == std::errc::result_out_of_range) return p == e ? NumParse::outOfRange : NumParse::notNumber;
    if (ec != std::errc() || p != e) return NumParse::notNumber;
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

std::string readAll(std::FILE* f, const std::string& name) {
    std::string data;
    char buf[1 << 16];
    while (true) {
        const std::size_t got = std::fread(buf, 1, sizeof buf, f);
        data.append(buf, got);
        if (got < sizeof buf) {
            if (std::ferror(f)) {
                const int err = errno;
                throw InputError("cannot read " + name + ": " + std::strerror(err));
            }
            break;
        }
    }
    return data;
}

std::string readFile(const std::string& path) {
    errno = 0;
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) {
        const int err = errno;
        throw InputError("cannot open " + path + ": " + std::strerror(err));
    }
    struct Closer {
        std::FILE* f;
        ~Closer() { std::fclose(f); }
    } closer{f};
    return readAll(f, path);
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
    return values[r * cols + c];
}

std::string Table::where(std::size_t row) const {
    const std::size_t line = row < lines.size() ? lines[row] : row + 1;
    if (format == TableFormat::npy) return source + ":row " + std::to_string(row + 1);
    return source + ":" + std::to_string(line);
}

std::string Table::where(std::size_t row, std::size_t col) const {
    if (format == TableFormat::npy) return where(row) + ", column " + std::to_string(col + 1);
    return where(row) + ":" + std::to_string(col + 1);
}

// ---- reading ----------------------------------------------------------------------------------------

Table parseCsv(std::string_view text, const std::string& source, const ReadSpec& spec) {
    Table t;
    t.source = source;
    t.format = TableFormat::csv;
    if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // UTF-8 byte order mark

    std::vector<std::string_view> fields;
    std::vector<double> row;
    std::size_t pos = 0, lineNo = 0, firstDataLine = 0;
    bool seenContent = false;  // a header or data line was seen
    while (pos < text.size()) {
        const std::size_t nl = text.find('\n', pos);
        std::string_view line = text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
        pos = (nl == std::string_view::npos) ? text.size() : nl + 1;
        ++lineNo;
        std::size_t first = 0;
        while (first < line.size() && isBlank(line[first])) ++first;
        if (first == line.size() || line[first] == '#') continue;

        splitFields(line, source, lineNo, fields);
        auto at = [&] { return source + ":" + std::to_string(lineNo); };

        row.clear();
        std::optional<std::size_t> bad;
        NumParse badKind = NumParse::ok;
        for (std::size_t k = 0; k < fields.size(); ++k) {
            double v = 0;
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
            if (!seenContent && row.empty() && badKind == NumParse::notNumber && !notName) {  // header line
                seenContent = true;
                continue;
            }
            if (!seenContent && row.empty() && badKind == NumParse::notNumber)
                inputError(at() + ":" + std::to_string(*notName + 1) + ": not a number: " + quoteToken(fields[*notName]) +
                           " (and not a header line either: a header holds names, printable text with letters)");
            std::string msg = at() + ":" + std::to_string(*bad + 1) + ": ";
            if (badKind == NumParse::outOfRange) {
                msg += "number out of range: " + quoteToken(fields[*bad]);
            } else {
                msg += "not a number: " + quoteToken(fields[*bad]);
                if (row.empty())
                    msg += firstDataLine == 0 ? std::string(" (only one header line is allowed)")
                                              : " (a header line is only allowed before the first data line, line " +
                                                    std::to_string(firstDataLine) + ")";
            }
            inputError(msg);
        }
        seenContent = true;

        if (t.rows == 0) {
            if (!colsAllowed(spec, fields.size()))
                inputError(at() + ": expected " + columnChoice(spec.cols) + forWhat(spec) + ", got " +
                           std::to_string(fields.size()));
            t.cols = fields.size();
            firstDataLine = lineNo;
        } else if (fields.size() != t.cols) {
            inputError(at() + ": expected " + columnChoice({t.cols}) + forWhat(spec) + " (as in line " +
                       std::to_string(firstDataLine) + "), got " + std::to_string(fields.size()));
        }
        if (!spec.allowNaN) {
            for (std::size_t k = 0; k < row.size(); ++k)
                if (!std::isfinite(row[k]))
                    inputError(at() + ":" + std::to_string(k + 1) + ": non-finite value " + quoteToken(fields[k]) +
                               " (NaN and infinity are not allowed here)");
        }
        t.values.insert(t.values.end(), row.begin(), row.end());
        t.lines.push_back(lineNo);
        ++t.rows;
    }
    if (t.rows == 0 && spec.cols.size() == 1) t.cols = spec.cols[0];
    checkEmpty(t, spec);
    return t;
}

Table parseNpy(std::string_view bytes, const std::string& source, const ReadSpec& spec) {
    Table t;
    t.source = source;
    t.format = TableFormat::npy;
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
    } else {
        fail("unsupported .npy format version " + std::to_string(major) + "." + std::to_string(minor) +
             " (supported: 1.0, 2.0, 3.0)");
    }
    if (bytes.size() - headerStart < headerLen)
        fail("truncated .npy file (the header is " + std::to_string(headerLen) + " bytes, the file has " +
             std::to_string(bytes.size() - headerStart) + " after the preamble)");

    const NpyHeader h = NpyHeaderParser(bytes.substr(headerStart, headerLen), source).parse();

    std::size_t itemSize = 0;
    if (h.descr == "<f8") {
        itemSize = 8;
    } else if (h.descr == "<f4") {
        itemSize = 4;
    } else {
        fail("unsupported dtype " + quoteToken(h.descr) +
             " (need little-endian float32 '<f4' or float64 '<f8'; convert with a.astype(numpy.float64))");
    }
    if (h.shape.size() > 2 || h.shape.empty())
        fail("expected a 1-D or 2-D array, got shape " + shapeText(h.shape));
    if (h.fortran)
        fail("fortran_order True is not supported (save a C-ordered array, e.g. numpy.ascontiguousarray(a))");

    const std::uint64_t rows = h.shape[0];
    const std::uint64_t cols = h.shape.size() == 2 ? h.shape[1] : 1;
    constexpr std::uint64_t maxU = std::numeric_limits<std::uint64_t>::max();
    if ((cols != 0 && rows > maxU / cols) || (rows * cols > maxU / itemSize) ||
        rows * cols * itemSize > std::numeric_limits<std::size_t>::max())
        fail("array too large: shape " + shapeText(h.shape));
    const std::size_t count = static_cast<std::size_t>(rows * cols);
    const std::size_t dataBytes = count * itemSize;
    const std::size_t dataStart = headerStart + headerLen;
    const std::size_t have = bytes.size() - dataStart;
    if (have < dataBytes)
        fail("truncated .npy file (shape " + shapeText(h.shape) + " " + (itemSize == 8 ? "float64" : "float32") +
             " needs " + std::to_string(dataBytes) + " data bytes, the file has " + std::to_string(have) + ")");
    if (have > dataBytes)
        fail(std::to_string(have - dataBytes) +
             " unexpected bytes after the array data (only one array per file is supported)");

    const bool emptyVector = h.shape.size() == 1 && rows == 0;
    if (!emptyVector && !colsAllowed(spec, static_cast<std::size_t>(cols)))
        fail("expected " + columnChoice(spec.cols) + forWhat(spec) + ", got " + std::to_string(cols) +
             " (shape " + shapeText(h.shape) + ")");

    t.rows = static_cast<std::size_t>(rows);
    t.cols = emptyVector ? (spec.cols.size() == 1 ? spec.cols[0] : 0) : static_cast<std::size_t>(cols);
    t.values.resize(count);
    const char* data = bytes.data() + dataStart;
    for (std::size_t i = 0; i < count; ++i) {
        const std::uint64_t bits = loadLE(data + i * itemSize, itemSize);
        const double v = itemSize == 8 ? std::bit_cast<double>(bits)
                                       : static_cast<double>(std::bit_cast<float>(static_cast<std::uint32_t>(bits)));
        if (!spec.allowNaN && !std::isfinite(v))
            inputError(t.where(i / t.cols, i % t.cols) + ": non-finite value " + formatDouble(v) +
                       " (NaN and infinity are not allowed here)");
        t.values[i] = v;
    }
    t.lines.resize(t.rows);
    for (std::size_t r = 0; r < t.rows; ++r) t.lines[r] = r + 1;
    checkEmpty(t, spec);
    return t;
}

Table readTable(const std::string& path, const ReadSpec& spec) {
    if (isStdio(path)) {
        if (stdioWasClosed(0)) throw InputError("cannot read <stdin>: stdin is closed");
        const std::string data = readAll(stdin, "<stdin>");
        if (std::string_view(data).substr(0, 6) == kNpyMagic) return parseNpy(data, "<stdin>", spec);  // .npy piped in
        return parseCsv(data, "<stdin>", spec);
    }
    const std::string data = readFile(path);
    if (hasNpyExtension(path) || std::string_view(data).substr(0, 6) == kNpyMagic) return parseNpy(data, path, spec);
    return parseCsv(data, path, spec);
}

// ---- writing ----------------------------------------------------------------------------------------

namespace {

constexpr std::size_t kChunk = 1 << 20;

template <class T>
void writeCsv(OutputFile& out, std::size_t rows, std::size_t cols, std::span<const T> values) {
    std::string buf;
    buf.reserve(kChunk + 1024);
    for (std::size_t r = 0; r < rows; ++r) {
        for (std::size_t c = 0; c < cols; ++c) {
            if (c) buf += ',';
            char num[64];
            auto res = std::to_chars(num, num + sizeof num, static_cast<double>(values[r * cols + c]),
                                     std::chars_format::general, 9);
            buf.append(num, res.ptr);
        }
        buf += '\n';
        if (buf.size() >= kChunk) {
            out.write(buf);
            buf.clear();
        }
    }
    out.write(buf);
}

template <class T>
void writeNpy(OutputFile& out, std::size_t rows, std::size_t cols, std::span<const T> values) {
    static_assert(sizeof(T) == 4 || sizeof(T) == 8);
    using Bits = std::conditional_t<sizeof(T) == 8, std::uint64_t, std::uint32_t>;
    std::string dict = std::string("{'descr': '") + (sizeof(T) == 8 ? "<f8" : "<f4") +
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

}  // namespace quatvk::cli
