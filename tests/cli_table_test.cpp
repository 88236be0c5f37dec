// Tests for the CLI's table reader/writer (host/cli/io/table.*).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <unistd.h>

#include "io/table.hpp"
#include "quatvk/errors.hpp"

namespace fs = std::filesystem;
using quatvk::cli::parseCsv;
using quatvk::cli::parseNpy;
using quatvk::cli::ReadSpec;
using quatvk::cli::readTable;
using quatvk::cli::Table;
using quatvk::cli::writeTable;

namespace {

/// A fresh directory under the system temp directory, removed with everything in it at the end.
struct TempDir {
    fs::path path;
    TempDir() {
        std::random_device rd;
        path = fs::temp_directory_path() /
               ("quatvk_cli_table_test_" + std::to_string(::getpid()) + "_" + std::to_string(rd()));
        fs::create_directories(path);
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
    std::string file(const std::string& name) const { return (path / name).string(); }
    std::vector<std::string> entries() const {
        std::vector<std::string> out;
        for (const auto& e : fs::directory_iterator(path)) out.push_back(e.path().filename().string());
        return out;
    }
};

void writeBytes(const std::string& path, const std::string& bytes) {
    std::ofstream f(path, std::ios::binary);
    f << bytes;
    REQUIRE(f.good());
}

std::string readBytes(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

/// A .npy file with a hand-written header (v1.0, or v2.0 with `major` 2).
std::string npyBytes(const std::string& dict, const std::string& data, int major = 1) {
    std::string header = dict;
    const std::size_t pre = major == 1 ? 10 : 12;
    while ((pre + header.size() + 1) % 64 != 0) header += ' ';
    header += '\n';
    std::string out = "\x93NUMPY";
    out += static_cast<char>(major);
    out += '\0';
    const std::size_t n = header.size();
    out += static_cast<char>(n & 0xff);
    out += static_cast<char>((n >> 8) & 0xff);
    if (major != 1) out += std::string(2, '\0');
    return out + header + data;
}

std::string f64Bytes(const std::vector<double>& v) {
    std::string s(v.size() * 8, '\0');
    std::memcpy(s.data(), v.data(), s.size());  // the tests run on little-endian hosts
    return s;
}

ReadSpec spec(std::vector<std::size_t> cols, std::string what = "") {
    ReadSpec s;
    s.cols = std::move(cols);
    s.what = std::move(what);
    return s;
}

}  // namespace

using Catch::Matchers::Contains;
using Catch::Matchers::Equals;

TEST_CASE("CSV round trip to 9 significant digits", "[cli]") {
    TempDir dir;
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1e3, 1e3);
    std::vector<double> v(50 * 4);
    for (auto& x : v) x = u(rng);
    v[0] = 0.0;
    v[1] = -1e-300;
    v[2] = 1.0 / 3.0;
    v[3] = 12345678912345.0;
    const std::string path = dir.file("q.csv");
    writeTable(path, 50, 4, v);

    const Table t = readTable(path, spec({4}));
    REQUIRE(t.rows == 50);
    REQUIRE(t.cols == 4);
    REQUIRE(t.values.size() == v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.9g", v[i]);
        CHECK(t.values[i] == std::strtod(buf, nullptr));
        CHECK(t.values[i] == Approx(v[i]).epsilon(1e-8));
    }
    CHECK(t.lines.front() == 1);
    CHECK(t.lines.back() == 50);
    CHECK(t.at(2, 3) == t.values[2 * 4 + 3]);
    CHECK_THROWS_AS(t.at(50, 0), quatvk::InvalidArgument);

