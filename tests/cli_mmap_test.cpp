// Memory-mapped float32 .npy inputs of the element-wise commands: the
// mapped path gives the same rows, messages and output bytes as read() (QUATVK_NPY_MMAP=0), for
// odd header lengths, v1/v2/v3 headers, N = 0, 1, odd N and many chunks; the device imports the
// mapped pages (counted); the pages of chunks already read leave the process; a file truncated
// while mapped ends the tool with a message, exit 2 and no output or temporary left, whichever
// thread touches the missing page; other SIGBUS faults still kill the process.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <span>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include "commands.hpp"
#include "io/mapped_file.hpp"
#include "io/table.hpp"
#include "quatvk/ops.hpp"
#include "support.hpp"
#include "vk/vk.hpp"

namespace fs = std::filesystem;
using namespace quatvk;
using namespace quatvk::cli;
using quatvk_test::readFile;
const auto entries = quatvk_test::dirEntries;
using quatvk_test::runCliEnv;
using quatvk_test::tempDir;
using quatvk_test::writeFile;

namespace {

/// The reader's switch back to its default when a test ends.
struct MmapSwitch {
    explicit MmapSwitch(int on) { setNpyMmapForTesting(on); }
    ~MmapSwitch() { setNpyMmapForTesting(-1); }
};

/// A .npy file of `vals` (rows x cols float32, C order) with a header of exactly `headerLen`
/// bytes after a preamble of format `major` (1: 10 bytes, 2 and 3: 12), so that the data starts
/// at any offset, aligned or not (numpy itself pads to 64; other writers need not).
std::string npyBytes(const std::vector<float>& vals, std::size_t rows, std::size_t cols, std::size_t headerLen,
                     int major = 1, bool oneDim = false) {
    std::string dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + std::to_string(rows) +
                       (oneDim ? ",), }" : ", " + std::to_string(cols) + "), }");
    REQUIRE(dict.size() + 1 <= headerLen);
    dict.append(headerLen - dict.size() - 1, ' ');
    dict += '\n';
    std::string out = "\x93NUMPY";
    out += char(major);
    out += '\0';
    const std::size_t lenBytes = major == 1 ? 2 : 4;
    for (std::size_t i = 0; i < lenBytes; ++i) out += char((headerLen >> (8 * i)) & 0xff);
    out += dict;
    out.append(reinterpret_cast<const char*>(vals.data()), vals.size() * sizeof(float));
    return out;
}

std::vector<float> randomQuatFloats(std::size_t n, unsigned seed) {
    std::vector<float> v;
    v.reserve(n * 4);
    for (const Quat& q : quatvk_test::randomQuats(n, seed)) v.insert(v.end(), {q.x, q.y, q.z, q.w});
    return v;
}

ReadSpec quatSpec() { return {{4}, false, true, "quaternions (x,y,z,w)", true}; }

struct Chunks {
    std::vector<float> values;
    std::vector<std::size_t> rows, firsts;
    bool allInMapping = true;
    std::string error;
};

/// Reads `path` chunk after chunk; the chunks' floats joined, each chunk's rows and first row,
/// and whether each chunk's Table::f32 lay in the reader's mapping.
Chunks readAll(const std::string& path, std::size_t chunk, const ReadSpec& spec = quatSpec()) {
    Chunks c;
    try {
        TableReader rd(path, spec);
        const std::span<const char> m = rd.mapping();
        Table t;
        while (rd.next(t, chunk)) {
            c.rows.push_back(t.rows);
            c.firsts.push_back(t.firstRow);
            const char* p = reinterpret_cast<const char*>(t.f32.data());
            c.allInMapping =
                c.allInMapping && !m.empty() && p >= m.data() && p + t.f32.size_bytes() <= m.data() + m.size();
            for (std::size_t r = 0; r < t.rows; ++r)
                for (std::size_t k = 0; k < t.cols; ++k) c.values.push_back(float(t.at(r, k)));
        }
    } catch (const std::exception& e) {
        c.error = e.what();
    }
    return c;
}

bool sameFloats(const std::vector<float>& a, const std::vector<float>& b) {
    return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
}

/// Resident bytes of the mapping that starts at `p` (/proc/self/smaps "Rss:").
std::size_t residentBytes(const void* p) {
    std::ifstream smaps("/proc/self/smaps");
    std::string line;
    char start[32];
    std::snprintf(start, sizeof start, "%lx-", static_cast<unsigned long>(reinterpret_cast<std::uintptr_t>(p)));
    bool inIt = false;
    while (std::getline(smaps, line)) {
        if (!line.empty() && std::isxdigit(static_cast<unsigned char>(line[0])) &&
            line.find('-') != std::string::npos && line.find(' ') > line.find('-'))
            inIt = line.rfind(start, 0) == 0;
        if (inIt && line.rfind("Rss:", 0) == 0) return std::stoull(line.substr(4)) * 1024;
    }
    return std::numeric_limits<std::size_t>::max();
}

}  // namespace

