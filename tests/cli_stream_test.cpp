// Reading and writing tables chunk after chunk: TableReader gives the same
// rows, line numbers and messages as readTable whatever the chunk size; `quatvk convert` streamed
// in small chunks (QUATVK_CHUNK_ROWS) writes the same bytes as one pass, and a bad row in a later
// chunk leaves nothing at the target.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <random>
#include <span>
#include <string>
#include <tuple>
#include <vector>

#include <sys/stat.h>

#include "io/table.hpp"
#include "support.hpp"

namespace fs = std::filesystem;
using namespace quatvk::cli;
using quatvk_test::readFile;
using quatvk_test::runCli;
using quatvk_test::runCliEnv;
using quatvk_test::tempDir;
using quatvk_test::writeFile;

namespace {

ReadSpec spec(std::vector<std::size_t> cols, bool allowEmpty = false) {
    ReadSpec s;
    s.cols = std::move(cols);
    s.allowEmpty = allowEmpty;
    s.what = "things";
    return s;
}

/// All chunks of `path` read `chunk` rows at a time, joined; checks firstRow of every chunk.
Table readChunks(const std::string& path, const ReadSpec& s, std::size_t chunk, std::size_t* chunks = nullptr) {
    TableReader rd(path, s);
    Table all, c;
    std::size_t n = 0;
    while (rd.next(c, chunk)) {
        CHECK(c.rows <= chunk);
        CHECK(c.firstRow == all.rows);
        CHECK(c.lines.size() == c.rows);
        CHECK(c.values.size() + c.f32.size() == c.rows * c.cols);  // one of the two holds the values
        all.source = c.source;
        all.format = c.format;
        all.cols = c.cols;
        all.values.insert(all.values.end(), c.values.begin(), c.values.end());
        all.lines.insert(all.lines.end(), c.lines.begin(), c.lines.end());
        all.rows += c.rows;
        ++n;
    }
    CHECK(c.rows == 0);
    if (chunks) *chunks = n;
    return all;
}

std::string randomQuatCsv(std::size_t n, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> g;
    std::string s = "# random rotations\nx,y,z,w\n";
    char buf[160];
    for (std::size_t i = 0; i < n; ++i) {
        std::snprintf(buf, sizeof buf, "%.9g,%.9g,%.9g,%.9g\n", g(rng), g(rng), g(rng), g(rng));
        s += buf;
        if (i % 37 == 5) s += "\n# a comment between rows\n";
    }
    return s;
}

}  // namespace

TEST_CASE("table reader: chunks of any size give the rows, lines and values of one pass", "[cli]") {
    const std::string dir = tempDir("stream_reader");
    const std::string csv =
        "\xEF\xBB\xBFx,y,z\n# comment\n1,2,3\n\n4 5 6\n7,8,9\n10,11,12\n# end\n13,14,15\n16,17,18\n19,20,21";
    const std::string path = writeFile(dir, "p.csv", csv);
    const Table one = parseCsv(csv, path, spec({3}));
    REQUIRE(one.rows == 7);
    for (std::size_t chunk : {1u, 2u, 3u, 7u, 100u}) {
        std::size_t chunks = 0;
        const Table t = readChunks(path, spec({3}), chunk, &chunks);
        CHECK(chunks == (7 + chunk - 1) / chunk);
        CHECK(t.rows == one.rows);
        CHECK(t.cols == 3);
        CHECK(t.values == one.values);
        CHECK(t.lines == one.lines);
    }
    // .npy float64 and float32, several chunks; row numbers count over the whole file.
    std::vector<double> d(11 * 4);
    for (std::size_t i = 0; i < d.size(); ++i) d[i] = 0.25 * double(i) - 3;
    std::vector<float> f(d.begin(), d.end());
    writeTable(dir + "/d.npy", 11, 4, d);
    writeTable(dir + "/f.npy", 11, 4, f);
    for (const char* name : {"/d.npy", "/f.npy"}) {
        TableReader probe(dir + name, spec({4}));
        CHECK(probe.totalRows() == std::optional<std::size_t>(11));
        const Table t = readChunks(dir + name, spec({4}), 3);
        CHECK(t.rows == 11);
        CHECK(t.values == d);
        CHECK(t.lines.back() == 11);
    }
    // An empty input: "no rows" at the end unless allowed.
    writeFile(dir, "empty.csv", "# nothing\n");
    CHECK_THROWS_WITH(readChunks(dir + "/empty.csv", spec({3}), 2), Catch::Contains("empty.csv: no rows"));
    CHECK(readChunks(dir + "/empty.csv", spec({3}, true), 2).rows == 0);
}

TEST_CASE("table reader: a bad row in a later chunk names its line and column", "[cli]") {
    const std::string dir = tempDir("stream_reader_bad");
    std::string csv;
    for (int i = 0; i < 9; ++i) csv += "1,2,3\n";
    writeFile(dir, "text.csv", csv + "4,abc,6\n");
    writeFile(dir, "cols.csv", csv + "4,5\n");
    writeFile(dir, "nan.csv", csv + "4,5,nan\n");
    CHECK_THROWS_WITH(readChunks(dir + "/text.csv", spec({3}), 4),
                      Catch::Contains("text.csv:10:2: not a number: 'abc'"));
    CHECK_THROWS_WITH(readChunks(dir + "/cols.csv", spec({3}), 4),
                      Catch::Contains("cols.csv:10: expected 3 columns for things (as in line 1), got 2"));
    CHECK_THROWS_WITH(readChunks(dir + "/nan.csv", spec({3}), 4),
                      Catch::Contains("nan.csv:10:3: non-finite value 'nan'"));
    // .npy: the row counts over the whole file, not the chunk.
    std::vector<double> d(10 * 3, 0.5);
    d[8 * 3 + 1] = std::nan("");
    writeTable(dir + "/nan.npy", 10, 3, d);
    CHECK_THROWS_WITH(readChunks(dir + "/nan.npy", spec({3}), 4),
                      Catch::Contains("nan.npy:row 9, column 2: non-finite value"));
    // A truncated .npy is found before any row is read (the file's size against its header).
    const std::string npy = readFile(dir + "/nan.npy");
    writeFile(dir, "short.npy", npy.substr(0, npy.size() - 5));
    CHECK_THROWS_WITH(readChunks(dir + "/short.npy", spec({3}), 4), Catch::Contains("short.npy: truncated .npy file"));
}

