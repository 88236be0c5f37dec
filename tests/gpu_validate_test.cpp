// The validation suite on the test device: every GPU operation within tolerance of the CPU reference.
#include <catch2/catch.hpp>

#include "quatvk/validate.hpp"
#include "support.hpp"

TEST_CASE("validate: every GPU operation within tolerance on random and edge-case inputs", "[gpu][validate]") {
    auto rows = quatvk::validate(quatvk_test::gpu(), {2000, 7});
    REQUIRE(rows.size() >= 15);
    for (const auto& r : rows) {
        INFO(r.op << ": max error " << r.maxError << " (tolerance " << r.tolerance << ") at " << r.worst);
        CHECK(r.n > 0);
        CHECK(r.pass);
    }
}
