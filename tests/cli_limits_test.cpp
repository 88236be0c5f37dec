// Sizes are checked before memory is taken: a .npy header claiming a huge
// shape is held against the file's real size and against the memory available; a huge sparse
// file fails at once with "out of memory" (exit 3), never std::bad_alloc after seconds or the
// OOM killer; so does validate --n 10^9.
#include <catch2/catch.hpp>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include "support.hpp"

namespace fs = std::filesystem;
using quatvk_test::readFile;
using quatvk_test::runCli;
using quatvk_test::tempDir;
using quatvk_test::writeFile;

namespace {

/// A .npy v1.0 header for a float64 array of the given shape text, no data.
std::string npyHeader(const std::string& shape) {
    std::string dict = "{'descr': '<f8', 'fortran_order': False, 'shape': " + shape + ", }";
    while ((10 + dict.size() + 1) % 64 != 0) dict += ' ';
    dict += '\n';
    std::string out = "\x93NUMPY\x01";
    out += '\0';
    out += static_cast<char>(dict.size() & 0xff);
    out += static_cast<char>(dict.size() >> 8);
    return out + dict;
}

/// A sparse file: `head`, then zeros up to `size` bytes (no disk space taken). False where the
/// file system refuses that size.
bool sparseFile(const std::string& path, const std::string& head, long long size) {
    writeFile(fs::path(path).parent_path().string(), fs::path(path).filename().string(), head);
    return ::truncate(path.c_str(), size) == 0;
}

struct Timed {
    quatvk_test::CliResult r;
    double seconds;
};

Timed timed(const std::string& args, const std::string& stdinText, const std::string& dir) {
    const auto t0 = std::chrono::steady_clock::now();
    Timed t{runCli(args, stdinText, dir), 0};
    t.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return t;
}

}  // namespace

TEST_CASE("cli limits: a .npy header is checked against the file's real size first", "[cli]") {
    const std::string dir = tempDir("limits_header");
    writeFile(dir, "claim.npy", npyHeader("(1000000000, 4)"));  // says 32 GB, holds none
    auto t = timed("convert --from quat --to matrix --device cpu -i claim.npy -o out.csv", "", dir);
    CHECK(t.r.rc == 2);
    CHECK_THAT(t.r.err, Catch::Contains("claim.npy: truncated .npy file (shape (1000000000, 4) float64 needs "
                                        "32000000000 data bytes, the file has 0)"));
    CHECK(t.seconds < 5);
    CHECK_FALSE(fs::exists(dir + "/out.csv"));
    // A file given as stdin is a file too; through a pipe there is no size to compare, so the
    // memory check decides.
    writeFile(dir, "claim2.npy", npyHeader("(100000000000000, 4)"));
    auto f = timed("convert --from quat --to matrix --device cpu -o out.csv", readFile(dir + "/claim2.npy"), dir);
    CHECK(f.r.rc == 2);
    CHECK_THAT(f.r.err, Catch::Contains("<stdin>: truncated .npy file"));
    const auto t0 = std::chrono::steady_clock::now();
    // (-o -: a whole-input read, which must fit in memory; streamed into a file, the same input
    // fails as truncated at its first chunk, below.)
    const std::string cmd = "cd '" + dir +
                            "' && cat claim2.npy | '" QUATVK_CLI_PATH
                            "' convert --from quat --to matrix --device cpu -o - >/dev/null 2>pipe.err";
    const int status = std::system(cmd.c_str());
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    CHECK((WIFEXITED(status) && WEXITSTATUS(status) == 3));
    CHECK_THAT(readFile(dir + "/pipe.err"),
               Catch::Contains("out of memory: reading <stdin> (shape (100000000000000, 4), float64) needs"));
    CHECK(seconds < 5);
    const std::string streamed = "cd '" + dir +
                                 "' && cat claim2.npy | '" QUATVK_CLI_PATH
                                 "' convert --from quat --to matrix --device cpu -o out.csv 2>pipe2.err";
    const int status2 = std::system(streamed.c_str());
    CHECK((WIFEXITED(status2) && WEXITSTATUS(status2) == 2));
    CHECK_THAT(readFile(dir + "/pipe2.err"), Catch::Contains("<stdin>: truncated .npy file"));
    CHECK_FALSE(fs::exists(dir + "/out.csv"));
    // A v2.0 header that claims 4 GB of header.
    std::string v2 = "\x93NUMPY\x02";
    v2 += std::string("\0\xff\xff\xff\xff", 5);
    writeFile(dir, "v2.npy", v2 + "{}");
    auto h = timed("convert --from quat --to matrix --device cpu -i v2.npy -o out.csv", "", dir);
    CHECK(h.r.rc == 2);
    CHECK_THAT(h.r.err,
               Catch::Contains("v2.npy: the .npy header claims 4294967295 bytes (at most 1048576 are accepted)"));
}

