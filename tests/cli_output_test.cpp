// The tool's one output writer (host/cli/io/output.*): closed or redirected stdout, write errors,
// special files, /dev/stdout appending, modes, read-only targets, symbolic links, and the named
// temporary fallback. Every case runs the real binary through /bin/sh.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <sys/stat.h>
#include <sys/wait.h>

#include "support.hpp"

namespace fs = std::filesystem;
using quatvk_test::readFile;
using quatvk_test::tempDir;
using quatvk_test::writeFile;

namespace {

struct Run {
    int rc = -1;
    std::string err;
};

/// Runs CMD with /bin/sh in `dir`; $Q is the quatvk binary. stderr of the whole command goes
/// to dir/.err (so CMD can redirect or close stdout as it likes).
Run sh(const std::string& dir, const std::string& cmd) {
    const std::string full = "cd '" + dir + "' && Q='" QUATVK_CLI_PATH "' && export Q && { " + cmd + " ; } 2>.err";
    const int status = std::system(full.c_str());
    Run r;
    r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.err = readFile(dir + "/.err");
    fs::remove(dir + "/.err");
    return r;
}

std::vector<std::string> entries(const std::string& dir) {
    std::vector<std::string> out;
    for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
    std::sort(out.begin(), out.end());
    return out;
}

unsigned modeOf(const std::string& path) {
    struct stat st {};
    REQUIRE(::stat(path.c_str(), &st) == 0);
    return st.st_mode & 07777;
}

const std::string kQ = "0,0,0,1\n0,0,1,0\n";
const std::string kMatrix = "1,0,0,0,1,0,0,0,1\n-1,0,0,0,-1,0,0,0,1\n";

/// dir with q.csv (the two quaternions), a.csv/b.csv (four points, b = a), big.csv (300 rows).
std::string setup(const std::string& tag) {
    std::string dir = tempDir(tag);
    writeFile(dir, "q.csv", kQ);
    writeFile(dir, "pairs.csv", "0,0,0,1,0,0,1,0,0.5\n");
    writeFile(dir, "a.csv", "0 0 0\n1 0 0\n0 1 0\n0 0 1\n");
    writeFile(dir, "b.csv", "0 0 0\n1 0 0\n0 1 0\n0 0 1\n");
    std::string big;
    for (int i = 0; i < 300; ++i) big += "0.1,0.2,0.3," + std::to_string(1 + i) + "\n";
    writeFile(dir, "big.csv", big);
    return dir;
}

const std::vector<std::string> kInputs{"a.csv", "b.csv", "big.csv", "pairs.csv", "q.csv"};

std::vector<std::string> plus(std::vector<std::string> v, std::vector<std::string> more) {
    v.insert(v.end(), more.begin(), more.end());
    std::sort(v.begin(), v.end());
    return v;
}

}  // namespace

TEST_CASE("cli output: a closed stdout does not take the output file", "[cli][gpu]") {
    const std::string dir = setup("out_closed");
    // The GPU path and the CPU path, CSV and .npy, tables and JSON.
    for (const std::string dev : {"", " --device cpu"}) {
        INFO("device option: '" << dev << "'");
        auto r = sh(dir, "$Q convert --from quat --to matrix -i q.csv -o out.csv" + dev + " >&-");
        CHECK(r.rc == 0);
        CHECK(readFile(dir + "/out.csv") == kMatrix);
        r = sh(dir, "$Q convert --from quat --to matrix -i q.csv -o out.npy" + dev + " >&-");
        CHECK(r.rc == 0);
        CHECK(readFile(dir + "/out.npy").substr(0, 6) == "\x93NUMPY");
        r = sh(dir, "$Q align --src a.csv --dst b.csv --json -o out.json" + dev + " >&-");
        CHECK(r.rc == 0);
        CHECK_THAT(readFile(dir + "/out.json"), Catch::Contains("\"q\": [0, 0, 0, 1]"));
        r = sh(dir, "$Q mean -i q.csv -o mean.csv" + dev + " >&-");
        CHECK(r.rc == 0);
        CHECK(quatvk_test::numbers(readFile(dir + "/mean.csv")).size() == 4);
        r = sh(dir, "$Q rotate --quat q.csv --points a.csv -o rot.csv" + dev + " >&- 2>&-");
        CHECK(r.rc == 2);  // 2 rows of q for 4 points, stderr closed too: the exit code still says it
        CHECK_FALSE(fs::exists(dir + "/rot.csv"));
        r = sh(dir, "$Q compose -a q.csv -b q.csv -o comp.csv" + dev + " <&- >&-");
        CHECK(r.rc == 0);
        CHECK(fs::exists(dir + "/comp.csv"));
        r = sh(dir, "$Q slerp --pairs pairs.csv -o slerp.npy" + dev + " >&-");
        CHECK(r.rc == 0);
        CHECK(readFile(dir + "/slerp.npy").substr(0, 6) == "\x93NUMPY");
    }
    CHECK(entries(dir) == plus(kInputs, {"comp.csv", "mean.csv", "out.csv", "out.json", "out.npy", "slerp.npy"}));
    // Output meant for the closed stdout itself fails: exit 3, with a message.
    auto r = sh(dir, "$Q convert --from quat --to matrix -i q.csv --device cpu >&-");
    CHECK(r.rc == 3);
    CHECK_THAT(r.err, Catch::Contains("cannot write <stdout>: stdout is closed"));
    r = sh(dir, "$Q convert --from quat --to matrix -i q.csv --device cpu -o /dev/stdout >&-");
    CHECK(r.rc == 3);
    CHECK_THAT(r.err, Catch::Contains("stdout is closed"));
    // A closed stdin is not an empty input.
    r = sh(dir, "$Q convert --from quat --to matrix --device cpu -o x.csv <&-");
    CHECK(r.rc == 2);
    CHECK_THAT(r.err, Catch::Contains("cannot read <stdin>: stdin is closed"));
    CHECK_FALSE(fs::exists(dir + "/x.csv"));
}

