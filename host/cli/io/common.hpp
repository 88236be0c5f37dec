// Pieces shared by the table readers and writers (io/*.cpp): path kinds, the helpers of their
// messages, reading a descriptor. Internal to the command-line tool.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "table.hpp"

namespace quatvk::cli::io {

/// Bytes gathered before a write (CSV text, converted .npy data).
constexpr std::size_t kChunk = 1 << 20;

bool isStdio(const std::string& path);
bool hasNpyExtension(const std::string& path);

/// 'token' for messages: printable ASCII kept, everything else as \xNN, long tokens cut short.
std::string quoteToken(std::string_view s);
/// "4 columns", "1 or 2 columns", "3, 4 or 9 columns"
std::string columnChoice(const std::vector<std::size_t>& cols);
std::string forWhat(const ReadSpec& spec);
bool colsAllowed(const ReadSpec& spec, std::size_t n);
[[noreturn]] void inputError(const std::string& msg);
void checkEmpty(const Table& t, const ReadSpec& spec);

/// Reads from fd until `want` bytes are in `out` (or end of file).
void readUpTo(int fd, std::string& out, std::size_t want, const std::string& name);
std::string mib(std::uint64_t bytes);

}  // namespace quatvk::cli::io
