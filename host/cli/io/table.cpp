// Table's accessors, whole-table reading and writing (readTable, writeTable: the format from the
// name or the magic bytes), and the streaming policy of the commands.
#include "table.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <limits>

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

#include "common.hpp"
#include "csv_write.hpp"
#include "npy.hpp"
#include "output.hpp"
#include "quatvk/errors.hpp"

namespace quatvk::cli {

using namespace io;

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
        fileSize = static_cast<std::uint64_t>(st.st_size) -
                   std::min<std::uint64_t>(static_cast<std::uint64_t>(st.st_size),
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
            major == 1 ? 10 + static_cast<std::size_t>(loadLE(data.data() + 8, 2))
            : data.size() >= 12
                ? 12 + std::min<std::size_t>(static_cast<std::size_t>(loadLE(data.data() + 8, 4)), kNpyMaxHeader + 1)
                : 12;
        readUpTo(fd, data, headerEnd, path);
        const NpyLayout l = parseNpyLayout(data, path, spec);
        if (regular) checkNpyDataSize(l, fileSize - std::min<std::uint64_t>(fileSize, l.dataStart), path);
        requireMemory(
            l.dataStart + l.dataBytes + npyTableBytes(l),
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

}  // namespace quatvk::cli