TEST_CASE("cli stream: convert in small chunks writes the bytes of one pass", "[cli][gpu]") {
    const std::string dir = tempDir("stream_convert");
    writeFile(dir, "q.csv", randomQuatCsv(1000, 7));
    struct Case {
        std::string from, to, in, out, extra;
    };
    const Case cases[] = {
        {"quat", "matrix", "q.csv", "m.csv", ""},
        {"quat", "matrix", "q.csv", "m.npy", ""},  // CSV in, .npy out: one pass (rows unknown before the end)
        {"quat", "euler", "q.csv", "e.csv", "--seq ZYX --degrees"},
        {"quat", "quat", "q.csv", "q.npy", ""},
    };
    for (const auto& c : cases) {
        for (const char* device : {"", "--device cpu"}) {
            INFO(c.from << " -> " << c.to << " " << c.out << " " << device);
            const std::string args = "convert --from " + c.from + " --to " + c.to + " " + c.extra + " " + device +
                                     " --check -i '" + dir + "/" + c.in + "' -o '" + dir + "/";
            auto one = runCli(args + "one_" + c.out + "'");
            REQUIRE(one.rc == 0);
            auto many = runCliEnv("QUATVK_CHUNK_ROWS=7", args + "many_" + c.out + "'");
            REQUIRE(many.rc == 0);
            CHECK(readFile(dir + "/one_" + c.out) == readFile(dir + "/many_" + c.out));
            CHECK(one.err == many.err);  // the same --check line (worst error and its row)
        }
    }
    // .npy in (float32, several chunks) -> .npy and CSV out.
    auto mk = runCli("convert --from quat --to quat -i '" + dir + "/q.csv' -o '" + dir + "/q.npy'");
    REQUIRE(mk.rc == 0);
    for (const char* out : {"mq.npy", "mq.csv"}) {
        const std::string args = "convert --from quat --to matrix -i '" + dir + "/q.npy' -o '" + dir + "/";
        REQUIRE(runCli(args + "one_" + out + "'").rc == 0);
        REQUIRE(runCliEnv("QUATVK_CHUNK_ROWS=13", args + "many_" + out + "'").rc == 0);
        CHECK(readFile(dir + "/one_" + std::string(out)) == readFile(dir + "/many_" + std::string(out)));
    }
    // The gimbal-lock warning names the row in the whole file, also from a later chunk.
    std::string eul;
    for (int i = 0; i < 20; ++i) eul += "0.1 0.2 0.3\n";
    eul += "0.3 1.5707963267948966 0.2\n";
    writeFile(dir, "e.csv", eul);
    auto g = runCliEnv("QUATVK_CHUNK_ROWS=6", "convert --from euler --to euler --seq xyz --device cpu -i '" + dir +
                                                  "/e.csv' -o '" + dir + "/g.csv'");
    REQUIRE(g.rc == 0);
    CHECK_THAT(g.err, Catch::Contains("1 row(s) at gimbal lock") && Catch::Contains("e.csv:21"));
}

TEST_CASE("cli stream: a bad row in a later chunk leaves nothing at the target", "[cli][gpu]") {
    const std::string dir = tempDir("stream_bad");
    std::string csv = randomQuatCsv(100, 3);
    const std::size_t lines = static_cast<std::size_t>(std::count(csv.begin(), csv.end(), '\n'));
    csv += "0 0 0 1\n0 0 abc 1\n";
    writeFile(dir, "bad.csv", csv);
    writeFile(dir, "zero.csv", randomQuatCsv(50, 4) + "0 0 0 0\n");
    const std::string zeroText = readFile(dir + "/zero.csv");
    const std::string zeroLine = std::to_string(std::count(zeroText.begin(), zeroText.end(), '\n'));
    writeFile(dir, "old.csv", "keep me\n");
    struct Case {
        std::string in, out, message;
    };
    const Case cases[] = {
        {"bad.csv", "new.csv", "bad.csv:" + std::to_string(lines + 2) + ":3: not a number: 'abc'"},
        {"bad.csv", "old.csv", "bad.csv:" + std::to_string(lines + 2) + ":3: not a number: 'abc'"},
        {"zero.csv", "new.csv", "zero.csv:" + zeroLine + ": quaternion (x,y,z,w) has zero or non-finite norm"},
    };
    for (const auto& c : cases) {
        for (const char* device : {"", "--device cpu"}) {
            INFO(c.in << " -> " << c.out << " " << device);
            auto r =
                runCliEnv("QUATVK_CHUNK_ROWS=8", "convert --from quat --to matrix " + std::string(device) + " -i '" +
                                                     dir + "/" + c.in + "' -o '" + dir + "/" + c.out + "'");
            CHECK(r.rc == 2);
            CHECK_THAT(r.err, Catch::Contains(c.message));
            CHECK_FALSE(fs::exists(dir + "/new.csv"));
            CHECK(readFile(dir + "/old.csv") == "keep me\n");
            std::size_t files = 0;
            for (const auto& e : fs::directory_iterator(dir)) {
                (void)e;
                ++files;
            }
            CHECK(files == 3);  // bad.csv, zero.csv, old.csv (runCliEnv keeps its .stdin, .stdout elsewhere)
        }
    }
}

