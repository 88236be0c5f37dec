// NumPy .npy files: the preamble and header (parseNpyLayout, table.hpp), the checks of the data
// against them, the data as doubles or as float32 in place, and the v1.0 form written.
// Internal to the command-line tool.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "table.hpp"

namespace quatvk::cli {
class OutputFile;
}  // namespace quatvk::cli

namespace quatvk::cli::io {

constexpr std::string_view kNpyMagic{"\x93NUMPY", 6};
constexpr std::size_t kNpyMaxHeader = 1 << 20;  // numpy writes a few hundred bytes; 1 MiB is plenty

inline std::uint64_t loadLE(const char* p, std::size_t n) {
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(static_cast<unsigned char>(p[i])) << (8 * i);
    return v;
}

inline void storeLE(char* p, std::uint64_t v, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) p[i] = static_cast<char>((v >> (8 * i)) & 0xffu);
}

/// The data bytes a file holds after its header (`have`) against what the header says.
void checkNpyDataSize(const NpyLayout& l, std::uint64_t have, const std::string& source);
/// Memory a float64 Table of the whole array takes (values and line numbers).
std::uint64_t npyTableBytes(const NpyLayout& l);

/// count values of itemSize bytes (little-endian float32/float64) into t.values and t.lines
/// (t.rows, t.cols, t.firstRow set); non-finite values are refused unless allowed.
void npyValues(const char* data, std::size_t count, std::size_t itemSize, Table& t, const ReadSpec& spec);

/// count little-endian float32 values at data as t.f32: in place where data is aligned for float
/// (on a little-endian host), else copied into `copy`. Non-finite values are refused unless
/// allowed: a vectorised scan of the exponent bits, then the first bad value named as npyValues
/// does.
void npyFloats(const char* data, std::size_t count, Table& t, const ReadSpec& spec, std::vector<float>& copy);

/// The .npy v1.0 preamble and header of a rows x cols array of float32 (4) or float64 (8).
std::string npyHeaderBytes(std::size_t itemSize, std::size_t rows, std::size_t cols);

/// The array data of a .npy file: on a little-endian host the values' own bytes, written as
/// they are (no copy); elsewhere converted in 1 MiB pieces.
template <class T> void appendNpyData(OutputFile& out, std::span<const T> values);

/// A whole .npy file: the header, then the data.
template <class T> void writeNpy(OutputFile& out, std::size_t rows, std::size_t cols, std::span<const T> values);

}  // namespace quatvk::cli::io