TEST_CASE("npy mmap: a float32 .npy is mapped, chunks are views of it, read pages are released", "[cli]") {
    const std::string dir = tempDir("mmap_reader");
    const std::size_t n = 1500000;  // 24 MB: 92 chunks of 16,384 rows
    const auto v = randomQuatFloats(n, 3);
    writeTable(dir + "/q.npy", n, 4, std::span<const float>(v));
    {
        TableReader rd(dir + "/q.npy", quatSpec());
        const std::span<const char> m = rd.mapping();
        REQUIRE(m.size() == fs::file_size(dir + "/q.npy"));
        CHECK(liveMappingsForTesting() == 1);
        Table t;
        std::size_t k = 0, worst = 0;
        const std::size_t chunk = 16384, chunkBytes = chunk * 16;
        while (rd.next(t, chunk)) {
            // In place: the chunk's floats are the file's bytes at the header's end (128) onward.
            CHECK(reinterpret_cast<const char*>(t.f32.data()) == m.data() + 128 + k * chunkBytes);
            std::vector<Quat> store;
            const auto q = quatsView(t, store);
            CHECK(static_cast<const void*>(q.data()) == static_cast<const void*>(t.f32.data()));  // no copy either
            CHECK(store.empty());
            if (k >= 2) worst = std::max(worst, residentBytes(m.data()));
            ++k;
        }
        CHECK(k == (n + chunk - 1) / chunk);
        // Resident: about the chunk being read (the page cache may map it in folios of up to
        // 2 MiB), not the 24 MB read so far.
        CHECK(worst <= 2 * chunkBytes + (std::size_t(4) << 20));
        CHECK(residentBytes(m.data()) <= 65536);  // all of it released at the end
    }
    CHECK(liveMappingsForTesting() == 0);

    // Off: the same values and rows, through read().
    const Chunks on = readAll(dir + "/q.npy", 16384);
    Chunks off;
    {
        MmapSwitch sw(0);
        off = readAll(dir + "/q.npy", 16384);
        TableReader rd(dir + "/q.npy", quatSpec());
        CHECK(rd.mapping().empty());
    }
    CHECK(on.error.empty());
    CHECK(on.allInMapping);
    CHECK_FALSE(off.allInMapping);
    CHECK(sameFloats(on.values, v));
    CHECK(sameFloats(off.values, v));
    CHECK(on.rows == off.rows);
    CHECK(on.firsts == off.firsts);

    // float64, CSV, stdin-like inputs and float32 read as doubles (slerp pairs): the doubles are
    // read from the mapping for '<f4', the rest with read().
    std::vector<double> d(v.begin(), v.end());
    writeTable(dir + "/d.npy", n, 4, std::span<const double>(d));
    {
        TableReader rd(dir + "/d.npy", quatSpec());
        CHECK(rd.mapping().empty());
    }
    ReadSpec doubles = quatSpec();
    doubles.float32 = false;
    const Chunks dOn = readAll(dir + "/q.npy", 5000, doubles);
    Chunks dOff;
    {
        MmapSwitch sw(0);
        dOff = readAll(dir + "/q.npy", 5000, doubles);
    }
    CHECK(dOn.error.empty());
    CHECK(sameFloats(dOn.values, dOff.values));
}