TEST_CASE("cli stream: compose and rotate in small chunks write the bytes of one pass", "[cli][gpu]") {
    const std::string dir = tempDir("stream_pairs");
    writeFile(dir, "a.csv", randomQuatCsv(60, 11));
    writeFile(dir, "b.csv", randomQuatCsv(60, 12));
    writeFile(dir, "one.csv", "0.1 0.2 0.3 0.9\n");
    std::string pts;
    for (int i = 0; i < 60; ++i) pts += std::to_string(i) + " " + std::to_string(0.5 * i) + " -1\n";
    writeFile(dir, "p.csv", pts);
    REQUIRE(runCli("convert --from quat --to quat -i '" + dir + "/a.csv' -o '" + dir + "/a.npy'").rc == 0);
    REQUIRE(runCli("convert --from quat --to quat -i '" + dir + "/b.csv' -o '" + dir + "/b.npy'").rc == 0);
    const std::string d = "'" + dir + "/";
    const std::string cases[] = {
        "compose -a " + d + "a.csv' -b " + d + "b.csv' --check",
        "compose -a " + d + "one.csv' -b " + d + "b.csv' --check",
        "compose -a " + d + "a.csv' -b " + d + "one.csv' --check",
        "compose -a " + d + "a.npy' -b " + d + "b.npy' --check",
        "rotate --quat " + d + "a.csv' --points " + d + "p.csv' --check",
        "rotate --quat " + d + "one.csv' --points " + d + "p.csv' --check",
    };
    int k = 0;
    for (const auto& c : cases) {
        for (const char* ext : {".csv", ".npy"}) {
            for (const char* device : {"", " --device cpu"}) {
                INFO(c << ext << device);
                const std::string out = dir + "/out" + std::to_string(k++);
                auto one = runCli(c + device + " -o '" + out + "_one" + ext + "'");
                REQUIRE(one.rc == 0);
                auto many = runCliEnv("QUATVK_CHUNK_ROWS=7", c + device + " -o '" + out + "_many" + ext + "'");
                REQUIRE(many.rc == 0);
                CHECK(readFile(out + "_one" + ext) == readFile(out + "_many" + ext));
                CHECK(one.err == many.err);
            }
        }
    }
    // Row counts that do not pair up: found in a later chunk, named with the totals; nothing written.
    writeFile(dir, "b61.csv", randomQuatCsv(61, 13));
    auto m = runCliEnv("QUATVK_CHUNK_ROWS=7", "compose -a " + d + "a.csv' -b " + d + "b61.csv' -o " + d + "m.csv'");
    CHECK(m.rc == 2);
    CHECK_THAT(m.err, Catch::Contains("a.csv has 60 rows and " + dir + "/b61.csv has 61; they must match"));
    auto r =
        runCliEnv("QUATVK_CHUNK_ROWS=7", "rotate --quat " + d + "b61.csv' --points " + d + "p.csv' -o " + d + "m.csv'");
    CHECK(r.rc == 2);
    CHECK_THAT(r.err, Catch::Contains("b61.csv has 61 rows and " + dir +
                                      "/p.csv has 60; give one quaternion, or one per point"));
    auto r1 =
        runCliEnv("QUATVK_CHUNK_ROWS=7", "rotate --quat " + d + "a.csv' --points " + d + "one.csv' -o " + d + "m.csv'");
    CHECK(r1.rc == 2);  // one point is not broadcast over many quaternions (one.csv has 4 columns anyway)
    CHECK_FALSE(fs::exists(dir + "/m.csv"));
}

TEST_CASE("cli stream: slerp --pairs in small chunks writes the bytes of one pass", "[cli][gpu]") {
    const std::string dir = tempDir("stream_slerp");
    std::string pairs;
    for (int i = 0; i < 50; ++i) {
        const double a = 0.05 * i;
        pairs += "0 0 " + std::to_string(std::sin(a)) + " " + std::to_string(std::cos(a)) + " " +
                 std::to_string(std::sin(2 * a)) + " 0 0 " + std::to_string(std::cos(2 * a)) + " " +
                 std::to_string(0.02 * i) + "\n";
    }
    writeFile(dir, "pairs.csv", pairs);
    for (const char* ext : {".csv", ".npy"}) {
        for (const char* extra : {"", " --nlerp", " --device cpu"}) {
            INFO(ext << extra);
            const std::string c =
                "slerp --pairs '" + dir + "/pairs.csv' --check" + std::string(extra) + " -o '" + dir + "/out";
            auto one = runCli(c + "_one" + ext + "'");
            REQUIRE(one.rc == 0);
            auto many = runCliEnv("QUATVK_CHUNK_ROWS=6", c + "_many" + ext + "'");
            REQUIRE(many.rc == 0);
            CHECK(readFile(dir + "/out_one" + ext) == readFile(dir + "/out_many" + ext));
            CHECK(one.err == many.err);
        }
    }
    writeFile(dir, "bad.csv", pairs + "0 0 0 0 0 0 0 1 0.5\n");
    auto b = runCliEnv("QUATVK_CHUNK_ROWS=6", "slerp --pairs '" + dir + "/bad.csv' -o '" + dir + "/bad_out.csv'");
    CHECK(b.rc == 2);
    CHECK_THAT(b.err, Catch::Contains("bad.csv:51:1: quaternion q0"));
    CHECK_FALSE(fs::exists(dir + "/bad_out.csv"));
}

TEST_CASE("cli stream: a FIFO target is written in one pass, so a bad later row sends it nothing", "[cli]") {
    const std::string dir = tempDir("stream_fifo");
    std::string csv = randomQuatCsv(40, 5);
    writeFile(dir, "good.csv", csv);
    writeFile(dir, "bad.csv", csv + "0 0 x 1\n");
    for (const char* in : {"bad.csv", "good.csv"}) {
        INFO(in);
        // The shell opens both ends before anything runs (fd 3 read-write never blocks, then fd 4
        // read-only finds that writer), so no open can wait for a writer that came and went
        // (quatvk never opens f on bad input); cat reads fd 4, and sees EOF once fd 3 closes.
        const std::string cmd = "cd '" + dir +
                                "' && rm -f f got && mkfifo f && { exec 3<> f 4< f; "
                                "cat <&4 3>&- 4<&- > got & pid=$!; exec 4<&-; QUATVK_CHUNK_ROWS=7 '" QUATVK_CLI_PATH
                                "' convert --from quat --to matrix --device cpu -i " +
                                std::string(in) + " -o f 2>err 3>&-; echo $? > rc; exec 3>&-; wait $pid; }";
        REQUIRE(std::system(cmd.c_str()) == 0);
        const std::string got = readFile(dir + "/got");
        if (std::string(in) == "bad.csv") {
            CHECK(readFile(dir + "/rc") == "2\n");
            CHECK_THAT(readFile(dir + "/err"), Catch::Contains("bad.csv:") && Catch::Contains(": not a number: 'x'"));
            CHECK(got.empty());
        } else {
            CHECK(readFile(dir + "/rc") == "0\n");
            CHECK(std::count(got.begin(), got.end(), '\n') == 40);
        }
    }
}

