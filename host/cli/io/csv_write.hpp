// Writing CSV text: whole rows, 9 significant digits, formatted on the CSV threads in pieces
// of whole rows (the bytes are those of one thread). Internal to the command-line tool.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <vector>

namespace quatvk::cli {
class OutputFile;
}  // namespace quatvk::cli

namespace quatvk::cli::io {

/// CSV text of whole rows, formatted on the CSV threads in pieces of at least 16,384 rows (one
/// string per piece, in order); under two pieces' worth, appended to `small` on this thread.
/// Returns the pieces (empty when the rows went to `small`).
template <class T>
std::vector<std::string> formatCsvPieces(std::size_t cols, std::span<const T> values, std::string& small);

/// rows x cols values (row-major) as CSV text to `out`.
template <class T> void writeCsv(OutputFile& out, std::size_t rows, std::size_t cols, std::span<const T> values);

}  // namespace quatvk::cli::io
