// Numbers in CSV text: the double and float32 parses (locale-independent, every token whole)
// and the one message for a value beyond float32. Inline: they run for every field of a line
// that the one-pass path (csv_read.cpp) leaves to them. Internal to the command-line tool.
#pragma once

#include <charconv>
#include <cmath>
#include <string>
#include <string_view>
#include <system_error>

#include <fast_float/fast_float.h>

namespace quatvk::cli::io {

enum class NumParse { ok, notNumber, outOfRange, outOfFloatRange };

/// One leading '+' is allowed (not "++" or "+-"); false for a token with no number after it.
inline bool skipPlus(const char*& b, const char* e) {
    if (b != e && *b == '+') {
        ++b;
        if (b != e && (*b == '+' || *b == '-')) return false;
    }
    return b != e;
}

inline NumParse parseNumber(std::string_view tok, double& out) {
    const char* b = tok.data();
    const char* e = b + tok.size();
    if (!skipPlus(b, e)) return NumParse::notNumber;
    // fast_float (locale-independent, the same grammar as std::from_chars' general format) on
    // the common path; it reports no overflow or underflow, so an infinite or zero result is
    // parsed again by std::from_chars, which does ("1e999" is out of range, "inf" is not).
    // An underflow ("1e-400", 0.000...1 past double's subnormals) is the number it rounds to, a
    // signed zero, as numpy and strtod read it (since 0.9.0; it was "out of range" while "1e-50"
    // was 0 for float32 data); an overflow ("1e999") stays out of range.
    double fv = 0;
    auto ff = fast_float::from_chars(b, e, fv, fast_float::chars_format::general);
    const bool ffWhole = ff.ec == std::errc() && ff.ptr == e;
    if (ffWhole && fv != 0 && !std::isinf(fv)) {
        out = fv;
        return NumParse::ok;
    }
    auto [p, ec] = std::from_chars(b, e, out, std::chars_format::general);
    if (ec == std::errc::result_out_of_range && p == e && ffWhole && fv == 0) {
        out = fv;
        return NumParse::ok;
    }
    if (ec == std::errc::result_out_of_range) return p == e ? NumParse::outOfRange : NumParse::notNumber;
    if (ec != std::errc() || p != e) return NumParse::notNumber;
    return NumParse::ok;
}

/// A finite double that rounds to infinity as a float (|x| >= FLT_MAX + half an ulp), and the one
/// message for it (CSV in both parses, float64 .npy): "number out of range: TEXT (beyond float32 ...)".
inline bool beyondFloat32(double v) { return std::isfinite(v) && std::isinf(static_cast<float>(v)); }
inline std::string beyondFloat32Message(const std::string& text) {
    return "number out of range: " + text + " (beyond float32: |x| > 3.40282347e+38)";
}

/// The float32 parse (ReadSpec::float32 CSV input): fast_float straight into a float, so the
/// value is the correctly rounded float of the decimal text (a double first, then a float, can
/// round twice: "3.01748788356781" is 3.01748776f read directly, 3.017488f through a double).
/// Which tokens are numbers, and which are out of range, is decided as by the double parse
/// above: a zero, infinite or unparsed float result is parsed again as a double, so "1e-50"
/// stays a number (it becomes 0, as float(double) did), so does "1e-400", "1e999" stays "out of
/// range" (beyond double), "inf" and "nan" stay non-finite values. A number that is finite as a
/// double but rounds to infinity as a float ("1e39", "3.5e38": |x| >= FLT_MAX + half an ulp)
/// is outOfFloatRange: refused with its line and column (the double path let it become an
/// infinite float32 in the caller, a "non-finite norm" message for a quaternion, none at all for
/// a rotation vector).
inline NumParse parseNumber(std::string_view tok, float& out) {
    const char* b = tok.data();
    const char* e = b + tok.size();
    if (!skipPlus(b, e)) return NumParse::notNumber;
    float f = 0;
    const auto ff = fast_float::from_chars(b, e, f, fast_float::chars_format::general);
    const bool parsed = ff.ec == std::errc() && ff.ptr == e;
    if (parsed && f != 0 && !std::isinf(f)) {
        out = f;
        return NumParse::ok;
    }
    double d = 0;
    const NumParse r = parseNumber(tok, d);
    if (r != NumParse::ok) return r;
    if (ff.ptr != e) f = static_cast<float>(d);  // (fast_float and the double parse take the same text)
    if (std::isinf(f) && std::isfinite(d)) return NumParse::outOfFloatRange;
    out = f;
    return NumParse::ok;
}

/// Header text: valid UTF-8 without control characters; `letter` is set when it holds a letter

}  // namespace quatvk::cli::io
