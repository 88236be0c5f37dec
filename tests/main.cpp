#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>

#include "support.hpp"

int main(int argc, char** argv) {
    int rc = Catch::Session().run(argc, argv);
    return quatvk_test::finish(rc);
}
