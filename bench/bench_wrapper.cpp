// bench_convert / bench_slerp / bench_align: thin wrappers over `quatvk bench` (bench_lib) for one
// group of operations. QUATVK_BENCH_OPS (a compile definition) lists them.
//   bench_NAME [out.json] [--quick]
// The JSON goes through the tool's one output writer (host/cli/io/output.hpp), opened before the run.
#include <cstdio>
#include <cstring>
#include <exception>
#include <sstream>

#include "bench_lib.hpp"
#include "io/output.hpp"

int main(int argc, char** argv) {
    quatvk::cli::initProcess();
    quatvk::bench::Options o;
    std::string json = QUATVK_BENCH_NAME ".json";
    for (int i = 1; i < argc; ++i) {
        if (std::strcmp(argv[i], "--quick") == 0) o.quick = true;
        else json = argv[i];
    }
    std::stringstream ops(QUATVK_BENCH_OPS);
    for (std::string op; std::getline(ops, op, ',');) o.ops.push_back(op);
    o.fixedCosts = false;
    try {
        quatvk::cli::OutputFile out(json);  // a destination that cannot be written fails before the run
        auto rep = quatvk::bench::run(o);
        std::fflush(stdout);
        out.write(quatvk::bench::toJson(rep).dump(2) + "\n");
        out.commit();
        std::printf("wrote %s\n", out.name().c_str());
    } catch (const quatvk::cli::SystemError& e) {
        std::fprintf(stderr, "%s: %s\n", argv[0], e.what());
        return 3;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "%s: %s\n", argv[0], e.what());
        return 1;
    }
    return 0;
}