TEST_CASE("npy mmap: odd header lengths, v1 v2 v3 headers, N = 0, 1, odd N, many chunks read as read() does", "[cli]") {
    const std::string dir = tempDir("mmap_headers");
    struct Header {
        std::size_t len;
        int major;
    };
    // Data at 80, 87 (not float aligned: copied), 96, 100, 128, 130, 4096 (a page), 4098, 140 (v2), 200 (v3).
    const Header headers[] = {{70, 1},  {77, 1},   {86, 1},   {90, 1},  {118, 1},
                              {120, 1}, {4086, 1}, {4088, 1}, {128, 2}, {188, 3}};
    for (const Header& h : headers) {
        for (std::size_t n : {std::size_t(0), std::size_t(1), std::size_t(5), std::size_t(1023), std::size_t(70001)}) {
            const auto v = randomQuatFloats(n, unsigned(n + h.len));
            const std::string name =
                "h" + std::to_string(h.len) + "_" + std::to_string(h.major) + "_" + std::to_string(n) + ".npy";
            writeFile(dir, name, npyBytes(v, n, 4, h.len, h.major));
            for (std::size_t chunk :
                 {std::size_t(1), std::size_t(4), std::size_t(4096), std::numeric_limits<std::size_t>::max()}) {
                if (chunk == 1 && n > 1023) continue;
                INFO(name << ", chunks of " << chunk);
                const Chunks on = readAll(dir + "/" + name, chunk);
                Chunks off;
                {
                    MmapSwitch sw(0);
                    off = readAll(dir + "/" + name, chunk);
                }
                CHECK(on.error == off.error);
                CHECK(on.error.empty());
                CHECK(sameFloats(on.values, v));
                CHECK(sameFloats(off.values, v));
                CHECK(on.rows == off.rows);
                CHECK(on.firsts == off.firsts);
                // In the mapping wherever the data is float aligned (87 and 130 are not: then a copy).
                if (n > 0) CHECK(on.allInMapping == ((h.len + (h.major == 1 ? 10 : 12)) % 4 == 0));
            }
        }
    }
    // A 1-D float32 array (N x 1) of 3 values.
    writeFile(dir, "one.npy", npyBytes({1.5f, -2.0f, 3.25f}, 3, 1, 118, 1, true));
    ReadSpec any{{}, false, false, "", true};
    const Chunks one = readAll(dir + "/one.npy", 2, any);
    CHECK(one.error.empty());
    CHECK(sameFloats(one.values, {1.5f, -2.0f, 3.25f}));
    CHECK(one.allInMapping);

    // Messages are those of read(): a short file before any row (its size against the header,
    // before mapping), trailing bytes, a non-finite value named by row and column.
    const auto v = randomQuatFloats(100, 9);
    const std::string good = npyBytes(v, 100, 4, 118);
    writeFile(dir, "short.npy", good.substr(0, good.size() - 3));
    writeFile(dir, "long.npy", good + "xyz");
    std::vector<float> bad = v;
    bad[4 * 57 + 2] = std::numeric_limits<float>::infinity();
    writeFile(dir, "inf.npy", npyBytes(bad, 100, 4, 118));
    for (const char* name : {"short.npy", "long.npy", "inf.npy"}) {
        INFO(name);
        const Chunks on = readAll(dir + "/" + name, 16);
        Chunks off;
        {
            MmapSwitch sw(0);
            off = readAll(dir + "/" + name, 16);
        }
        CHECK_FALSE(on.error.empty());
        CHECK(on.error == off.error);
    }
    CHECK_THAT(readAll(dir + "/short.npy", 16).error, Catch::Contains("truncated .npy file"));
    CHECK_THAT(readAll(dir + "/inf.npy", 16).error, Catch::Contains("inf.npy:row 58, column 3: non-finite value"));
    CHECK(liveMappingsForTesting() == 0);
}