    const std::string text = readBytes(path);
    CHECK_THAT(text.substr(0, text.find('\n')), Equals("0,-1e-300,0.333333333,1.23456789e+13"));
    CHECK(text.back() == '\n');
    CHECK(text.find('\r') == std::string::npos);
}

TEST_CASE("CSV round trip of float values is exact", "[cli]") {
    TempDir dir;
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> u(-10.f, 10.f);
    std::vector<float> v(30 * 3);
    for (auto& x : v) x = u(rng);
    v[0] = std::numeric_limits<float>::min();
    v[1] = std::numeric_limits<float>::max();
    const std::string path = dir.file("p.csv");
    writeTable(path, 30, 3, std::span<const float>(v));
    const Table t = readTable(path, spec({3}));
    REQUIRE(t.values.size() == v.size());
    for (std::size_t i = 0; i < v.size(); ++i) CHECK(static_cast<float>(t.values[i]) == v[i]);
}

TEST_CASE("npy round trip float64 and float32", "[cli]") {
    TempDir dir;
    std::mt19937 rng(3);
    std::normal_distribution<double> n(0.0, 100.0);
    std::vector<double> vd(17 * 9);
    for (auto& x : vd) x = n(rng);
    std::vector<float> vf(vd.begin(), vd.end());

    SECTION("float64") {
        const std::string path = dir.file("m.npy");
        writeTable(path, 17, 9, vd);
        const std::string bytes = readBytes(path);
        REQUIRE(bytes.size() > 10);
        CHECK(bytes.substr(0, 8) == std::string("\x93NUMPY\x01\x00", 8));
        const std::size_t hlen = static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8);
        CHECK((10 + hlen) % 64 == 0);
        CHECK(bytes.size() == 10 + hlen + vd.size() * 8);
        const std::string header = bytes.substr(10, hlen);
        CHECK_THAT(header,
                   Contains("'descr': '<f8'") && Contains("'fortran_order': False") && Contains("'shape': (17, 9)"));
        CHECK(header.back() == '\n');

        const Table t = readTable(path, spec({9}));
        CHECK(t.format == quatvk::cli::TableFormat::npy);
        REQUIRE(t.rows == 17);
        REQUIRE(t.cols == 9);
        CHECK(t.values == vd);
        CHECK(t.lines[4] == 5);
        CHECK(t.where(4, 2) == path + ":row 5, column 3");
    }
    SECTION("float32") {
        const std::string path = dir.file("m32.npy");
        writeTable(path, 17, 9, std::span<const float>(vf));
        const std::string bytes = readBytes(path);
        const std::size_t hlen = static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8);
        CHECK((10 + hlen) % 64 == 0);
        CHECK(bytes.size() == 10 + hlen + vf.size() * 4);
        CHECK_THAT(bytes.substr(10, hlen), Contains("'descr': '<f4'"));
        const Table t = readTable(path, spec({9}));
        REQUIRE(t.values.size() == vf.size());
        for (std::size_t i = 0; i < vf.size(); ++i) CHECK(t.values[i] == static_cast<double>(vf[i]));
    }
    SECTION("upper-case extension, zero rows") {
        const std::string path = dir.file("E.NPY");
        writeTable(path, 0, 4, std::span<const double>());
        ReadSpec s = spec({4});
        CHECK_THROWS_WITH(readTable(path, s), Contains("no rows"));
        s.allowEmpty = true;
        const Table t = readTable(path, s);
        CHECK(t.rows == 0);
        CHECK(t.cols == 4);
    }
}