TEST_CASE("cli output: write errors fail with exit 3 and a message, the target is left as it was", "[cli]") {
    const std::string dir = setup("out_errors");
    const char* cmds[] = {
        "$Q convert --from quat --to matrix -i q.csv --device cpu",       // CSV to stdout
        "$Q convert --from quat --to matrix -i q.csv --device cpu -o -",  // the same, spelled out
        "$Q align --src a.csv --dst b.csv --json --device cpu",           // JSON to stdout
        "$Q mean -i q.csv --device cpu",
        "$Q --help",
        "$Q convert --help",
        "$Q slerp --help",
    };
    for (const char* c : cmds) {
        INFO(c);
        auto full = sh(dir, std::string(c) + " >/dev/full");
        CHECK(full.rc == 3);
        CHECK_THAT(full.err, Catch::Contains("No space left on device"));
        auto closed = sh(dir, std::string(c) + " >&-");
        CHECK(closed.rc == 3);
        CHECK_THAT(closed.err, Catch::Contains("stdout is closed"));
    }
    // -o /dev/full: a character device, written in place; the error is reported.
    for (const char* c : {"$Q convert --from quat --to matrix -i q.csv --device cpu -o /dev/full",
                          "$Q align --src a.csv --dst b.csv --json --device cpu -o /dev/full"}) {
        auto r = sh(dir, c);
        CHECK(r.rc == 3);
        CHECK_THAT(r.err, Catch::Contains("cannot write /dev/full: No space left on device"));
    }
    // A regular file that cannot grow (RLIMIT_FSIZE, as a quota would): the old contents stay, no
    // temporary is left, with O_TMPFILE and with the named temporary.
    writeFile(dir, "keep.csv", "precious\n");
    writeFile(dir, "keep.json", "precious\n");
    for (const std::string env : {"", "QUATVK_NO_TMPFILE=1 "}) {
        INFO(env);
        auto r = sh(dir, "trap '' XFSZ; ulimit -f 1; " + env +
                             "$Q convert --from quat --to matrix -i big.csv --device cpu -o keep.csv");
        CHECK(r.rc == 3);
        CHECK_THAT(r.err, Catch::Contains("cannot write keep.csv: File too large"));
        CHECK(readFile(dir + "/keep.csv") == "precious\n");
        r = sh(dir, "trap '' XFSZ; ulimit -f 1; " + env +
                        "$Q convert --from quat --to matrix -i big.csv --device cpu -o new.npy");
        CHECK(r.rc == 3);
        CHECK_FALSE(fs::exists(dir + "/new.npy"));
        CHECK(entries(dir) == plus(kInputs, {"keep.csv", "keep.json"}));
    }
}

TEST_CASE("cli output: validate, devices and demo check stdout too", "[cli][gpu]") {
    const std::string dir = setup("out_text");
    for (const char* c : {"$Q validate --n 20 --json", "$Q validate --n 20", "$Q devices", "$Q devices --json",
                          "$Q demo --seconds 1 --performers 1 --faults 0 --no-skin --out demo-out"}) {
        INFO(c);
        auto ok = sh(dir, std::string(c) + " >/dev/null");
        CHECK(ok.rc == 0);
        auto full = sh(dir, std::string(c) + " >/dev/full");
        CHECK(full.rc == 3);
        CHECK_THAT(full.err, Catch::Contains("cannot write <stdout>: No space left on device"));
        auto closed = sh(dir, std::string(c) + " >&-");
        CHECK(closed.rc == 3);
        CHECK_THAT(closed.err, Catch::Contains("stdout is closed"));
    }
}

