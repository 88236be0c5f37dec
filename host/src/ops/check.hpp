// Argument checks shared by the GPU and CPU entry points.
#pragma once

#include <cstddef>
#include <string>

#include "quatvk/errors.hpp"

namespace quatvk::detail {

inline void checkSize(const char* op, const char* arg, std::size_t got, std::size_t want) {
    if (got != want)
        throw InvalidArgument(std::string("quatvk::") + op + ": " + arg + " has " + std::to_string(got) +
                              " elements, expected " + std::to_string(want));
}

/// For a broadcasting argument: size 1 or n.
inline void checkBroadcast(const char* op, const char* arg, std::size_t got, std::size_t n) {
    if (got != n && got != 1)
        throw InvalidArgument(std::string("quatvk::") + op + ": " + arg + " has " + std::to_string(got) +
                              " elements, expected 1 (broadcast) or " + std::to_string(n));
}

}  // namespace quatvk::detail