TEST_CASE("table writer: CSV text is printf's %.9g, also when formatted on several threads", "[cli]") {
    const std::string dir = tempDir("stream_writer");
    std::mt19937 rng(21);
    std::uniform_real_distribution<float> u(-1, 1);
    const std::size_t rows = 70000, cols = 9;  // several pieces of 16384 rows: the threaded path
    std::vector<float> v(rows * cols);
    for (std::size_t i = 0; i < v.size(); ++i)
        v[i] = i % 97 == 0 ? 0.0f : i % 89 == 0 ? 1e-30f * u(rng) : u(rng) * (i % 7 == 0 ? 1e6f : 1.0f);
    std::string want;
    char buf[64];
    for (std::size_t r = 0; r < rows; ++r)
        for (std::size_t c = 0; c < cols; ++c) {
            std::snprintf(buf, sizeof buf, "%.9g", double(v[r * cols + c]));
            want += buf;
            want += c + 1 == cols ? '\n' : ',';
        }
    writeTable(dir + "/w.csv", rows, cols, v);
    CHECK(readFile(dir + "/w.csv") == want);
    // The streaming writer, in uneven pieces, gives the same bytes; .npy holds the floats as they are.
    TableWriter w(dir + "/s.csv", cols, std::nullopt);
    TableWriter n(dir + "/s.npy", cols, rows);
    for (std::size_t r0 = 0; r0 < rows;) {
        const std::size_t k = std::min<std::size_t>(rows - r0, r0 % 3 == 0 ? 40000 : 1234);
        w.append(std::span<const float>(v).subspan(r0 * cols, k * cols));
        n.append(std::span<const float>(v).subspan(r0 * cols, k * cols));
        r0 += k;
    }
    CHECK_FALSE(fs::exists(dir + "/s.csv"));  // nothing visible before commit
    w.commit();
    n.commit();
    CHECK(readFile(dir + "/s.csv") == want);
    const Table t = readTable(dir + "/s.npy", spec({cols}));
    REQUIRE(t.rows == rows);
    for (std::size_t i = 0; i < v.size(); ++i)
        if (t.values[i] != double(v[i])) FAIL("value " << i << " differs");
    // A .npy writer refuses a row count other than the one announced.
    TableWriter bad(dir + "/bad.npy", cols, rows + 1);
    bad.append(v);
    CHECK_THROWS(bad.commit());
}

TEST_CASE("table reader: CSV parsed on several threads gives the rows, lines and messages of one thread", "[cli]") {
    const std::string dir = tempDir("stream_parallel");
    const std::string csv = randomQuatCsv(100000, 9);  // comments and blank lines every 37 rows
    const std::string path = writeFile(dir, "q.csv", csv);
    const Table one = parseCsv(csv, path, spec({4}));
    REQUIRE(one.rows == 100000);
    for (std::size_t chunk : {std::size_t(1) << 18, std::size_t(40000), std::size_t(16385), std::size_t(1000)}) {
        INFO(chunk);
        const Table t = readChunks(path, spec({4}), chunk);
        CHECK(t.rows == one.rows);
        CHECK(t.values == one.values);
        CHECK(t.lines == one.lines);
    }
    // Bad lines far into the file: the first one in file order is named, whatever the pieces.
    std::string bad = csv;
    const std::size_t at1 = bad.find('\n', bad.size() / 2) + 1;  // start of a line in the middle
    bad.insert(at1, "1,2,3,oops\n");
    const std::size_t line1 = static_cast<std::size_t>(std::count(bad.begin(), bad.begin() + at1, '\n')) + 1;
    bad += "1,2,3\n";  // a later error of another kind must not win
    writeFile(dir, "bad.csv", bad);
    for (std::size_t chunk : {std::size_t(1) << 18, std::size_t(30000)})
        CHECK_THROWS_WITH(readChunks(dir + "/bad.csv", spec({4}), chunk),
                          Catch::Equals(dir + "/bad.csv:" + std::to_string(line1) + ":4: not a number: 'oops'"));
}

TEST_CASE("table reader: float32 .npy inputs as Table::f32 (ReadSpec::float32), the same rows and messages", "[cli]") {
    const std::string dir = tempDir("stream_reader_f32");
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(-2.0f, 2.0f);
    std::vector<float> v(1000 * 4);
    for (auto& x : v) x = u(rng);
    writeTable(dir + "/q.npy", 1000, 4, std::span<const float>(v));
    ReadSpec s = spec({4});
    s.float32 = true;
    for (std::size_t chunk : {std::size_t(1), std::size_t(7), std::size_t(256), std::size_t(5000)}) {
        TableReader rd(dir + "/q.npy", s);
        Table c;
        std::vector<float> all;
        while (rd.next(c, chunk)) {
            CHECK(c.values.empty());
            REQUIRE(c.f32.size() == c.rows * 4);
            CHECK(c.lines.size() == c.rows);
            CHECK(c.at(c.rows - 1, 3) == double(c.f32.back()));
            CHECK(c.where(c.rows - 1) == dir + "/q.npy:row " + std::to_string(c.firstRow + c.rows));
            all.insert(all.end(), c.f32.begin(), c.f32.end());
        }
        CHECK(all == v);  // bit for bit: no conversion on the way
    }
    // The same non-finite message as the float64 path, row and column over the whole file.
    std::vector<float> bad = v;
    bad[777 * 4 + 2] = std::numeric_limits<float>::infinity();
    writeTable(dir + "/bad.npy", 1000, 4, std::span<const float>(bad));
    CHECK_THROWS_WITH(readChunks(dir + "/bad.npy", s, 100),
                      Catch::Contains("bad.npy:row 778, column 3: non-finite value inf"));
    // float64 files still fill values (converted once, as always).
    std::vector<double> d(v.begin(), v.end());
    writeTable(dir + "/d.npy", 1000, 4, std::span<const double>(d));
    const Table t = readChunks(dir + "/d.npy", s, 300);
    CHECK(t.values == d);
    // A header whose length puts the data at an odd offset: the values are copied, not misread.
    std::string npy = readFile(dir + "/q.npy");
    const std::size_t headerLen =
        std::size_t(static_cast<unsigned char>(npy[8])) | (std::size_t(static_cast<unsigned char>(npy[9])) << 8);
    std::string odd = npy.substr(0, 10) + npy.substr(10, headerLen - 1) + " \n" + npy.substr(10 + headerLen);
    odd[8] = static_cast<char>((headerLen + 1) & 0xff);
    odd[9] = static_cast<char>((headerLen + 1) >> 8);
    writeFile(dir, "odd.npy", odd);
    TableReader rd(dir + "/odd.npy", s);
    Table c;
    REQUIRE(rd.next(c, 5000));
    CHECK(std::vector<float>(c.f32.begin(), c.f32.end()) == v);
}