TEST_CASE("npy mmap: the mapped input is imported by the device, not copied", "[gpu][import]") {
    auto& ctx = quatvk_test::gpu();
    auto& impl = quatvk::detail::implOf(ctx);
    if (!impl.dev.hostImport) SUCCEED("no VK_EXT_external_memory_host on this device: nothing to import");
    const std::string dir = tempDir("mmap_import");
    const std::size_t n = 200000, chunk = 65536;
    const auto v = randomQuatFloats(n, 5);
    writeTable(dir + "/q.npy", n, 4, std::span<const float>(v));
    std::vector<Quat> ref(n);
    {
        const std::span<const Quat> src(reinterpret_cast<const Quat*>(v.data()), n);
        gpu::normalize(ctx, src, ref);
    }
    TableReader rd(dir + "/q.npy", quatSpec());
    const std::span<const char> m = rd.mapping();
    REQUIRE_FALSE(m.empty());
    Table t;
    std::vector<Quat> out, store;
    std::size_t chunks = 0, big = 0;
    const std::uint64_t imports0 = impl.counters.hostImports, fallbacks0 = impl.counters.hostImportFallbacks;
    while (rd.next(t, chunk)) {
        const auto q = quatsView(t, store);
        REQUIRE(reinterpret_cast<const char*>(q.data()) >= m.data());
        REQUIRE(reinterpret_cast<const char*>(q.data() + q.size()) <= m.data() + m.size());
        std::vector<Quat> o(q.size());
        gpu::normalize(ctx, q, o);
        out.insert(out.end(), o.begin(), o.end());
        ++chunks;
        big += q.size_bytes() >= impl.tuning.importMinBytes;  // (smaller inputs are copied: cheaper)
    }
    REQUIRE(out.size() == n);
    CHECK(std::memcmp(out.data(), ref.data(), n * sizeof(Quat)) == 0);
    if (impl.dev.hostImport) {
        // Every chunk's input of 64 KiB or more is the file's pages (page-rounded, bound at offset 128 + 1 MiB k).
        CHECK(chunks == 4);
        CHECK(big == 3);
        CHECK(impl.counters.hostImports - imports0 >= big);
        CHECK(impl.counters.hostImportFallbacks - fallbacks0 == 0);
    }
}

