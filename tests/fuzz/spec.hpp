// The read spec of the CSV and .npy fuzz targets, picked by an input's first byte: column counts
// (bits 0-2), NaN allowed (bit 3), empty table allowed (bit 4). Shared by the fuzz targets and by
// tests/cli_fuzz_corpus_test.cpp, which replays the same inputs in the ordinary suite.
#pragma once

#include <cstddef>
#include <vector>

#include "io/table.hpp"

namespace quatvk::cli {

inline ReadSpec fuzzReadSpec(unsigned char mode) {
    static const std::vector<std::size_t> choices[] = {{4}, {3}, {9}, {1, 2}, {}, {1}, {4, 5}, {2}};
    ReadSpec spec;
    spec.cols = choices[mode & 7];
    spec.allowNaN = (mode & 8) != 0;
    spec.allowEmpty = (mode & 16) != 0;
    return spec;
}

}  // namespace quatvk::cli