TEST_CASE("cli convert: a float32 .npy read from a FIFO (not a regular file), and one with bytes after its data",
          "[cli][gpu]") {
    const std::string dir = tempDir("stream_f32_pipe");
    std::vector<float> q(3000 * 4, 0.5f);
    writeTable(dir + "/q.npy", 3000, 4, std::span<const float>(q));
    writeFile(dir, "trail.npy", readFile(dir + "/q.npy") + "x");
    for (const char* chunk : {"64", "100000"}) {
        for (const char* in : {"q", "trail"}) {
            const std::string fifo = dir + "/" + in + ".fifo", out = dir + "/" + in + ".out.npy";
            fs::remove(fifo);
            REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
            // The writer is started in the background; quatvk opens the FIFO before anything can fail.
            auto r = runCliEnv("(cat '" + dir + "/" + in + ".npy' > '" + fifo + "' &) && QUATVK_CHUNK_ROWS=" + chunk,
                               "convert --from quat --to matrix -i '" + fifo + "' -o '" + out + "'");
            if (std::string(in) == "q") {
                CHECK(r.rc == 0);
                const Table m = readTable(out, spec({9}));
                CHECK(m.rows == 3000);
                CHECK(std::abs(m.at(2999, 0)) < 1e-6);  // 120 degrees about (1,1,1)/sqrt(3): R[0][0] = 0
            } else {
                CHECK(r.rc != 0);
                CHECK_THAT(r.err, Catch::Contains("unexpected bytes after the array data"));
                CHECK(!fs::exists(out));
            }
        }
    }
}

// ---- CSV straight to float32, and parsing / formatting on several threads ----------------------------

namespace {

/// Sets the CSV thread count for the scope (setCsvThreadsForTesting), back to the default after.
struct CsvThreads {
    explicit CsvThreads(std::size_t n) { setCsvThreadsForTesting(n); }
    ~CsvThreads() { setCsvThreadsForTesting(0); }
};

/// All chunks of a float32 reader joined: the values (from Table::f32) and the line numbers.
std::pair<std::vector<float>, std::vector<std::size_t>> readF32(const std::string& path, std::size_t chunk,
                                                                std::vector<std::size_t> cols = {4}) {
    ReadSpec s = spec(std::move(cols));
    s.float32 = true;
    TableReader rd(path, s);
    Table c;
    std::vector<float> v;
    std::vector<std::size_t> lines;
    while (rd.next(c, chunk)) {
        CHECK(c.values.empty());
        REQUIRE(c.f32.size() == c.rows * c.cols);
        v.insert(v.end(), c.f32.begin(), c.f32.end());
        lines.insert(lines.end(), c.lines.begin(), c.lines.end());
    }
    return {v, lines};
}

/// n lines "i,-0.5,i/8,1e-3" (quick to make), a comment or blank line now and then.
std::string plainCsv(std::size_t n) {
    std::string s;
    s.reserve(n * 28);
    char buf[32];
    for (std::size_t i = 1; i <= n; ++i) {
        if (i % 1001 == 0) s += "# comment\n";
        if (i % 997 == 0) s += "\n";
        s.append(buf, std::to_chars(buf, buf + sizeof buf, i).ptr);
        s += ",-0.5,";
        s.append(buf, std::to_chars(buf, buf + sizeof buf, double(i) / 8).ptr);
        s += ",1e-3\n";
    }
    return s;
}

std::size_t lineOf(const std::string& text, std::size_t at) {
    return static_cast<std::size_t>(std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(at), '\n')) + 1;
}

}  // namespace

