// Reading and writing numeric tables for the command-line tool: CSV text (files or stdin/stdout)
// and NumPy .npy files. Bad file contents throw quatvk::InputError with a message that names the
// file, line and column; output files are written atomically (see output.hpp).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace quatvk::cli {

enum class TableFormat { csv, npy };

struct Table {
    std::string source;  ///< name used in messages: the path as given, or "<stdin>"
    TableFormat format = TableFormat::csv;
    std::size_t rows = 0, cols = 0;
    std::vector<double> values;  ///< row-major, rows * cols (empty where f32 holds the values)
    /// The values as float32, row-major, rows * cols, where a reader was asked for them
    /// (ReadSpec::float32) and the input is a float32 .npy (the bytes as read, no conversion) or
    /// CSV text (each number parsed straight to the nearest float).
    /// Valid until the reader that filled it reads again (or is destroyed).
    std::span<const float> f32;
    std::vector<std::size_t> lines;  ///< 1-based source line of each row (.npy: row index + 1)
    std::size_t firstRow = 0;        ///< index of row 0 in the whole input (a chunk of a TableReader)

    /// values[r * cols + c] (or f32's); throws quatvk::InvalidArgument when out of range.
    double at(std::size_t r, std::size_t c) const;
    /// Location of a cell for messages (row, col are 0-based table indices):
    /// "file.csv:LINE:COL", "<stdin>:LINE:COL", "file.npy:row R, column C" (1-based).
    std::string where(std::size_t row, std::size_t col) const;
    /// Location of a whole row: "file.csv:LINE", "file.npy:row R".
    std::string where(std::size_t row) const;
};

struct ReadSpec {
    std::vector<std::size_t> cols;  ///< allowed column counts ({4}, {9}, {1, 2}); empty = any (but consistent)
    bool allowNaN = false;          ///< accept NaN and +-inf
    bool allowEmpty = false;        ///< accept a table without rows
    std::string what;               ///< e.g. "quaternions (x,y,z,w)", used in messages
    /// TableReader: a float32 .npy input is handed over as Table::f32 (no float64 copy), CSV
    /// text is parsed straight into Table::f32 (correctly rounded floats; a number beyond the
    /// float32 range is "out of range"); float64 .npy inputs fill Table::values as always.
    bool float32 = false;
    /// Columns from this index on hold float32 data (the library takes them as float): a finite
    /// value beyond float32's range (one that rounds to infinity as a float: "1e39") is refused
    /// with its line and column ("number out of range"), from CSV text and float64 .npy files
    /// alike. Columns before it (track ids, clock times) stay double. npos: no column; with
    /// float32 every column is float32 data.
    std::size_t float32From = std::string::npos;
    std::size_t firstFloat32Col() const { return float32 ? 0 : float32From; }
};

/// Reads a table. "-" or "" = stdin (CSV). A name ending in ".npy" (any case) is read as NumPy
/// (v1.0/2.0/3.0, dtype '<f4' or '<f8', 1-D = N x 1 or 2-D, C order); anything else as CSV text
/// (a file starting with the .npy magic bytes is read as .npy whatever its name).
Table readTable(const std::string& path, const ReadSpec& spec);

/// The parsers behind readTable, on data already in memory; `source` is the name used in messages.
Table parseCsv(std::string_view text, const std::string& source, const ReadSpec& spec);
Table parseNpy(std::string_view bytes, const std::string& source, const ReadSpec& spec);

/// What a .npy preamble and header say, before any data is read (readTable checks the data size
/// against the file's real size and the memory it needs against the memory available first).
struct NpyLayout {
    std::uint64_t rows = 0, cols = 0, count = 0, dataBytes = 0;
    std::size_t itemSize = 0, dataStart = 0;  ///< bytes per value (4 or 8); offset of the data
    bool oneDim = false;
    std::string shape;  ///< "(R, C)" for messages
};
/// Parses the preamble and header in `bytes` (which may end anywhere after the header). Throws
/// quatvk::InputError like parseNpy.
NpyLayout parseNpyLayout(std::string_view bytes, const std::string& source, const ReadSpec& spec);

