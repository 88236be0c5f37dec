// TableReader: a table chunk after chunk (CSV text read in blocks, .npy data read or mapped).
#include "table.hpp"

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

#include "common.hpp"
#include "csv_read.hpp"
#include "mapped_file.hpp"
#include "npy.hpp"
#include "output.hpp"
#include "quatvk/errors.hpp"

namespace quatvk::cli {

using namespace io;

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
    std::string buf;  // bytes read and not yet parsed start at pos
    std::size_t pos = 0;
    CsvState csv;
    std::size_t rowsSoFar = 0;
    std::vector<float> f32copy;    // Table::f32 of a chunk that was not aligned in buf
    std::vector<float> csvF32;     // Table::f32 of a CSV chunk (ReadSpec::float32)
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
        s.fileSize =
            static_cast<std::uint64_t>(st.st_size) -
            std::min<std::uint64_t>(static_cast<std::uint64_t>(st.st_size), p > 0 ? static_cast<std::uint64_t>(p) : 0);
    }
    readUpTo(s.fd, s.buf, 12, s.source);
    const bool magic = std::string_view(s.buf).substr(0, 6) == kNpyMagic;
    s.npy = npyName || magic;
    if (magic && s.buf.size() >= 10) {
        const auto major = static_cast<unsigned char>(s.buf[6]);
        const std::size_t headerEnd =
            major == 1 ? 10 + static_cast<std::size_t>(loadLE(s.buf.data() + 8, 2))
            : s.buf.size() >= 12
                ? 12 + std::min<std::size_t>(static_cast<std::size_t>(loadLE(s.buf.data() + 8, 4)), kNpyMaxHeader + 1)
                : 12;
        readUpTo(s.fd, s.buf, headerEnd, s.source);
        s.layout = parseNpyLayout(s.buf, s.source, spec);
        const NpyLayout& l = s.layout;
        if (s.regular) checkNpyDataSize(l, s.fileSize - std::min<std::uint64_t>(s.fileSize, l.dataStart), s.source);
        // The memory check waits for the first next(): a whole-input read needs it all, a streamed
        // one a chunk's worth.
        s.wholeBytes = l.dataStart + l.dataBytes + npyTableBytes(l);
        s.wholeWhat =
            "reading " + s.source + " (shape " + l.shape + ", " + (l.itemSize == 8 ? "float64" : "float32") + ")";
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
                inputError(s.source +
                           ": the file was truncated or opened for writing by another process while being read");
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
            else npyValues(data, rows * t.cols, l.itemSize, t, s.spec);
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
                std::string more;                    // (not into buf: it may hold this chunk's Table::f32)
                readUpTo(s.fd, more, 1, s.source);
                if (!more.empty())
                    inputError(s.source +
                               ": unexpected bytes after the array data (only one array per file is supported)");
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

}  // namespace quatvk::cli
