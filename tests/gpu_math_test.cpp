// The accurate scalar functions of shaders/quat.glsl measured on the device, next to the
// built-ins they replace (reported, not asserted: they are the driver's business).
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <vector>

#include "ops/elementwise.hpp"
#include "support.hpp"
#include "tests/shaders/mathprobe.spv.h"  // quatvk_spv_mathprobe, from tests/shaders/mathprobe.comp

using namespace quatvk;

TEST_CASE("gpu: own atan2 and sincos are accurate to float rounding, built-ins are not trusted", "[gpu][math]") {
    // atan2 over the whole circle at several radii; sincos over [-100, 100].
    std::vector<float> ab;
    const int m = 20000;
    for (int i = 0; i < m; ++i) {
        double phi = -std::numbers::pi + 2 * std::numbers::pi * (i + 0.5) / m;
        double rad = std::pow(10.0, double(i % 7) - 3);  // 1e-3 .. 1e3
        ab.push_back(float(rad * std::sin(phi)));
        ab.push_back(float(rad * std::cos(phi)));
    }
    for (int i = 0; i < m; ++i) {
        ab.push_back(float(-100.0 + 200.0 * i / m));
        ab.push_back(1.0f);
    }
    const std::size_t n = ab.size() / 2;
    std::vector<float> out(6 * n);
    vk::setTestSpirv({quatvk_spv_mathprobe, sizeof quatvk_spv_mathprobe / sizeof(std::uint32_t)});
    ops::ElementwiseCall call{vk::ShaderId::test, {}, {}, n, {}};
    call.streams = {{ab.data(), nullptr, n, 8}, {nullptr, out.data(), n, 24}};
    ops::runElementwise(quatvk::detail::implOf(quatvk_test::gpu()), call);

    double ownAtan = 0, builtinAtan = 0, ownSin = 0, builtinSin = 0, ownSinSmall = 0;
    for (std::size_t i = 0; i < n; ++i) {
        double a = ab[2 * i], b = ab[2 * i + 1];
        double at = std::atan2(a, b);
        ownAtan = std::max(ownAtan, std::fabs(out[6 * i] - at));
        builtinAtan = std::max(builtinAtan, std::fabs(out[6 * i + 1] - at));
        double e = std::max(std::fabs(out[6 * i + 2] - std::sin(a)), std::fabs(out[6 * i + 3] - std::cos(a)));
        ownSin = std::max(ownSin, e);
        if (std::fabs(a) <= 8) ownSinSmall = std::max(ownSinSmall, e);
        builtinSin =
            std::max({builtinSin, std::fabs(out[6 * i + 4] - std::sin(a)), std::fabs(out[6 * i + 5] - std::cos(a))});
    }
    WARN("max abs error on " << quatvk_test::gpu().device().name << ": own atan2 " << ownAtan << ", built-in atan "
                             << builtinAtan << "; own sin/cos " << ownSin << " (|x| <= 8: " << ownSinSmall
                             << "), built-in sin/cos " << builtinSin);
    CHECK(ownAtan <= 4e-7);      // ~1.5 ulp of pi
    CHECK(ownSinSmall <= 2e-7);  // angles of rotations
    CHECK(ownSin <= 1e-6);       // |x| up to 100: the reduction by pi/2 in three parts
}