/// Reads a table chunk after chunk (bounded memory): the same formats, checks and messages as
/// readTable (file:line:column, .npy row and column counted over the whole input). The memory
/// check of readTable is kept as it is (the whole input against the memory available).
/// A named regular float32 .npy file is memory-mapped (read-only) instead of read: a chunk's
/// Table::f32 is a view of the file's pages, which the device imports with no copy; the pages of
/// chunks already handed out leave the process at the next call (bounded resident memory), and
/// a file truncated by another process while mapped ends the tool with a message (SIGBUS
/// handler, mapped_file.hpp). float64 and other inputs are read with read() as before.
class TableReader {
public:
    TableReader(const std::string& path, const ReadSpec& spec);
    ~TableReader();
    TableReader(const TableReader&) = delete;
    TableReader& operator=(const TableReader&) = delete;
    /// Replaces `chunk` with the next rows (at most maxRows >= 1; chunk.firstRow = rows read
    /// before). Returns false, with chunk.rows == 0, at the end of the input; an input without
    /// rows then throws "no rows" unless spec.allowEmpty. Throws quatvk::InputError.
    bool next(Table& chunk, std::size_t maxRows);
    const std::string& source() const;
    /// The number of rows, when known before reading (.npy).
    std::optional<std::size_t> totalRows() const;
    /// The whole file where it is read through a read-only mapping (a named regular float32 .npy
    /// file; off with QUATVK_NPY_MMAP=0, mapped_file.hpp): chunks' Table::f32 then point into it.
    /// Empty where the input is read with read().
    std::span<const char> mapping() const;
    struct State;

private:
    std::unique_ptr<State> s_;
};

/// Writes a table chunk after chunk through one OutputFile: nothing is visible at the target
/// until commit(). A .npy target needs the row count first (`rows`); commit() checks it. CSV
/// text is formatted on the CSV threads and written on a writer thread of its own (in order; a
/// write error is thrown by a later append() or commit()).
class TableWriter {
public:
    TableWriter(const std::string& path, std::size_t cols, std::optional<std::size_t> rows);
    ~TableWriter();
    TableWriter(const TableWriter&) = delete;
    TableWriter& operator=(const TableWriter&) = delete;
    void append(std::span<const float> values);  ///< whole rows, row-major
    void commit();
    /// Whether `path` is written as .npy (which needs the row count up front).
    static bool isNpy(const std::string& path);

private:
    struct State;
    std::unique_ptr<State> s_;
};

/// Test hook: the number of threads CSV text is parsed and formatted on (0 = the default:
/// QUATVK_CSV_THREADS where set (1..16, read once), else
/// std::thread::hardware_concurrency() read once, at most 16). Inputs and outputs under two
/// pieces (about 1 MiB of text to parse, 32768 rows to format) stay on one thread anyway. The
/// rows, lines, messages and bytes do not depend on it (tests/cli_stream_test.cpp).
void setCsvThreadsForTesting(std::size_t threads);

/// Rows per chunk of a streamed command: QUATVK_CHUNK_ROWS (a test hook; at least 2) or 2^16.
std::size_t streamChunkRows();
/// Whether an output may be written chunk after chunk: a regular file or a new path, written
/// atomically by OutputFile. Stdout, /dev and /proc paths and existing special files (FIFOs) are
/// written in place, so there the whole input is read and checked first (one pass) and a bad row
/// never leaves half an output.
bool streamableOutput(const std::string& path);

/// Writes rows x cols values (row-major). "-" or "" = stdout as CSV; ".npy" (any case) = NumPy
/// v1.0, float64 for the double overload, float32 for the float overload; anything else = CSV
/// (comma separated, 9 significant digits, "\n" line endings, no header). Written through
/// OutputFile (output.hpp): files appear whole or not at all (anonymous temporary + linkat), the
/// target's mode is kept, special files and /dev/stdout are written in place; any failure throws
/// SystemError naming the file and leaves the target as it was.
/// values.size() != rows * cols throws quatvk::InvalidArgument.
void writeTable(const std::string& path, std::size_t rows, std::size_t cols, std::span<const double> values);
void writeTable(const std::string& path, std::size_t rows, std::size_t cols, std::span<const float> values);

/// A number as messages write it: 9 significant digits, shortest form ("1e+39", "0.5").
std::string formatDouble(double v);

}  // namespace quatvk::cli
