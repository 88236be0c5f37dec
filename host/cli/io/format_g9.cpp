// See format_g9.hpp.
#include "format_g9.hpp"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace quatvk::cli {
namespace {

constexpr bool kLongDoubleFast = std::numeric_limits<long double>::digits >= 64;

/// 10^0 .. 10^27, exact in a 64-bit mantissa (5^27 < 2^63).
struct Pow10 {
    long double v[28];
    constexpr Pow10() : v{} {
        long double p = 1;
        for (int i = 0; i < 28; ++i) {
            v[i] = p;
            p *= 10;
        }
    }
};
constexpr Pow10 kPow10;
constexpr double kPow10d[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

/// "00" "01" ... "99".
struct DigitPairs {
    char v[200];
    constexpr DigitPairs() : v{} {
        for (int i = 0; i < 100; ++i) {
            v[2 * i] = static_cast<char>('0' + i / 10);
            v[2 * i + 1] = static_cast<char>('0' + i % 10);
        }
    }
};
constexpr DigitPairs kDigitPairsTable;
constexpr const char* kDigitPairs = kDigitPairsTable.v;

char* slow(char* p, float v) {
    return std::to_chars(p, p + 32, static_cast<double>(v), std::chars_format::general, 9).ptr;
}

/// a * 10^s (s >= 0) or a / 10^-s, one rounding.
long double scale(long double a, int s) { return s >= 0 ? a * kPow10.v[s] : a / kPow10.v[-s]; }

/// The 9 significant digits of a (> 0, normal) at decimal exponent k: a * 10^(8-k) rounded to an
/// integer in [1e8, 1e9]. Returns 1 on success, 0 if the scaled value is 1e9 or more (k is one too
/// low), -1 if it cannot be decided here (a tie or a near-tie, 10^(8-k) not exact, or k too high).
int digitsAt(double a, int k, std::uint32_t& n) {
    const int s = 8 - k;
    if (s >= 0 && s <= 12) {
        // 10^s = 5^s 2^s with 5^12 < 2^28: a 24-bit mantissa times it fits the 53 bits of a
        // double, so the product is exact, and so are its whole part and fraction.
        const double x = a * kPow10d[s];
        if (x >= 1e9) return 0;
        if (x < 1e8) return -1;
        const auto whole = static_cast<std::uint32_t>(x);
        const double frac = x - static_cast<double>(whole);
        if (frac == 0.5) return -1;
        n = whole + (frac > 0.5 ? 1u : 0u);
        return 1;
    }
    if (!kLongDoubleFast || s > 27 || s < -27) return -1;
    // One rounding in a 64-bit mantissa: within 2^-34 of the exact value (x < 2^30).
    const long double x = scale(static_cast<long double>(a), s);
    if (x >= 1e9L) return 0;
    if (x < 1e8L) return -1;
    const auto whole = static_cast<std::uint32_t>(static_cast<double>(x) - 0.5);  // floor(x) or one below
    long double off = (x - static_cast<long double>(whole)) - 0.5L;               // exact
    std::uint32_t w = whole;
    if (off >= 0.5L) {  // the double rounding of x went up past a whole number
        ++w;
        off -= 1.0L;
    }
    constexpr long double kMargin = 1.0L / (1 << 28);
    if (off < kMargin && off > -kMargin) return -1;
    n = w + (off > 0 ? 1u : 0u);
    return 1;
}

}  // namespace

char* formatG9(char* p, float v) {
    std::uint32_t bits;
    std::memcpy(&bits, &v, 4);
    const int biased = static_cast<int>((bits >> 23) & 0xffu);
    if (biased == 0xff) return slow(p, v);  // NaN, infinity
    if ((bits & 0x7fffffffu) == 0) {
        if (bits >> 31) *p++ = '-';
        *p++ = '0';
        return p;
    }
    if (biased == 0) return slow(p, v);  // subnormal
    // Decimal exponent k with 10^k <= |v| < 10^(k+1): floor(e log10 2) from the binary exponent e
    // (78913 / 2^18 is log10 2 to 1e-7: exact for |e| < 1000; 2^e <= |v|, so it is k or k - 1).
    const double a = std::fabs(static_cast<double>(v));
    int k = ((biased - 127) * 78913) >> 18;
    std::uint32_t n = 0;
    int r = digitsAt(a, k, n);
    if (r == 0) r = digitsAt(a, ++k, n);  // the estimate is never above the true k
    if (r != 1) return slow(p, v);
    if (n == 1000000000u) {
        n = 100000000u;
        ++k;
    }
    // n has 9 digits (1e8 <= n < 1e9): one, then four pairs from a table (half the divisions of a
    // digit-by-digit loop; formatting is ~40 % of a CSV -> CSV conversion's CPU time).
    char d[9];
    const std::uint32_t hi = n / 10000, lo = n % 10000, h4 = hi % 10000;
    d[0] = static_cast<char>('0' + hi / 10000);
    std::memcpy(d + 1, kDigitPairs + 2 * (h4 / 100), 2);
    std::memcpy(d + 3, kDigitPairs + 2 * (h4 % 100), 2);
    std::memcpy(d + 5, kDigitPairs + 2 * (lo / 100), 2);
    std::memcpy(d + 7, kDigitPairs + 2 * (lo % 100), 2);
    int last = 8;  // last significant digit (trailing zeros are dropped, as %g does)
    while (last > 0 && d[last] == '0') --last;
    if (v < 0) *p++ = '-';
    if (k >= -4 && k < 9) {
        if (k >= 0) {
            std::memcpy(p, d, static_cast<std::size_t>(k) + 1);
            p += k + 1;
            if (last > k) {
                *p++ = '.';
                std::memcpy(p, d + k + 1, static_cast<std::size_t>(last - k));
                p += last - k;
            }
        } else {
            *p++ = '0';
            *p++ = '.';
            for (int i = 0; i < -k - 1; ++i) *p++ = '0';
            std::memcpy(p, d, static_cast<std::size_t>(last) + 1);
            p += last + 1;
        }
        return p;
    }
    *p++ = d[0];
    if (last > 0) {
        *p++ = '.';
        std::memcpy(p, d + 1, static_cast<std::size_t>(last));
        p += last;
    }
    *p++ = 'e';
    *p++ = k < 0 ? '-' : '+';
    const int ek = k < 0 ? -k : k;
    if (ek >= 100) *p++ = static_cast<char>('0' + ek / 100);
    *p++ = static_cast<char>('0' + ek / 10 % 10);
    *p++ = static_cast<char>('0' + ek % 10);
    return p;
}

}  // namespace quatvk::cli
