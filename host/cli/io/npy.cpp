#include "npy.hpp"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <limits>
#include <system_error>
#include <type_traits>

#include "common.hpp"
#include "number.hpp"
#include "output.hpp"

namespace quatvk::cli::io {

namespace {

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

}  // namespace

void checkNpyDataSize(const NpyLayout& l, std::uint64_t have, const std::string& source) {
    if (have < l.dataBytes)
        inputError(source + ": truncated .npy file (shape " + l.shape + " " +
                   (l.itemSize == 8 ? "float64" : "float32") + " needs " + std::to_string(l.dataBytes) +
                   " data bytes, the file has " + std::to_string(have) + ")");
    if (have > l.dataBytes)
        inputError(source + ": " + std::to_string(have - l.dataBytes) +
                   " unexpected bytes after the array data (only one array per file is supported)");
}

std::uint64_t npyTableBytes(const NpyLayout& l) { return l.count * sizeof(double) + l.rows * sizeof(std::size_t); }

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
                    inputError(t.where(i / t.cols, i % t.cols) + ": non-finite value " +
                               formatDouble(double(t.f32[i])) + " (NaN and infinity are not allowed here)");
        }
    }
    t.lines.resize(t.rows);
    for (std::size_t r = 0; r < t.rows; ++r) t.lines[r] = t.firstRow + r + 1;
}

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

template <class T> void appendNpyData(OutputFile& out, std::span<const T> values) {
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

template <class T> void writeNpy(OutputFile& out, std::size_t rows, std::size_t cols, std::span<const T> values) {
    out.write(npyHeaderBytes(sizeof(T), rows, cols));
    appendNpyData(out, values);
}

template void appendNpyData<float>(OutputFile&, std::span<const float>);
template void writeNpy<float>(OutputFile&, std::size_t, std::size_t, std::span<const float>);
template void writeNpy<double>(OutputFile&, std::size_t, std::size_t, std::span<const double>);

}  // namespace quatvk::cli::io

namespace quatvk::cli {

using namespace io;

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
            fail("the .npy header claims " + std::to_string(headerLen) + " bytes (at most " +
                 std::to_string(kNpyMaxHeader) + " are accepted)");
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
    if (h.shape.size() > 2 || h.shape.empty()) fail("expected a 1-D or 2-D array, got shape " + shapeText(h.shape));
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

}  // namespace quatvk::cli