TEST_CASE("npy mmap: quatvk convert, compose, rotate, slerp give the same bytes mapped and read", "[cli][gpu]") {
    const std::string dir = tempDir("mmap_cli");
    const std::string d = "'" + dir + "/";
    // Quaternions of N rows: N = 1, 7, 65537 (one more than a chunk), 200003 (several chunks).
    for (std::size_t n : {std::size_t(1), std::size_t(7), std::size_t(65537), std::size_t(200003)}) {
        const auto v = randomQuatFloats(n, unsigned(n));
        writeFile(dir, "q" + std::to_string(n) + ".npy", npyBytes(v, n, 4, 118));
        writeFile(dir, "u" + std::to_string(n) + ".npy", npyBytes(v, n, 4, 122));  // data at 132: no 16-byte alignment
    }
    // Matrices, rotation vectors, axis-angle rows, points and pairs from the quaternions.
    REQUIRE(runCliEnv("", "convert --from quat --to matrix -i " + d + "q65537.npy' -o " + d + "m.npy'").rc == 0);
    REQUIRE(runCliEnv("", "convert --from quat --to rotvec -i " + d + "q65537.npy' -o " + d + "r.npy'").rc == 0);
    REQUIRE(runCliEnv("", "convert --from quat --to axis-angle -i " + d + "q65537.npy' -o " + d + "a.npy'").rc == 0);
    {
        const auto v = randomQuatFloats(65537, 77);
        std::vector<float> p9;
        for (std::size_t i = 0; i + 1 < 65537; i += 2) {
            p9.insert(p9.end(), v.begin() + 4 * i, v.begin() + 4 * i + 8);
            p9.push_back(float(i % 11) / 10.0f);
        }
        writeFile(dir, "pairs.npy", npyBytes(p9, p9.size() / 9, 9, 118));
    }
    std::vector<std::string> cmds;
    for (std::size_t n : {std::size_t(1), std::size_t(7), std::size_t(65537), std::size_t(200003)})
        for (const char* f : {"q", "u"})
            for (const char* out : {"out.npy", "out.csv", "-"}) {
                if ((n == 200003 || *f == 'u') && std::string(out) != "out.npy")
                    continue;  // (time: CSV of 1.8M numbers)
                cmds.push_back("convert --from quat --to matrix -i " + d + f + std::to_string(n) + ".npy' -o " +
                               (std::string(out) == "-" ? std::string("-") : d + out + "'"));
            }
    for (const char* from : {"matrix", "rotvec", "axis-angle"}) {
        const std::string file = std::string(from) == "matrix" ? "m" : std::string(from) == "rotvec" ? "r" : "a";
        cmds.push_back(std::string("convert --from ") + from + " --to quat -i " + d + file + ".npy' -o " + d +
                       "out.npy'");
        cmds.push_back(std::string("convert --from ") + from + " --to euler --seq ZYX --degrees -i " + d + file +
                       ".npy' -o " + d + "out.csv'");
    }
    cmds.push_back("convert --from rotvec --to quat --degrees -i " + d + "r.npy' -o " + d + "out.npy'");
    cmds.push_back("convert --from quat --to matrix --device cpu -i " + d + "q65537.npy' -o " + d + "out.npy'");
    cmds.push_back("convert --from quat --to matrix --device auto -i " + d + "q200003.npy' -o " + d + "out.npy'");
    cmds.push_back("convert --from quat --to matrix --check -i " + d + "q65537.npy' -o " + d + "out.npy'");
    cmds.push_back("compose -a " + d + "q65537.npy' -b " + d + "u65537.npy' -o " + d + "out.npy'");
    cmds.push_back("compose -a " + d + "q1.npy' -b " + d + "q200003.npy' -o " + d + "out.npy'");
    cmds.push_back("compose -a " + d + "q65537.npy' -b " + d + "q1.npy' -o " + d + "out.csv'");
    cmds.push_back("compose -a " + d + "q7.npy' -b " + d + "q65537.npy' -o " + d + "out.npy'");  // a mismatch: exit 2
    cmds.push_back("rotate --quat " + d + "q65537.npy' --points " + d + "r.npy' -o " + d + "out.npy'");
    cmds.push_back("rotate --quat " + d + "q1.npy' --points " + d + "r.npy' -o " + d + "out.csv'");
    cmds.push_back("slerp --pairs " + d + "pairs.npy' -o " + d + "out.npy'");
    cmds.push_back("slerp --pairs " + d + "pairs.npy' --nlerp -o " + d + "out.csv'");
    for (const std::string& cmd : cmds) {
        for (const char* chunkRows : {"", "QUATVK_CHUNK_ROWS=4099 "}) {
            bool big = false;
            for (const char* f : {"65537.npy'", "200003.npy'", "/r.npy'", "/m.npy'", "/a.npy'", "pairs.npy'"})
                big = big || cmd.find(f) != std::string::npos;
            if (*chunkRows && !big) continue;  // a single chunk either way
            INFO(chunkRows << cmd);
            auto run = [&](const char* mmap) {
                fs::remove(dir + "/out.npy");
                fs::remove(dir + "/out.csv");
                auto r = runCliEnv(std::string(chunkRows) + mmap, cmd);
                std::string bytes = r.out;
                for (const char* out : {"/out.npy", "/out.csv"})
                    if (fs::exists(dir + out)) bytes += std::string(out) + readFile(dir + out);
                return std::make_pair(r, bytes);
            };
            const auto [on, onBytes] = run("QUATVK_NPY_MMAP=1");
            const auto [off, offBytes] = run("QUATVK_NPY_MMAP=0");
            CHECK(on.rc == off.rc);
            CHECK(on.err == off.err);
            CHECK(onBytes.size() == offBytes.size());
            CHECK(onBytes == offBytes);
            CHECK(on.rc == (cmd.find("compose -a " + d + "q7.npy") == 0 ? 2 : 0));
        }
    }
}

namespace {

/// Starts quatvk with `args` in `dir` and the environment plus `extra` (quatvk_test::spawnCli).
pid_t spawn(const std::string& dir, const std::vector<std::string>& args, const std::vector<std::string>& extra) {
    return quatvk_test::spawnCli(dir, args, extra);
}

}  // namespace

namespace {

/// Whether some lease is being broken (/proc/locks: "LEASE  BREAKING").
bool leaseBreaking() {
    std::ifstream locks("/proc/locks");
    std::string line;
    while (std::getline(locks, line))
        if (line.find("LEASE") != std::string::npos && line.find("BREAKING") != std::string::npos) return true;
    return false;
}

}  // namespace