TEST_CASE("npy reading: versions, 1-D arrays, Python 2 headers", "[cli]") {
    const std::vector<double> v{1.5, -2.0, 3.25};
    SECTION("v2.0 header") {
        const Table t =
            parseNpy(npyBytes("{'descr': '<f8', 'fortran_order': False, 'shape': (3, 1), }", f64Bytes(v), 2), "a.npy",
                     spec({1}));
        CHECK(t.rows == 3);
        CHECK(t.values == v);
    }
    SECTION("1-D is N x 1") {
        const Table t =
            parseNpy(npyBytes("{'descr': '<f8', 'fortran_order': False, 'shape': (3,), }", f64Bytes(v)), "a.npy", {});
        CHECK(t.rows == 3);
        CHECK(t.cols == 1);
        CHECK(t.values == v);
    }
    SECTION("keys in another order, double quotes, 3L") {
        const Table t =
            parseNpy(npyBytes("{\"shape\": (1L, 3L), \"fortran_order\": False, \"descr\": \"<f8\"}", f64Bytes(v)),
                     "a.npy", spec({3}));
        CHECK(t.rows == 1);
        CHECK(t.cols == 3);
    }
    SECTION("column count checked") {
        CHECK_THROWS_WITH(parseNpy(npyBytes("{'descr': '<f8', 'fortran_order': False, 'shape': (1, 3), }", f64Bytes(v)),
                                   "a.npy", spec({4}, "quaternions (x,y,z,w)")),
                          Equals("a.npy: expected 4 columns for quaternions (x,y,z,w), got 3 (shape (1, 3))"));
    }
    SECTION("rows without columns are refused, not counted (fuzz_npy: (1357810937, 0) asked for 10 GB)") {
        CHECK_THROWS_WITH(
            parseNpy(npyBytes("{'descr': '<f4', 'fortran_order': False, 'shape': (1357810937, 0), }", ""), "a.npy", {}),
            Equals("a.npy: a 2-D array needs at least one column, got shape (1357810937, 0)"));
        ReadSpec empty = spec({});
        empty.allowEmpty = true;
        CHECK(parseNpy(npyBytes("{'descr': '<f4', 'fortran_order': False, 'shape': (0, 0), }", ""), "a.npy", empty)
                  .rows == 0);
    }
    SECTION("NaN rejected with its position") {
        const std::vector<double> bad{1.0, 2.0, std::nan(""), 4.0};
        const std::string bytes =
            npyBytes("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 2), }", f64Bytes(bad));
        CHECK_THROWS_WITH(parseNpy(bytes, "a.npy", spec({2})), Contains("a.npy:row 2, column 1: non-finite value"));
        ReadSpec s = spec({2});
        s.allowNaN = true;
        CHECK(std::isnan(parseNpy(bytes, "a.npy", s).at(1, 0)));
    }
    SECTION("a .npy file under another name is still recognised") {
        TempDir dir;
        const std::string path = dir.file("data.bin");
        writeBytes(path, npyBytes("{'descr': '<f8', 'fortran_order': False, 'shape': (3,), }", f64Bytes(v)));
        CHECK(readTable(path, spec({1})).values == v);
    }
}

