// Reading CSV text: one line at a time (csvLine, with the header, comment and column rules and
// their messages) and many complete lines at once on the CSV threads (parseCsvLinesParallel).
// parseCsv (table.hpp) reads a whole text; TableReader (table_reader.cpp) reads chunk after
// chunk with the same functions. Internal to the command-line tool.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "table.hpp"

namespace quatvk::cli::io {

/// What the CSV reader knows between lines (and between chunks of a TableReader).
struct CsvState {
    std::size_t lineNo = 0, firstDataLine = 0, cols = 0;
    bool seenContent = false;  // a header or data line was seen
    std::vector<std::string_view> fields;
    std::vector<double> row;
    std::vector<float> rowF;  // the row of a float32 parse
};

/// Lines a TableReader chunk needs before it tries the threaded parse.
constexpr std::size_t kParseMinLines = 16384;

/// One line of CSV text (without its '\n'): a data row is appended to `vals` (t.values, or the
/// float32 values of a ReadSpec::float32 reader) and to t (lines, rows).
template <class T>
void csvLine(std::string_view line, CsvState& st, Table& t, std::vector<T>& vals, const std::string& source,
             const ReadSpec& spec);

/// Parses complete lines of CSV text (each ending in '\n'), all after the first data line, into
/// t and vals: split over the cores in pieces at line boundaries (about kParseBytesPerPiece or
/// more each), each parsed into its own table with a copy of the state (line numbers counted
/// from the piece's start), then joined in order with the line numbers shifted by the lines of
/// the pieces before. Any error sends the whole text through the one-thread parser again, so
/// the message is that of the first bad line in the file, with its exact line number (a piece
/// cannot name its lines before the pieces ahead of it are counted, and an error is rare).
template <class T>
void parseCsvLinesParallel(std::string_view text, CsvState& st, Table& t, std::vector<T>& vals,
                           const std::string& source, const ReadSpec& spec);

}  // namespace quatvk::cli::io