TEST_CASE("npy mmap: an input truncated while mapped ends the tool with a message, exit 2, nothing left",
          "[cli][gpu]") {
    const std::string dir = tempDir("mmap_shrink");
    const std::size_t n = 40000;  // 640 KB of quaternions, 480 KB of points
    const auto v = randomQuatFloats(n, 21);
    std::vector<float> r;
    for (std::size_t i = 0; i < n; ++i) r.insert(r.end(), {0.1f + 1e-6f * float(i), -0.2f, 0.3f});
    struct Case {
        std::string name, stop, from, device;
        bool named, existing, lease;
    };
    // Under the lease (the default where it can be taken) the truncation waits; the reader finds
    // the lease being broken before its next chunk and stops with an input error. Without it
    // (QUATVK_TEST_NPY_LEASE=0) the truncation happens at once and the reader's next touch (its
    // copy of the chunk, on the main thread) faults: the SIGBUS handler's message.
    // before:K: the reader stops before chunk K is touched. after:K of rotate's points: chunk K
    // was checked, the tool does not look at points again, and under the lease the next touch
    // is the device's, reading the imported pages on lavapipe's threads (where SIGBUS is
    // blocked: a fault there would kill the process with no message).
    const Case cases[] = {
        {"lease: before chunk 1, O_TMPFILE output, target exists", "before:1", "quat", "", false, true, true},
        {"lease: before chunk 2, named temporary, new target", "before:2", "quat", "", true, false, true},
        {"lease: after chunk 1 of the points, the device reads them", "after:1:p.npy", "points", "", true, true, true},
        {"lease: after chunk 0 of the points, lavapipe on 3 threads", "after:0:p.npy", "points", "", false, false,
         true},
        {"no lease: before the first chunk", "before:0", "quat", "", false, false, false},
        {"no lease: before chunk 1, O_TMPFILE output, target exists", "before:1", "quat", "", false, true, false},
        {"no lease: before chunk 1, named temporary, target exists", "before:1", "quat", "", true, true, false},
        {"no lease: before chunk 2, named temporary, new target", "before:2", "quat", "", true, false, false},
        {"no lease: before chunk 1, --device cpu", "before:1", "quat", "cpu", true, true, false},
        {"no lease: after chunk 1 of the points", "after:1:p.npy", "points", "", true, true, false},
    };
    for (const Case& c : cases) {
        INFO(c.name);
        for (const auto& e : entries(dir)) fs::remove(dir + "/" + e);
        const bool points = c.from == "points";
        const std::string in = points ? "p.npy" : "q.npy";
        writeFile(dir, in, npyBytes(points ? r : v, n, points ? 3 : 4, 118));
        if (points) writeFile(dir, "q1.npy", npyBytes({0.0f, 0.0f, 0.6f, 0.8f}, 1, 4, 118));
        if (c.existing) writeFile(dir, "out.npy", "old contents\n");
        std::vector<std::string> args = {"convert", "--from", c.from, "--to", "matrix", "-i", in, "-o", "out.npy"};
        if (points) args = {"rotate", "--quat", "q1.npy", "--points", in, "-o", "out.npy"};
        if (!c.device.empty()) args.insert(args.end(), {"--device", c.device});
        std::vector<std::string> env = {"QUATVK_TEST_STOP_NPY=" + c.stop, "QUATVK_CHUNK_ROWS=8192"};
        if (c.named) env.push_back("QUATVK_NO_TMPFILE=1");
        if (!c.lease) env.push_back("QUATVK_TEST_NPY_LEASE=0");
        if (c.name.find("3 threads") != std::string::npos) env.push_back("LP_NUM_THREADS=3");
        const pid_t pid = spawn(dir, args, env);
        int status = 0;
        REQUIRE(::waitpid(pid, &status, WUNTRACED) == pid);
        REQUIRE(WIFSTOPPED(status));
        // Stopped with the file mapped: a named temporary exists once a chunk was written.
        if (c.named && c.stop.rfind("before:0", 0) != 0 && c.stop.rfind("after:0", 0) != 0) {
            bool temp = false;
            for (const auto& e : entries(dir)) temp = temp || e.rfind(".out.npy.tmp.", 0) == 0;
            CHECK(temp);
        }
        const std::string inPath = dir + "/" + in;
        pid_t truncater = -1;
        if (c.lease) {
            // truncate(2) in a process of its own: it waits for the lease, which the stopped tool holds.
            truncater = ::fork();
            REQUIRE(truncater >= 0);
            if (truncater == 0) ::_exit(::truncate(inPath.c_str(), 128) == 0 ? 0 : 1);
            const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
            while (!leaseBreaking() && std::chrono::steady_clock::now() < deadline)
                std::this_thread::sleep_for(std::chrono::milliseconds(1));
            REQUIRE(leaseBreaking());
            CHECK(fs::file_size(inPath) > 128);  // not yet
        } else {
            REQUIRE(::truncate(inPath.c_str(), 128) == 0);  // the header alone is left
        }
        REQUIRE(::kill(pid, SIGCONT) == 0);
        REQUIRE(::waitpid(pid, &status, 0) == pid);
        REQUIRE(WIFEXITED(status));
        CHECK(WEXITSTATUS(status) == 2);
        const std::string err = readFile(dir + "/.err");
        if (c.lease)
            CHECK_THAT(err,
                       Catch::Contains(
                           in + ": the file was truncated or opened for writing by another process while being read"));
        else
            CHECK_THAT(err,
                       Catch::Contains("quatvk: error: input file '" + in + "' changed (shrank) while being read"));
        if (truncater > 0) {
            int ts = 0;
            REQUIRE(::waitpid(truncater, &ts, 0) == truncater);
            CHECK((WIFEXITED(ts) && WEXITSTATUS(ts) == 0));
        }
        CHECK(fs::file_size(inPath) == 128);
        CHECK(readFile(dir + "/.out").empty());
        std::vector<std::string> expect = {in};
        if (c.existing) expect.push_back("out.npy");
        if (points) expect.push_back("q1.npy");
        std::sort(expect.begin(), expect.end());
        CHECK(entries(dir) == expect);
        if (c.existing) CHECK(readFile(dir + "/out.npy") == "old contents\n");
    }
}