TEST_CASE("npy rejections", "[cli]") {
    const std::string data = f64Bytes({1, 2, 3, 4, 5, 6});
    const ReadSpec s = spec({3});
    SECTION("fortran_order True") {
        CHECK_THROWS_AS(
            parseNpy(npyBytes("{'descr': '<f8', 'fortran_order': True, 'shape': (2, 3), }", data), "f.npy", s),
            quatvk::InputError);
        CHECK_THROWS_WITH(
            parseNpy(npyBytes("{'descr': '<f8', 'fortran_order': True, 'shape': (2, 3), }", data), "f.npy", s),
            Contains("f.npy: ") && Contains("fortran_order True is not supported"));
    }
    SECTION("integer dtype") {
        CHECK_THROWS_WITH(
            parseNpy(npyBytes("{'descr': '<i8', 'fortran_order': False, 'shape': (2, 3), }", data), "i.npy", s),
            Contains("i.npy: unsupported dtype '<i8'") && Contains("'<f4'") && Contains("'<f8'"));
    }
    SECTION("big-endian dtype") {
        CHECK_THROWS_WITH(
            parseNpy(npyBytes("{'descr': '>f8', 'fortran_order': False, 'shape': (2, 3), }", data), "b.npy", s),
            Contains("unsupported dtype '>f8'"));
    }
    SECTION("truncated data") {
        const std::string bytes =
            npyBytes("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }", data.substr(0, 40));
        CHECK_THROWS_WITH(parseNpy(bytes, "t.npy", s), Contains("t.npy: truncated") && Contains("48"));
    }
    SECTION("truncated header") {
        const std::string bytes = npyBytes("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }", data);
        CHECK_THROWS_WITH(parseNpy(bytes.substr(0, 30), "t.npy", s), Contains("truncated"));
        CHECK_THROWS_WITH(parseNpy(bytes.substr(0, 7), "t.npy", s), Contains("truncated"));
        CHECK_THROWS_WITH(parseNpy("", "t.npy", s), Contains("truncated"));
    }
    SECTION("trailing bytes") {
        const std::string bytes = npyBytes("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }", data + "xx");
        CHECK_THROWS_WITH(parseNpy(bytes, "t.npy", s), Contains("2 unexpected bytes"));
    }
    SECTION("not npy at all") {
        CHECK_THROWS_WITH(parseNpy("1,2,3\n4,5,6\n", "x.npy", s), Contains("x.npy: not a NumPy .npy file"));
    }
    SECTION("3-D and 0-D") {
        CHECK_THROWS_WITH(
            parseNpy(npyBytes("{'descr': '<f8', 'fortran_order': False, 'shape': (1, 2, 3), }", data), "d.npy", s),
            Contains("1-D or 2-D") && Contains("(1, 2, 3)"));
        CHECK_THROWS_WITH(
            parseNpy(npyBytes("{'descr': '<f8', 'fortran_order': False, 'shape': (), }", data.substr(0, 8)), "d.npy",
                     s),
            Contains("1-D or 2-D"));
    }
    SECTION("bad version and malformed header") {
        std::string bytes = npyBytes("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }", data);
        bytes[6] = 9;
        CHECK_THROWS_WITH(parseNpy(bytes, "v.npy", s), Contains("version 9.0"));
        CHECK_THROWS_WITH(parseNpy(npyBytes("{'descr': '<f8', 'shape': (2, 3), }", data), "h.npy", s),
                          Contains("h.npy: invalid .npy file"));
        CHECK_THROWS_WITH(
            parseNpy(npyBytes("{'descr': [('a', '<f8')], 'fortran_order': False, 'shape': (2,), }", data), "h.npy", s),
            Contains("structured"));
    }
    SECTION("huge shape") {
        CHECK_THROWS_AS(parseNpy(npyBytes("{'descr': '<f8', 'fortran_order': False, 'shape': (4294967296, "
                                          "4294967296), }",
                                          data),
                                 "h.npy", s),
                        quatvk::InputError);
    }
}