TEST_CASE("table reader: float32 CSV is parsed straight to the nearest float (no double rounding)", "[cli]") {
    const std::string dir = tempDir("csv_f32");
    // Decimal strings near a float halfway point, where the double nearest them is the halfway
    // point itself (or on its other side), so double-then-float rounds the wrong way.
    const char* hard[] = {"3.01748788356781", "0.022958890534937382", "0.2623329609632492", "103.05913925170898",
                          "15.279781818389893"};
    std::string csv;
    for (const char* h : hard) csv += std::string(h) + " 1 1 1\n";
    // 1 + 2^-24 (exactly halfway between 1 and the next float) plus 10^-33: the float above 1.
    csv += "1.000000059604644775390625000000001,0,0,1\n";
    csv += "1e-50,-0,1.4e-45,+3.4028235e38\n";  // underflow to 0 (kept a number), -0, the least subnormal, FLT_MAX
    writeFile(dir, "hard.csv", csv);
    const auto [v, lines] = readF32(dir + "/hard.csv", 1000);
    REQUIRE(v.size() == 7 * 4);
    for (std::size_t i = 0; i < std::size(hard); ++i) {
        INFO(hard[i]);
        // x87 long double (64-bit mantissa) then float is right here: these strings are ~1e-16
        // (relative) from the halfway point, far more than 2^-64.
        const float want = static_cast<float>(std::strtold(hard[i], nullptr));
        CHECK(v[i * 4] == want);
        CHECK(v[i * 4] != static_cast<float>(std::strtod(hard[i], nullptr)));  // a real double-rounding case
        CHECK(v[i * 4 + 1] == 1.0f);
    }
    CHECK(v[20] == std::nextafter(1.0f, 2.0f));
    CHECK(static_cast<float>(std::strtod("1.000000059604644775390625000000001", nullptr)) == 1.0f);
    CHECK(v[24] == 0.0f);
    CHECK(std::signbit(v[25]));
    CHECK(v[26] == std::numeric_limits<float>::denorm_min());
    CHECK(v[27] == std::numeric_limits<float>::max());
    CHECK(lines == std::vector<std::size_t>{1, 2, 3, 4, 5, 6, 7});
    // The double parse of the same file is as before (Table::values, doubles).
    const Table d = readChunks(dir + "/hard.csv", spec({4}), 1000);
    CHECK(d.values[0] == 3.01748788356781);

    // Beyond float32 but not beyond double: out of range, with line and column (the double path
    // let it become an infinite float). Beyond double, non-finite and malformed tokens: the
    // messages of the double path.
    struct Bad {
        std::string text, message;
    };
    const Bad bad[] = {
        {"1 2 3 4\n0 0 1e39 1\n", "b.csv:2:3: number out of range: '1e39' (beyond float32: |x| > 3.40282347e+38)"},
        {"1 2 3 4\n0 0 0 -3.5e38\n",
         "b.csv:2:4: number out of range: '-3.5e38' (beyond float32: |x| > 3.40282347e+38)"},
        {"1 2 3 4\n3.40282357e38 0 0 1\n", "b.csv:2:1: number out of range: '3.40282357e38' (beyond float32"},
        {"1 2 3 4\n0 0 1e999 1\n", "b.csv:2:3: number out of range: '1e999'"},
        {"1 2 3 4\n0 1e999 0 1\n", "b.csv:2:2: number out of range: '1e999'"},
        {"1 2 3 4\n0 0 inf 1\n", "b.csv:2:3: non-finite value 'inf' (NaN and infinity are not allowed here)"},
        {"1 2 3 4\n0 0 nan 1\n", "b.csv:2:3: non-finite value 'nan'"},
        {"1 2 3 4\n0 +-1 0 1\n", "b.csv:2:2: not a number: '+-1'"},
        {"1 2 3 4\n0 1.5x 0 1\n", "b.csv:2:2: not a number: '1.5x'"},
    };
    for (const auto& b : bad) {
        INFO(b.text);
        writeFile(dir, "b.csv", b.text);
        CHECK_THROWS_WITH(readF32(dir + "/b.csv", 1000), Catch::Contains(dir + "/" + b.message));
    }
    // An underflow is the signed zero it rounds to (numpy's reading), in both parses; 1e999 is not.
    writeFile(dir, "u.csv",
              "1 2 3 4\n0 1e-400 -1e-400 1\n0." + std::string(400, '0') + "1 0 0 1\n");  // 1e-401 written out
    const auto [uf, ul] = readF32(dir + "/u.csv", 1000);
    REQUIRE(uf.size() == 12);
    CHECK((uf[5] == 0.0f && !std::signbit(uf[5]) && uf[6] == 0.0f && std::signbit(uf[6]) && uf[8] == 0.0f));
    const Table ud = parseCsv(readFile(dir + "/u.csv"), dir + "/u.csv", spec({4}));
    REQUIRE(ud.values.size() == 12);
    CHECK(ud.values[5] == 0.0);
    CHECK(std::signbit(ud.values[6]));
    CHECK(ud.values[8] == 0.0);
    // Nine significant digits (what quatvk and numpy write) name a float exactly: the float32
    // parse equals float(the double parse), bit for bit.
    const std::string q = randomQuatCsv(5000, 17);
    writeFile(dir, "q.csv", q);
    const auto [f, fl] = readF32(dir + "/q.csv", 777);
    const Table qd = parseCsv(q, dir + "/q.csv", spec({4}));
    REQUIRE(f.size() == qd.values.size());
    for (std::size_t i = 0; i < f.size(); ++i)
        if (f[i] != static_cast<float>(qd.values[i])) FAIL("value " << i << " differs");
    CHECK(fl == qd.lines);
}

TEST_CASE("table reader: CSV on 1 to 7 threads gives the same floats and lines bit for bit, and the first error",
          "[cli]") {
    const std::string dir = tempDir("csv_threads");
    const std::string big = plainCsv(1500000);  // about 30 MB: several 16 MiB reads, many parse pieces
    writeFile(dir, "big.csv", big);
    std::vector<float> one;
    std::vector<std::size_t> oneLines;
    {
        CsvThreads t1(1);
        std::tie(one, oneLines) = readF32(dir + "/big.csv", std::numeric_limits<std::size_t>::max());
    }
    REQUIRE(oneLines.size() == 1500000);
    CHECK(oneLines.back() == lineOf(big, big.size() - 1));
    CHECK(one[4 * 1234 + 2] == 1235.0f / 8);
    for (std::size_t threads : {2u, 7u}) {
        CsvThreads tn(threads);
        for (std::size_t chunk : {std::numeric_limits<std::size_t>::max(), std::size_t(100000)}) {
            INFO(threads << " threads, chunks of " << chunk);
            const auto [v, lines] = readF32(dir + "/big.csv", chunk);
            CHECK(std::memcmp(v.data(), one.data(), one.size() * sizeof(float)) == 0);
            CHECK(v.size() == one.size());
            CHECK(lines == oneLines);
        }
    }

    // A bad number on line 1,500,000, far into a later read and a later piece.
    std::string bad = big;
    const std::size_t l15 = [&] {
        std::size_t at = 0;
        for (std::size_t l = 1; l < 1500000; ++l) at = bad.find('\n', at) + 1;
        return at;
    }();
    REQUIRE(std::isdigit(static_cast<unsigned char>(bad[l15])));       // a data line, not a comment
    const std::size_t c3 = bad.find(',', bad.find(',', l15) + 1) + 1;  // the third field
    bad[c3] = 'x';
    const std::string tok = bad.substr(c3, bad.find(',', c3) - c3);
    writeFile(dir, "bad.csv", bad);
    for (std::size_t threads : {1u, 7u}) {
        CsvThreads tn(threads);
        for (std::size_t chunk : {std::numeric_limits<std::size_t>::max(), std::size_t(1) << 16}) {
            INFO(threads << " threads, chunks of " << chunk);
            CHECK_THROWS_WITH(readF32(dir + "/bad.csv", chunk),
                              Catch::Equals(dir + "/bad.csv:1500000:3: not a number: '" + tok + "'"));
        }
    }
}