TEST_CASE("npy mmap: a SIGBUS outside the mappings still kills the process", "[cli]") {
    const std::string dir = tempDir("mmap_bus");
    writeFile(dir, "q.npy", npyBytes(randomQuatFloats(1000, 1), 1000, 4, 118));
    writeFile(dir, "other.bin", std::string(3 * 4096, 'x'));
    for (int mode : {0, 1}) {
        INFO((mode == 0 ? "raise(SIGBUS)" : "a fault in a mapping of the test's own"));
        const pid_t pid = ::fork();
        REQUIRE(pid >= 0);
        if (pid == 0) {
            struct rlimit noCore {
                0, 0
            };
            ::setrlimit(RLIMIT_CORE, &noCore);
            ::signal(SIGBUS, SIG_DFL);
            const int fd = ::open((dir + "/other.bin").c_str(), O_RDONLY);
            void* other = ::mmap(nullptr, 3 * 4096, PROT_READ, MAP_SHARED, fd, 0);
            if (fd < 0 || other == MAP_FAILED) ::_exit(120);
            TableReader rd(dir + "/q.npy", quatSpec());  // its mapping installs the handler
            if (rd.mapping().empty()) ::_exit(121);
            if (mode == 0) {
                ::raise(SIGBUS);
            } else {
                if (::truncate((dir + "/other.bin").c_str(), 10) != 0) ::_exit(122);
                volatile const char* p = static_cast<const char*>(other) + 2 * 4096;
                (void)*p;
            }
            ::_exit(0);
        }
        int status = 0;
        REQUIRE(::waitpid(pid, &status, 0) == pid);
        CHECK(WIFSIGNALED(status));
        if (WIFSIGNALED(status)) CHECK(WTERMSIG(status) == SIGBUS);
        if (WIFEXITED(status)) INFO("exit " << WEXITSTATUS(status));
        if (mode == 1) writeFile(dir, "other.bin", std::string(3 * 4096, 'x'));
    }
}