TEST_CASE("cli limits: a huge sparse .npy or CSV fails at once with out of memory (exit 3)", "[cli]") {
    const std::string dir = tempDir("limits_sparse");
    // As many rows as the file system allows in one sparse file, far beyond any machine's memory.
    bool made = false;
    std::string shape;
    for (long long rows : {200000000000ll, 10000000000ll}) {
        shape = "(" + std::to_string(rows) + ", 4)";
        const std::string head = npyHeader(shape);
        if ((made = sparseFile(dir + "/big.npy", head, static_cast<long long>(head.size()) + rows * 32))) break;
    }
    REQUIRE(made);
    // Read whole (the output is stdout, written only after every row was checked): the input must
    // fit in memory, refused before anything is read.
    auto t = timed("convert --from quat --to matrix --device cpu -i big.npy -o -", "", dir);
    CHECK(t.r.rc == 3);
    CHECK_THAT(t.r.err, Catch::Contains("out of memory: reading big.npy (shape " + shape + ", float64) needs") &&
                            Catch::Contains("are available"));
    CHECK(t.seconds < 5);
    CHECK(t.r.out.empty());
    // Streamed into a file: memory is taken a chunk at a time, so the size is no obstacle; the
    // first chunk's zero rows are the error.
    auto s = timed("convert --from quat --to matrix --device cpu -i big.npy -o out.csv", "", dir);
    CHECK(s.r.rc == 2);
    CHECK_THAT(s.r.err, Catch::Contains("big.npy:row 1: quaternion (x,y,z,w) has zero or non-finite norm"));
    CHECK(s.seconds < 5);
    CHECK_FALSE(fs::exists(dir + "/out.csv"));
    fs::remove(dir + "/big.npy");

    REQUIRE(sparseFile(dir + "/big.csv", "0,0,0,1\n", 1ll << 40));  // 1 TiB of "CSV"
    auto c = timed("convert --from quat --to matrix --device cpu -i big.csv -o -", "", dir);
    CHECK(c.r.rc == 3);
    CHECK_THAT(c.r.err, Catch::Contains("out of memory: reading big.csv (1048576.0 MiB of CSV text) needs 2048.0 GiB"));
    CHECK(c.seconds < 5);
    // Streamed: line 2 (NUL bytes, no newline) is refused once it passes 64 MiB.
    auto l = timed("convert --from quat --to matrix --device cpu -i big.csv -o out.csv", "", dir);
    CHECK(l.r.rc == 2);
    CHECK_THAT(l.r.err, Catch::Contains("big.csv:2: line longer than 64 MiB"));
    CHECK(l.seconds < 10);
    CHECK_FALSE(fs::exists(dir + "/out.csv"));
    fs::remove(dir + "/big.csv");
}

TEST_CASE("cli limits: validate --n 10^9 fails at once with out of memory (exit 3)", "[cli]") {
    auto t = timed("validate --n 1000000000", "", "");
    CHECK(t.r.rc == 3);
    CHECK_THAT(t.r.err, Catch::Contains("out of memory: validate --n 1000000000 (about 2 KiB per item) needs") &&
                            Catch::Contains("use a smaller --n"));
    CHECK(t.seconds < 5);
    auto huge = timed("validate --n 9000000000000000000", "", "");
    CHECK(huge.r.rc == 3);
}