TEST_CASE("CSV parsing: separators, comments, blank lines, CRLF, header", "[cli]") {
    const ReadSpec s = spec({3});
    const std::vector<double> expect{1, 2, 3, 4.5, -5e-3, 6};
    SECTION("commas") { CHECK(parseCsv("1,2,3\n4.5,-5e-3,6\n", "a.csv", s).values == expect); }
    SECTION("comma and space") { CHECK(parseCsv("1, 2, 3\n4.5 ,-5e-3 , 6\n", "a.csv", s).values == expect); }
    SECTION("white space only, tabs") { CHECK(parseCsv("1 2 3\n  4.5\t-5e-3   6", "a.csv", s).values == expect); }
    SECTION("leading plus") { CHECK(parseCsv("+1,2,3\n4.5,-5e-3,+6e0\n", "a.csv", s).values == expect); }
    SECTION("CRLF") {
        const Table t = parseCsv("x,y,z\r\n1,2,3\r\n\r\n4.5,-5e-3,6\r\n", "a.csv", s);
        CHECK(t.values == expect);
        CHECK(t.lines == std::vector<std::size_t>{2, 4});
    }
    SECTION("comments and blank lines keep line numbers") {
        const Table t =
            parseCsv("# a comment\n\n   # indented comment\n1,2,3\n\n  \t\n4.5,-5e-3,6\n# end\n", "a.csv", s);
        CHECK(t.values == expect);
        CHECK(t.lines == std::vector<std::size_t>{4, 7});
        CHECK(t.where(1, 2) == "a.csv:7:3");
        CHECK(t.where(1) == "a.csv:7");
    }
    SECTION("header line after comments") {
        const Table t = parseCsv("# generated\nx, y, z\n1,2,3\n4.5,-5e-3,6\n", "a.csv", s);
        CHECK(t.rows == 2);
        CHECK(t.values == expect);
        CHECK(t.lines.front() == 3);
    }
    SECTION("UTF-8 byte order mark") {
        CHECK(parseCsv("\xEF\xBB\xBFx,y,z\n1,2,3\n4.5,-5e-3,6\n", "a.csv", s).values == expect);
    }
    SECTION("no trailing newline") { CHECK(parseCsv("1,2,3\n4.5,-5e-3,6", "a.csv", s).rows == 2); }
    SECTION("any column count, but consistent") {
        const Table t = parseCsv("1 2\n3 4\n5 6\n", "a.csv", {});
        CHECK(t.cols == 2);
        CHECK(t.rows == 3);
        CHECK_THROWS_WITH(parseCsv("1 2\n3 4\n5 6 7\n", "a.csv", {}),
                          Equals("a.csv:3: expected 2 columns (as in line 1), got 3"));
    }
    SECTION("several allowed column counts") {
        ReadSpec s12 = spec({1, 2}, "angles");
        CHECK(parseCsv("1\n2\n", "a.csv", s12).cols == 1);
        CHECK(parseCsv("1 2\n", "a.csv", s12).cols == 2);
        CHECK_THROWS_WITH(parseCsv("1 2 3\n", "a.csv", s12),
                          Equals("a.csv:1: expected 1 or 2 columns for angles, got 3"));
        CHECK_THROWS_WITH(parseCsv("1 2\n3\n", "a.csv", s12), Contains("a.csv:2: expected 2 columns"));
    }
}

TEST_CASE("CSV errors name line and column", "[cli]") {
    const ReadSpec s = spec({3}, "points (x,y,z)");
    SECTION("wrong column count") {
        CHECK_THROWS_AS(parseCsv("1,2,3\n1,2,3,4\n", "points.csv", s), quatvk::InputError);
        CHECK_THROWS_WITH(parseCsv("# c\n1,2,3\n\n1,2,3\n1,2,3\n\n1,2,3,4\n", "points.csv", s),
                          Equals("points.csv:7: expected 3 columns for points (x,y,z) (as in line 2), got 4"));
        CHECK_THROWS_WITH(parseCsv("1,2\n", "points.csv", s),
                          Equals("points.csv:1: expected 3 columns for points (x,y,z), got 2"));
    }
    SECTION("not a number") {
        CHECK_THROWS_WITH(parseCsv("1,2,3\n4,abc,6\n", "points.csv", s), Equals("points.csv:2:2: not a number: 'abc'"));
        CHECK_THROWS_WITH(parseCsv("1,2,3\n4,5,6x\n", "points.csv", s), Equals("points.csv:2:3: not a number: '6x'"));
        CHECK_THROWS_WITH(parseCsv("1,2,3\n4,0x10,6\n", "points.csv", s), Contains("points.csv:2:2: not a number"));
        CHECK_THROWS_WITH(parseCsv("1,2,3\n4,5,6 # note\n", "points.csv", s),
                          Contains("points.csv:2:4: not a number: '#'"));
        CHECK_THROWS_WITH(parseCsv("1,2,3\n4,\x01\xff,6\n", "points.csv", s), Contains("'\\x01\\xff'"));
    }
    SECTION("first line mixing numbers and text is not a header") {
        CHECK_THROWS_WITH(parseCsv("id,2,3\n4,5,6\n", "points.csv", s), Equals("points.csv:1:1: not a number: 'id'"));
    }
    SECTION("header in the middle") {
        CHECK_THROWS_WITH(parseCsv("1,2,3\nx,y,z\n4,5,6\n", "points.csv", s),
                          Contains("points.csv:2:1: not a number: 'x'") && Contains("header"));
        CHECK_THROWS_WITH(parseCsv("x,y,z\nx,y,z\n4,5,6\n", "points.csv", s), Contains("points.csv:2:1: not a number"));
    }
    SECTION("empty fields") {
        CHECK_THROWS_WITH(parseCsv("1,,3\n", "points.csv", s), Contains("points.csv:1:2: empty field"));
        CHECK_THROWS_WITH(parseCsv("1, ,3\n", "points.csv", s), Contains("points.csv:1:2: empty field"));
        CHECK_THROWS_WITH(parseCsv(",1,2,3\n", "points.csv", s), Contains("points.csv:1:1: empty field"));
        CHECK_THROWS_WITH(parseCsv("1,2,3,\n", "points.csv", s), Contains("points.csv:1:4: empty field"));
    }
    SECTION("out of range") {
        CHECK_THROWS_WITH(parseCsv("1,2,1e999\n", "points.csv", s), Contains("points.csv:1:3: number out of range"));
    }
    SECTION("stdin source name") {
        CHECK_THROWS_WITH(parseCsv("1,2,3\n4,abc,6\n", "<stdin>", s), Equals("<stdin>:2:2: not a number: 'abc'"));
    }
}

