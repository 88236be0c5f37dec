// formatDouble (table.hpp): a number as messages write it.
#include <charconv>
#include <string>

#include "table.hpp"

namespace quatvk::cli {

std::string formatDouble(double v) {
    char buf[64];
    auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 9);
    return std::string(buf, res.ptr);
}

}  // namespace quatvk::cli