TEST_CASE("csv parse: an error on the first line of the second thread's piece, and errors in two pieces", "[cli]") {
    // parseCsv (whole text): line 1 is read alone (the first data line), then the rest in
    // pieces cut at the first line start after each 1/parts of it; each piece counts its own
    // lines, and the first error in file order is the one named.
    const std::string text = plainCsv(200000);
    const std::size_t bodyAt = text.find('\n') + 1;
    const std::string_view body = std::string_view(text).substr(bodyAt);  // (the text ends in '\n')
    auto pieceStart = [&](std::size_t k, std::size_t parts) {
        return bodyAt + body.find('\n', body.size() * k / parts) + 1;
    };
    {
        CsvThreads t1(1);
        const Table one = parseCsv(text, "t.csv", spec({4}));
        CsvThreads t2(2);
        const Table two = parseCsv(text, "t.csv", spec({4}));
        CHECK(two.values == one.values);
        CHECK(two.lines == one.lines);
    }
    // A bad first field at the first line of piece 1 of 2 (replaced in place: the cut stays).
    std::string bad = text;
    const std::size_t p1 = pieceStart(1, 2);
    REQUIRE(bad[p1] != '#');
    REQUIRE(bad[p1] != '\n');
    bad[p1] = 'z';
    const std::string tok1 = bad.substr(p1, bad.find(',', p1) - p1);
    const std::string msg1 = "t.csv:" + std::to_string(lineOf(bad, p1)) + ":1: not a number: '" + tok1 + "'";
    for (std::size_t threads : {1u, 2u}) {
        CsvThreads tn(threads);
        CHECK_THROWS_WITH(parseCsv(bad, "t.csv", spec({4})), Catch::Equals(msg1));
    }
    // And a wrong column count near the end of piece 0: that one comes first in the file.
    const std::size_t p0 = bad.rfind('\n', p1 - 2) + 1;  // the last line of piece 0
    REQUIRE(std::isdigit(static_cast<unsigned char>(bad[p0])));
    const std::size_t comma = bad.find(',', p0);
    bad[comma] = ';';  // "i;-0.5" is not a number (and the line has 3 fields)
    const std::string msg0 = "t.csv:" + std::to_string(lineOf(bad, p0)) + ":1: not a number: '" +
                             bad.substr(p0, bad.find(',', comma + 1) - p0) + "'";
    for (std::size_t threads : {1u, 2u, 5u}) {
        CsvThreads tn(threads);
        CHECK_THROWS_WITH(parseCsv(bad, "t.csv", spec({4})), Catch::Equals(msg0));
    }
    // Errors in pieces 3 and 5 of 7: the one in piece 3 is named.
    std::string bad7 = text;
    const std::size_t a = pieceStart(3, 7) + 2, b = pieceStart(5, 7) + 2;
    REQUIRE(std::isdigit(static_cast<unsigned char>(bad7[a])));
    REQUIRE(std::isdigit(static_cast<unsigned char>(bad7[b])));
    bad7[a] = 'q';
    bad7[b] = 'q';
    auto fieldAt = [&](std::size_t at) {
        const std::size_t s = bad7.rfind('\n', at) + 1;
        return bad7.substr(s, bad7.find(',', s) - s);
    };
    const std::string msg3 = "t.csv:" + std::to_string(lineOf(bad7, a)) + ":1: not a number: '" + fieldAt(a) + "'";
    for (std::size_t threads : {1u, 7u}) {
        CsvThreads tn(threads);
        CHECK_THROWS_WITH(parseCsv(bad7, "t.csv", spec({4})), Catch::Equals(msg3));
    }
}

TEST_CASE("table writer: CSV formatted on 1 to 7 threads, whole or chunk after chunk, is byte-identical", "[cli]") {
    const std::string dir = tempDir("csv_write_threads");
    std::mt19937 rng(33);
    std::uniform_real_distribution<float> u(-1, 1);
    const std::size_t rows = 150000, cols = 9;
    std::vector<float> v(rows * cols);
    for (std::size_t i = 0; i < v.size(); ++i)
        v[i] = i % 101 == 0 ? -0.0f : i % 89 == 0 ? 1e-40f * u(rng) : i % 83 == 0 ? -3.4e38f * u(rng) : u(rng);
    const std::span<const float> all(v);
    auto streamed = [&](const std::string& path) {
        TableWriter w(path, cols, std::nullopt);
        for (std::size_t r0 = 0; r0 < rows; r0 += 65536)
            w.append(all.subspan(r0 * cols, std::min<std::size_t>(65536, rows - r0) * cols));
        w.commit();
    };
    std::string one;
    {
        CsvThreads t1(1);
        writeTable(dir + "/one.csv", rows, cols, all);
        one = readFile(dir + "/one.csv");
        streamed(dir + "/one_s.csv");
        CHECK(readFile(dir + "/one_s.csv") == one);
    }
    REQUIRE(std::count(one.begin(), one.end(), '\n') == std::ptrdiff_t(rows));
    for (std::size_t threads : {2u, 3u, 7u}) {
        INFO(threads);
        CsvThreads tn(threads);
        writeTable(dir + "/n.csv", rows, cols, all);
        CHECK(readFile(dir + "/n.csv") == one);
        streamed(dir + "/n_s.csv");
        CHECK(readFile(dir + "/n_s.csv") == one);
    }
    // float64 rows (std::to_chars) likewise.
    const std::vector<double> d(v.begin(), v.end());
    std::string oneD;
    {
        CsvThreads t1(1);
        writeTable(dir + "/d1.csv", rows, cols, std::span<const double>(d));
        oneD = readFile(dir + "/d1.csv");
    }
    CsvThreads t3(3);
    writeTable(dir + "/d3.csv", rows, cols, std::span<const double>(d));
    CHECK(readFile(dir + "/d3.csv") == oneD);
    CHECK(oneD == one);  // a float's %.9g is the same text either way
}