TEST_CASE("CSV NaN and infinity rejected unless allowed", "[cli]") {
    ReadSpec s = spec({2});
    CHECK_THROWS_WITH(parseCsv("1,2\nnan,3\n", "n.csv", s), Contains("n.csv:2:1: non-finite value 'nan'"));
    CHECK_THROWS_WITH(parseCsv("1,inf\n", "n.csv", s), Contains("n.csv:1:2: non-finite value 'inf'"));
    CHECK_THROWS_WITH(parseCsv("1,-Infinity\n", "n.csv", s), Contains("n.csv:1:2: non-finite value"));
    s.allowNaN = true;
    const Table t = parseCsv("NaN,-inf\ninf,1\n", "n.csv", s);
    CHECK(std::isnan(t.at(0, 0)));
    CHECK(t.at(0, 1) == -std::numeric_limits<double>::infinity());
    CHECK(t.at(1, 0) == std::numeric_limits<double>::infinity());
}

TEST_CASE("empty input rejected unless allowEmpty", "[cli]") {
    ReadSpec s = spec({4}, "quaternions (x,y,z,w)");
    CHECK_THROWS_WITH(parseCsv("", "q.csv", s), Equals("q.csv: no rows (expected quaternions (x,y,z,w))"));
    CHECK_THROWS_WITH(parseCsv("# only a comment\n\n", "q.csv", s), Contains("no rows"));
    CHECK_THROWS_WITH(parseCsv("x,y,z,w\n", "q.csv", s), Contains("no rows"));
    CHECK_THROWS_WITH(parseCsv("", "q.csv", {}), Equals("q.csv: no rows"));
    s.allowEmpty = true;
    const Table t = parseCsv("x,y,z,w\n", "q.csv", s);
    CHECK(t.rows == 0);
    CHECK(t.cols == 4);
    CHECK(t.values.empty());
}

TEST_CASE("reading files: missing file, directory, stdin name", "[cli]") {
    TempDir dir;
    const std::string missing = dir.file("nope.csv");
    CHECK_THROWS_AS(readTable(missing, {}), quatvk::InputError);
    CHECK_THROWS_WITH(readTable(missing, {}), Contains(missing) && Contains("No such file or directory"));
    CHECK_THROWS_WITH(readTable(dir.path.string(), {}), Contains(dir.path.string()) && Contains("directory"));

    const std::string path = dir.file("p.csv");
    writeBytes(path, "1 2 3\n4 5\n");
    CHECK_THROWS_WITH(readTable(path, spec({3})), Equals(path + ":2: expected 3 columns (as in line 1), got 2"));
}