TEST_CASE("cli output: -o /dev/stdout, /dev/fd/N append where the shell appends", "[cli]") {
    const std::string dir = setup("out_append");
    writeFile(dir, "log", "old\n");
    auto r = sh(dir, "$Q convert --from quat --to matrix -i q.csv --device cpu -o /dev/stdout >> log");
    CHECK(r.rc == 0);
    CHECK(readFile(dir + "/log") == "old\n" + kMatrix);
    r = sh(dir, "$Q convert --from quat --to matrix -i q.csv --device cpu -o - >> log");
    CHECK(r.rc == 0);
    CHECK(readFile(dir + "/log") == "old\n" + kMatrix + kMatrix);
    r = sh(dir, "$Q align --src a.csv --dst b.csv --json --device cpu -o /dev/stdout >> log");
    CHECK(r.rc == 0);
    CHECK_THAT(readFile(dir + "/log"), Catch::StartsWith("old\n" + kMatrix + kMatrix + "[\n"));
    writeFile(dir, "log3", "three\n");
    r = sh(dir, "$Q convert --from quat --to matrix -i q.csv --device cpu -o /dev/fd/3 3>>log3");
    CHECK(r.rc == 0);
    CHECK(readFile(dir + "/log3") == "three\n" + kMatrix);
    // A descriptor the shell did not give is never one the tool opened itself.
    r = sh(dir, "$Q convert --from quat --to matrix -i q.csv --device cpu -o /dev/fd/7");
    CHECK(r.rc == 3);
    CHECK_THAT(r.err, Catch::Contains("cannot write /dev/fd/7: descriptor 7 was not open when quatvk started"));
    // '>' truncates, as the shell decided; /dev/stderr is fd 2.
    r = sh(dir, "$Q convert --from quat --to matrix -i q.csv --device cpu -o /dev/stdout > log");
    CHECK(readFile(dir + "/log") == kMatrix);
    r = sh(dir,
           "$Q convert --from quat --to matrix -i q.csv --device cpu -o /dev/stderr 2>&1 >/dev/null | cat > viaerr");
    CHECK(readFile(dir + "/viaerr") == kMatrix);
}

TEST_CASE("cli output: special files are written in place, never replaced", "[cli]") {
    const std::string dir = setup("out_special");
    REQUIRE(::mkfifo((dir + "/fifo").c_str(), 0644) == 0);
    auto r =
        sh(dir,
           "cat fifo > got & $Q convert --from quat --to matrix -i q.csv --device cpu -o fifo; rc=$?; wait; exit $rc");
    CHECK(r.rc == 0);
    CHECK(readFile(dir + "/got") == kMatrix);
    r = sh(dir, "cat fifo > got & $Q align --src a.csv --dst b.csv --json --device cpu -o fifo; rc=$?; wait; exit $rc");
    CHECK(r.rc == 0);
    CHECK_THAT(readFile(dir + "/got"), Catch::Contains("\"flags\": 0"));
    struct stat st {};
    REQUIRE(::lstat((dir + "/fifo").c_str(), &st) == 0);
    CHECK(S_ISFIFO(st.st_mode));
    r = sh(dir, "$Q align --src a.csv --dst b.csv --json --device cpu -o /dev/null");
    CHECK(r.rc == 0);
    REQUIRE(::lstat("/dev/null", &st) == 0);
    CHECK(S_ISCHR(st.st_mode));
    CHECK(entries(dir) == plus(kInputs, {"fifo", "got"}));
}