TEST_CASE("cli convert: CSV to CSV on several threads writes the bytes of one thread, a late bad row names its line",
          "[cli][gpu]") {
    const std::string dir = tempDir("csv_cli_threads");
    writeFile(dir, "q.csv", randomQuatCsv(150000, 41));  // about 6 MB: three chunks, several pieces each
    for (const char* device : {"--device auto", "--device cpu"}) {
        INFO(device);
        const std::string args =
            std::string("convert --from quat --to matrix ") + device + " -i '" + dir + "/q.csv' -o '" + dir + "/";
        REQUIRE(runCliEnv("QUATVK_CSV_THREADS=1", args + "one.csv'").rc == 0);
        REQUIRE(runCliEnv("QUATVK_CSV_THREADS=5", args + "five.csv'").rc == 0);
        REQUIRE(runCli(args + "dflt.csv'").rc == 0);
        const std::string one = readFile(dir + "/one.csv");
        CHECK(std::count(one.begin(), one.end(), '\n') == 150000);
        CHECK(readFile(dir + "/five.csv") == one);
        CHECK(readFile(dir + "/dflt.csv") == one);
    }
    // A bad number in the last chunk: its exact line and column, and nothing at the target.
    std::string q = readFile(dir + "/q.csv");
    const std::size_t at = q.rfind('\n', q.size() - 2) + 1;  // the last line
    q.insert(at, "0.5,0.5,0.5,0.5.5\n");
    writeFile(dir, "bad.csv", q);
    const std::size_t line = lineOf(q, at);
    for (const char* threads : {"QUATVK_CSV_THREADS=1", "QUATVK_CSV_THREADS=4"}) {
        INFO(threads);
        auto r =
            runCliEnv(threads, "convert --from quat --to matrix -i '" + dir + "/bad.csv' -o '" + dir + "/out.csv'");
        CHECK(r.rc == 2);
        CHECK_THAT(r.err, Catch::Contains("bad.csv:" + std::to_string(line) + ":4: not a number: '0.5.5'"));
        CHECK_FALSE(fs::exists(dir + "/out.csv"));
    }
}

TEST_CASE("csv parse: the one-pass path for later data lines keeps the values and messages of the full parser",
          "[cli]") {
    // Line 1 fixes the column count; line 2 takes the one-pass path where it can, the full
    // parser (and its messages) where it cannot.
    struct Ok {
        std::string line;
        std::vector<double> values;
    };
    const Ok ok[] = {
        {" 1\t2   3 \r", {1, 2, 3}},
        {"1 ,2, 3", {1, 2, 3}},
        {"+1,2,3", {1, 2, 3}},
        {"0,-0,1e-50", {0, -0.0, 1e-50}},
        {".5,-.25,1e3", {0.5, -0.25, 1000}},
        {"1e-45 2 3", {1e-45, 2, 3}},
    };
    for (const auto& c : ok) {
        INFO(c.line);
        const Table t = parseCsv("7,8,9\n" + c.line + "\n", "f.csv", spec({3}));
        REQUIRE(t.rows == 2);
        CHECK(std::vector<double>(t.values.begin() + 3, t.values.end()) == c.values);
        CHECK(t.lines == std::vector<std::size_t>{1, 2});
    }
    struct Bad {
        std::string line, message;
    };
    const Bad bad[] = {
        {"1, ,2", "f.csv:2:2: empty field"},
        {"1,2,3,", "f.csv:2:4: empty field"},
        {",1,2", "f.csv:2:1: empty field"},
        {"1.5x,2,3", "f.csv:2:1: not a number: '1.5x'"},
        {"1,2e,3", "f.csv:2:2: not a number: '2e'"},
        {"1,2", "f.csv:2: expected 3 columns for things (as in line 1), got 2"},
        {"1,2,3,4", "f.csv:2: expected 3 columns for things (as in line 1), got 4"},
        {"1,nan,3", "f.csv:2:2: non-finite value 'nan'"},
        {"1,2,-inf", "f.csv:2:3: non-finite value '-inf'"},
        {"1,2,1e999", "f.csv:2:3: number out of range: '1e999'"},
        {"1,2#,3", "f.csv:2:2: not a number: '2#'"},
        {"x,y,z", "f.csv:2:1: not a number: 'x' (a header line is only allowed before the first data line, line 1)"},
    };
    for (const auto& c : bad) {
        INFO(c.line);
        CHECK_THROWS_WITH(parseCsv("7,8,9\n" + c.line + "\n", "f.csv", spec({3})), Catch::StartsWith(c.message));
    }
    // The float32 reader likewise (and its own range).
    const std::string dir = tempDir("csv_fast_f32");
    writeFile(dir, "f.csv", "7,8,9,1\n1 ,2, 3,1e39\n");
    CHECK_THROWS_WITH(readF32(dir + "/f.csv", 100),
                      Catch::Contains("f.csv:2:4: number out of range: '1e39' (beyond float32"));
    writeFile(dir, "g.csv", "7,8,9,1\n\n# c\n 0.1\t-2 ,3e-3 1\n");
    const auto [v, lines] = readF32(dir + "/g.csv", 100);
    CHECK(v == std::vector<float>{7, 8, 9, 1, 0.1f, -2, 3e-3f, 1});
    CHECK(lines == std::vector<std::size_t>{1, 4});
}

TEST_CASE("table writer: CSV written on its own thread: write errors still thrown, nothing left without commit",
          "[cli]") {
    const std::string dir = tempDir("csv_async_writer");
    const std::size_t rows = 40000, cols = 9;  // several pieces: formatted on the threads, sent to the writer thread
    std::vector<float> v(rows * cols, 0.25f);
    const std::span<const float> all(v);
    CsvThreads t2(2);
    if (fs::exists("/dev/full")) {
        // The error of the writer thread comes out of a later append() or commit().
        auto fill = [&] {
            TableWriter w("/dev/full", cols, std::nullopt);
            for (int k = 0; k < 4; ++k) w.append(all);
            w.commit();
        };
        CHECK_THROWS_WITH(fill(), Catch::Contains("cannot write /dev/full") && Catch::Contains("No space left"));
    }
    // Destroyed without commit() while text is queued: the target does not appear, no temporary stays.
    {
        TableWriter w(dir + "/t.csv", cols, std::nullopt);
        for (int k = 0; k < 3; ++k) w.append(all);
    }
    CHECK(fs::is_empty(dir));
    // Many small appends (gathered in one buffer) after large ones, and large after small: in
    // order, the bytes of one thread.
    for (int i = 0; i < 4; ++i)
        for (std::size_t c = 0; c < cols; ++c) v[(7 * i + 3) * cols + c] = float(i) + 0.5f;  // mark a few rows
    {
        CsvThreads t1(1);
        writeTable(dir + "/ref.csv", rows, cols, all);
    }
    TableWriter w(dir + "/mix.csv", cols, std::nullopt);
    std::size_t r0 = 0;
    for (const std::size_t n :
         {std::size_t(5), std::size_t(33000), std::size_t(1), std::size_t(2), std::size_t(6992)}) {
        w.append(all.subspan(r0 * cols, n * cols));
        r0 += n;
    }
    REQUIRE(r0 == rows);
    w.commit();
    CHECK(readFile(dir + "/mix.csv") == readFile(dir + "/ref.csv"));
}