TEST_CASE("atomic writes", "[cli]") {
    TempDir dir;
    const std::vector<double> v{1, 2, 3, 4, 5, 6};

    SECTION("no temporary files remain after success, an existing file is replaced") {
        const std::string csv = dir.file("out.csv");
        const std::string npy = dir.file("out.npy");
        writeBytes(csv, "old contents\n");
        writeTable(csv, 2, 3, v);
        writeTable(npy, 3, 2, v);
        writeTable(npy, 3, 2, std::span<const float>(std::vector<float>(v.begin(), v.end())));
        auto names = dir.entries();
        std::sort(names.begin(), names.end());
        CHECK(names == std::vector<std::string>{"out.csv", "out.npy"});
        CHECK(readBytes(csv) == "1,2,3\n4,5,6\n");
        CHECK(readTable(npy, spec({2})).values == v);
    }
    SECTION("a missing directory throws and leaves nothing") {
        const std::string path = dir.file("missing/out.csv");
        CHECK_THROWS_AS(writeTable(path, 2, 3, v), quatvk::Error);
        CHECK_THROWS_WITH(writeTable(path, 2, 3, v), Contains(path) && Contains("No such file or directory"));
        CHECK_THROWS_WITH(writeTable(dir.file("missing/out.npy"), 2, 3, v), Contains("out.npy"));
        CHECK(dir.entries().empty());
        CHECK(!fs::exists(dir.path / "missing"));
    }
    SECTION("an existing target is untouched when the write fails") {
        const std::string path = dir.file("keep.csv");
        writeBytes(path, "precious\n");
        // A size mismatch is detected before anything is written.
        CHECK_THROWS_AS(writeTable(path, 3, 3, v), quatvk::InvalidArgument);
        // The target is a directory: cannot be replaced.
        fs::create_directory(dir.path / "sub.csv");
        CHECK_THROWS_WITH(writeTable(dir.file("sub.csv"), 2, 3, v), Contains("sub.csv"));
        CHECK(readBytes(path) == "precious\n");
        auto names = dir.entries();
        std::sort(names.begin(), names.end());
        CHECK(names == std::vector<std::string>{"keep.csv", "sub.csv"});
        CHECK(fs::is_empty(dir.path / "sub.csv"));
    }
    SECTION("a symbolic link: the file it points to is replaced, the link stays") {
        const std::string real = dir.file("real.csv");
        const std::string link = dir.file("link.csv");
        writeBytes(real, "old\n");
        fs::create_symlink(real, link);
        writeTable(link, 1, 2, std::span<const double>(v.data(), 2));
        CHECK(fs::is_symlink(link));
        CHECK(readBytes(real) == "1,2\n");
        CHECK(dir.entries().size() == 2);
    }
    SECTION("special files are written in place") {
        if (fs::exists("/dev/null")) {
            writeTable("/dev/null", 2, 3, v);
            CHECK(fs::is_character_file("/dev/null"));
        }
    }
    SECTION("non-finite values and large tables are written") {
        const std::vector<double> odd{std::nan(""), std::numeric_limits<double>::infinity(),
                                      -std::numeric_limits<double>::infinity(), -0.0};
        const std::string path = dir.file("odd.csv");
        writeTable(path, 1, 4, odd);
        ReadSpec s = spec({4});
        s.allowNaN = true;
        const Table t = readTable(path, s);
        CHECK(std::isnan(t.at(0, 0)));
        CHECK(std::isinf(t.at(0, 1)));
        CHECK(std::signbit(t.at(0, 3)));

        std::vector<double> big(300000 * 4);
        for (std::size_t i = 0; i < big.size(); ++i) big[i] = static_cast<double>(i) * 0.25;
        const std::string bigPath = dir.file("big.csv");
        writeTable(bigPath, 300000, 4, big);  // more than one 1 MiB chunk
        const Table b = readTable(bigPath, spec({4}));
        CHECK(b.values == big);
        const std::string bigNpy = dir.file("big.npy");
        writeTable(bigNpy, 300000, 4, big);
        CHECK(readTable(bigNpy, spec({4})).values == big);
    }
}
