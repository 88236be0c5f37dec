// Tests for the CSV number formatter (host/cli/io/format_g9.*): the same characters as
// std::to_chars(double(v), general, 9) (= printf "%.9g") for every kind of float.
#include <catch2/catch.hpp>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>

#include "io/format_g9.hpp"

namespace {

std::string reference(float v) {
    char b[64];
    return {b, std::to_chars(b, b + sizeof b, static_cast<double>(v), std::chars_format::general, 9).ptr};
}

std::string fast(float v) {
    char b[64];
    return {b, quatvk::cli::formatG9(b, v)};
}

float fromBits(std::uint32_t u) {
    float v;
    std::memcpy(&v, &u, 4);
    return v;
}

}  // namespace

TEST_CASE("formatG9: the text of %.9g for named values (zeros, ties, decades, range ends, non-finite)") {
    const float named[] = {0.0f, -0.0f, 1.0f, -1.0f, 0.1f, 0.5f, 1e-4f, 9.99999e-5f, 1e-5f, 123456789.0f, 1e9f,
                           999999999.0f, 1e8f, 99999999.0f, 0.25f, 3.14159265f, -2.71828183f, 1e-19f, 1e36f, 1e38f,
                           3.4028235e38f, std::numeric_limits<float>::min(), std::numeric_limits<float>::denorm_min(),
                           1e-40f,
                           // exact ties at the 10th digit (2^-14 = 6.103515625e-05) and neighbours
                           std::ldexp(1.0f, -14), std::ldexp(1.0f, -24), std::ldexp(3.0f, -15), 16777216.0f,
                           16777215.0f, std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity(),
                           std::numeric_limits<float>::quiet_NaN()};
    for (float v : named) {
        INFO("value bits " << std::hex << [&] {
            std::uint32_t u;
            std::memcpy(&u, &v, 4);
            return u;
        }());
        CHECK(fast(v) == reference(v));
    }
    CHECK(fast(0.1f) == "0.100000001");
    CHECK(fast(-0.0f) == "-0");
    CHECK(fast(1e-5f) == "9.99999975e-06");
    CHECK(fast(std::ldexp(1.0f, -14)) == "6.10351562e-05");  // half to even
}

TEST_CASE("formatG9: the text of %.9g across every exponent (2^32 bit patterns, stride 1021, plus random ones)") {
    std::size_t differ = 0;
    std::uint32_t first = 0;
    auto check = [&](std::uint32_t u) {
        const float v = fromBits(u);
        if (fast(v) != reference(v) && !differ++) first = u;
    };
    for (std::uint64_t u = 0; u < (1ull << 32); u += 1021) check(std::uint32_t(u));
    std::mt19937 rng(7);
    std::uniform_int_distribution<std::uint32_t> bits;
    for (int i = 0; i < 500000; ++i) check(bits(rng));
    // Every float of two whole binades where the fixed and exponent forms meet (1e-5 .. 1e-4, 1e8 .. 1e9 region).
    for (std::uint32_t u = 0x38d1b717u; u < 0x38d1b717u + (1u << 18); ++u) check(u);
    for (std::uint32_t u = 0x4cbebc20u - (1u << 17); u < 0x4cbebc20u + (1u << 17); ++u) check(u);
    INFO("first differing bit pattern: " << std::hex << first << " (" << reference(fromBits(first)) << " vs "
                                         << fast(fromBits(first)) << ")");
    CHECK(differ == 0);
}
