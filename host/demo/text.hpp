// Text that the report may carry: UTF-8 whose characters XML 1.0 allows (tab, newline, carriage
// return, U+0020..U+D7FF, U+E000..U+FFFD, U+10000..U+10FFFF). Names read from a file are checked
// with it (bvh.cpp); anything else the report shows (paths, the command line) is made safe by
// svg::escape, which puts U+FFFD for each byte it cannot carry.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

namespace quatvk::demo::text {

/// Bytes of the character at s[i] if it is well-formed UTF-8 (shortest form, no surrogate) and
/// an XML 1.0 character; 0 if it is not (or i is past the end).
inline std::size_t xmlCharLength(std::string_view s, std::size_t i) {
    if (i >= s.size()) return 0;
    const auto b = [&](std::size_t k) { return static_cast<std::uint8_t>(s[i + k]); };
    const std::uint8_t c = b(0);
    if (c < 0x80) return c >= 0x20 || c == '\t' || c == '\n' || c == '\r' ? (c == 0x7f ? 0 : 1) : 0;
    std::size_t n = c >= 0xf0 ? 4 : c >= 0xe0 ? 3 : c >= 0xc2 ? 2 : 0;
    if (n == 0 || c > 0xf4 || i + n > s.size()) return 0;
    std::uint32_t cp = c & (n == 2 ? 0x1f : n == 3 ? 0x0f : 0x07);
    for (std::size_t k = 1; k < n; ++k) {
        if ((b(k) & 0xc0) != 0x80) return 0;
        cp = (cp << 6) | (b(k) & 0x3f);
    }
    if ((n == 3 && cp < 0x800) || (n == 4 && (cp < 0x10000 || cp > 0x10ffff))) return 0;  // overlong, too large
    if ((cp >= 0xd800 && cp <= 0xdfff) || cp == 0xfffe || cp == 0xffff) return 0;         // surrogates, non-characters
    if (cp >= 0x80 && cp <= 0x9f) return 0;  // C1 controls: allowed by XML 1.0, but control characters
    return n;
}

/// The offset of the first byte that is not part of such a character; npos if there is none.
inline std::size_t firstBadByte(std::string_view s) {
    for (std::size_t i = 0; i < s.size();) {
        const std::size_t n = xmlCharLength(s, i);
        if (n == 0) return i;
        i += n;
    }
    return std::string_view::npos;
}

}  // namespace quatvk::demo::text