TEST_CASE("cli output: modes are kept, read-only targets and dangling links refused, links written through", "[cli]") {
    const std::string dir = setup("out_modes");
    const std::string conv = "$Q convert --from quat --to matrix -i q.csv --device cpu -o ";
    for (const std::string env : {"", "QUATVK_NO_TMPFILE=1 "}) {
        INFO(env);
        // Replacing an existing file keeps its permission bits.
        for (unsigned mode : {0600u, 0640u, 0604u}) {
            writeFile(dir, "m.csv", "old\n");
            REQUIRE(::chmod((dir + "/m.csv").c_str(), mode) == 0);
            CHECK(sh(dir, env + conv + "m.csv").rc == 0);
            CHECK(readFile(dir + "/m.csv") == kMatrix);
            CHECK(modeOf(dir + "/m.csv") == mode);
            CHECK(sh(dir, env + "$Q align --src a.csv --dst b.csv --json --device cpu -o m.csv").rc == 0);
            CHECK(modeOf(dir + "/m.csv") == mode);
        }
        fs::remove(dir + "/m.csv");
        // A new file gets 0666 less the umask.
        CHECK(sh(dir, "umask 027; " + env + conv + "new.csv").rc == 0);
        CHECK(modeOf(dir + "/new.csv") == 0640u);
        CHECK(sh(dir, "umask 022; " + env + "$Q mean -i q.csv --device cpu -o new.npy").rc == 0);
        CHECK(modeOf(dir + "/new.npy") == 0644u);
        fs::remove(dir + "/new.csv");
        fs::remove(dir + "/new.npy");
        // A read-only target is refused (also for root, who could write it), and left alone.
        writeFile(dir, "ro.csv", "keep\n");
        REQUIRE(::chmod((dir + "/ro.csv").c_str(), 0444) == 0);
        auto r = sh(dir, env + conv + "ro.csv");
        CHECK(r.rc == 3);
        CHECK_THAT(r.err, Catch::Contains("cannot write ro.csv: the file is read-only (mode 0444)"));
        CHECK(readFile(dir + "/ro.csv") == "keep\n");
        fs::remove(dir + "/ro.csv");
        // A symbolic link is written through: the file it points to is replaced (its mode kept),
        // the link stays a link.
        writeFile(dir, "real.csv", "old\n");
        REQUIRE(::chmod((dir + "/real.csv").c_str(), 0600) == 0);
        fs::create_symlink("real.csv", dir + "/link.csv");
        CHECK(sh(dir, env + conv + "link.csv").rc == 0);
        CHECK(fs::is_symlink(dir + "/link.csv"));
        CHECK(readFile(dir + "/real.csv") == kMatrix);
        CHECK(modeOf(dir + "/real.csv") == 0600u);
        // A dangling link is refused: no file is created through it.
        fs::create_symlink("missing.csv", dir + "/dangling.csv");
        r = sh(dir, env + conv + "dangling.csv");
        CHECK(r.rc == 3);
        CHECK_THAT(r.err, Catch::Contains("symbolic link to 'missing.csv', which does not exist"));
        CHECK(fs::is_symlink(dir + "/dangling.csv"));
        CHECK_FALSE(fs::exists(dir + "/missing.csv"));
        // A directory, or a missing directory: exit 3, nothing created.
        fs::create_directory(dir + "/sub");
        r = sh(dir, env + conv + "sub");
        CHECK(r.rc == 3);
        CHECK_THAT(r.err, Catch::Contains("cannot write sub: Is a directory"));
        r = sh(dir, env + conv + "nodir/out.csv");
        CHECK(r.rc == 3);
        CHECK_THAT(r.err, Catch::Contains("cannot write nodir/out.csv: No such file or directory"));
        CHECK(entries(dir) == plus(kInputs, {"dangling.csv", "link.csv", "real.csv", "sub"}));
        for (const char* n : {"dangling.csv", "link.csv", "real.csv", "sub"}) fs::remove(dir + "/" + n);
    }
}

TEST_CASE("cli output: a read-only file system is named as the cause, not the file's mode", "[cli]") {
    const std::string dir = setup("out_rofs");
    // A private mount namespace (unshare -rm: no privileges needed where user namespaces are on)
    // with a tmpfs holding an existing, writable-mode file, then remounted read-only.
    if (sh(dir, "unshare -rm true").rc != 0) {
        WARN("unshare -rm is not available here: the read-only file system case is not checked");
        return;
    }
    fs::create_directory(dir + "/ro");
    const std::string mount =
        "unshare -rm sh -c 'mount -t tmpfs -o size=1m none ro && echo keep > ro/out.json && "
        "chmod 0644 ro/out.json && mount -o remount,ro ro && ";
    for (const std::string cmd : {"$Q align --src a.csv --dst b.csv --json --device cpu -o ro/out.json",
                                  "$Q convert --from quat --to matrix -i q.csv --device cpu -o ro/out.json",
                                  "$Q convert --from quat --to matrix -i q.csv --device cpu -o ro/new.csv"}) {
        INFO(cmd);
        auto r = sh(dir, mount + cmd + "; rc=$?; cat ro/out.json >&2; exit $rc'");
        CHECK(r.rc == 3);
        CHECK_THAT(r.err, Catch::Contains("Read-only file system"));
        CHECK(r.err.find("mode 0644") == std::string::npos);
        CHECK_THAT(r.err, Catch::EndsWith("keep\n"));  // left as it was
    }
}
