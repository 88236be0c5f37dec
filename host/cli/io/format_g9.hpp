// A float as CSV text: the characters of printf("%.9g", double(v)) (what
// std::to_chars(p, end, double(v), std::chars_format::general, 9) writes), faster (the measurement
// is in docs/design/decisions.md).
//
// Why not a library: the CSV writer spent most of a large CSV output in std::to_chars with a
// precision (libstdc++ takes Ryu's printf path, ~100-160 ns a number on the 2-core VM), and
// {fmt} 9 (Debian libfmt-dev) measured slower still (~220 ns) for "{:.9g}". Shortest round-trip
// output (to_chars without a precision) is faster but writes different text ("0.1" for what is
// "0.100000001" today), and the CSV format is fixed at 9 significant digits.
//
// How: |v| (exact in long double) is scaled by an exact power of ten (10^s, |s| <= 27, is exact
// in the 64-bit mantissa of x87 long double) into [1e8, 1e9); one rounding of a product or
// quotient leaves it within 2^-34 of the exact value. Where the fraction is within 2^-28 of a
// half (a possible tie or near-tie), and for values outside 1e-19 .. 1e36, non-finite values and
// subnormals, std::to_chars writes the number instead. tests/cli_format_test.cpp compares both
// on millions of bit patterns covering every exponent.
#pragma once

namespace quatvk::cli {

/// Writes the text of v (at most 16 characters) at p; returns the end.
char* formatG9(char* p, float v);

}  // namespace quatvk::cli
