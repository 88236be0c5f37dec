// Runs of the tool killed midway: SIGINT, SIGTERM and SIGHUP while the output is being
// written (O_TMPFILE and the named-temporary fallback) and while the input is still being read
// from a FIFO; SIGKILL while writing. Nothing may be left behind, the target keeps its old
// contents, and the exit status is 128 + the signal number.
#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "io/table.hpp"
#include "support.hpp"

namespace fs = std::filesystem;
using quatvk_test::readFile;
const auto entries = quatvk_test::dirEntries;
using quatvk_test::tempDir;
using quatvk_test::writeFile;

namespace {

/// Starts quatvk with `args` in `dir` (quatvk_test::spawnCli); `noTmpfile` sets QUATVK_NO_TMPFILE=1
/// (forces the named temporary).
pid_t spawn(const std::string& dir, const std::vector<std::string>& args, bool noTmpfile, bool ignoreHup = false) {
    return quatvk_test::spawnCli(
        dir, args, noTmpfile ? std::vector<std::string>{"QUATVK_NO_TMPFILE=1"} : std::vector<std::string>{}, ignoreHup);
}

/// Waits until `pid` holds a file open under `dir` (its output temporary: O_TMPFILE shows as
/// "DIR/#INODE (deleted)") or a named temporary ".out.csv.tmp.*" exists; false if it exited first.
bool waitForTemp(pid_t pid, const std::string& dir, bool named, const std::string& fdTarget = "") {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    const std::string fdDir = "/proc/" + std::to_string(pid) + "/fd";
    while (std::chrono::steady_clock::now() < deadline) {
        int status = 0;
        if (::waitpid(pid, &status, WNOHANG) == pid) return false;
        std::error_code ec;
        if (named) {
            for (const auto& e : fs::directory_iterator(dir, ec))
                if (e.path().filename().string().rfind(".out.csv.tmp.", 0) == 0) return true;
        } else {
            for (const auto& e : fs::directory_iterator(fdDir, ec)) {
                std::error_code ec2;
                const std::string link = fs::read_symlink(e.path(), ec2).string();
                if (ec2) continue;
                if (!fdTarget.empty() ? link == fdTarget : link.rfind(dir + "/#", 0) == 0) return true;
            }
        }
        std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    return false;
}

/// A .npy of n quaternions (float64): big enough that writing the CSV matrices takes a while.
void makeInput(const std::string& path, std::size_t n) {
    std::vector<double> v(n * 4);
    for (std::size_t i = 0; i < n; ++i) {
        v[4 * i + 0] = 0.1 + 1e-7 * double(i);
        v[4 * i + 1] = -0.2;
        v[4 * i + 2] = 0.3;
        v[4 * i + 3] = 0.9;
    }
    quatvk::cli::writeTable(path, n, 4, std::span<const double>(v));
}

}  // namespace

TEST_CASE("cli signals: SIGINT, SIGTERM, SIGHUP, SIGKILL midway through writing leave nothing behind", "[cli]") {
    const std::string dir = tempDir("signals");
    makeInput(dir + "/big.npy", 400000);  // about 45 MB of CSV output
    struct Case {
        int sig;
        bool named;
    };
    const Case cases[] = {{SIGINT, false}, {SIGTERM, false}, {SIGHUP, false}, {SIGKILL, false},
                          {SIGINT, true},  {SIGTERM, true},  {SIGHUP, true}};
    for (const Case& c : cases) {
        for (bool existing : {false, true}) {
            INFO("signal " << c.sig << (c.named ? ", named temporary" : ", O_TMPFILE")
                           << (existing ? ", target exists" : ""));
            if (existing) writeFile(dir, "out.csv", "old contents\n");
            const pid_t pid = spawn(
                dir,
                {"convert", "--from", "quat", "--to", "matrix", "--device", "cpu", "-i", "big.npy", "-o", "out.csv"},
                c.named);
            const bool writing = waitForTemp(pid, dir, c.named);
            REQUIRE(writing);  // killed while the output was being written, not before or after
            REQUIRE(::kill(pid, c.sig) == 0);
            int status = 0;
            REQUIRE(::waitpid(pid, &status, 0) == pid);
            if (c.sig == SIGKILL) {
                CHECK(WIFSIGNALED(status));
                CHECK(WTERMSIG(status) == SIGKILL);
            } else {
                REQUIRE(WIFEXITED(status));
                CHECK(WEXITSTATUS(status) == 128 + c.sig);
            }
            if (existing) {
                CHECK(entries(dir) == std::vector<std::string>{"big.npy", "out.csv"});
                CHECK(readFile(dir + "/out.csv") == "old contents\n");
                fs::remove(dir + "/out.csv");
            } else {
                CHECK(entries(dir) == std::vector<std::string>{"big.npy"});
            }
        }
    }
    // Not killed, the same run completes: the input is big enough, the output whole.
    const pid_t pid =
        spawn(dir, {"convert", "--from", "quat", "--to", "matrix", "--device", "cpu", "-i", "big.npy", "-o", "out.csv"},
              false);
    int status = 0;
    REQUIRE(::waitpid(pid, &status, 0) == pid);
    CHECK((WIFEXITED(status) && WEXITSTATUS(status) == 0));
    CHECK(fs::file_size(dir + "/out.csv") > 20u * 1000 * 1000);
}

TEST_CASE("cli signals: a run blocked reading a FIFO exits 128 + signal and writes nothing", "[cli]") {
    const std::string dir = tempDir("signals_fifo");
    const std::string fifo = dir + "/in.csv";
    REQUIRE(::mkfifo(fifo.c_str(), 0644) == 0);
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
        INFO("signal " << sig);
        const pid_t pid = spawn(
            dir, {"convert", "--from", "quat", "--to", "matrix", "--device", "cpu", "-i", "in.csv", "-o", "out.csv"},
            false);
        int w = -1;  // opens once the tool has opened the FIFO for reading
        for (int i = 0; i < 60000 && w < 0; ++i) {
            w = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);
            if (w < 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
        }
        REQUIRE(w >= 0);
        ::fcntl(w, F_SETFL, 0);
        const std::string rows = "0,0,0,1\n0,0,1,0\n";
        REQUIRE(::write(w, rows.data(), rows.size()) == ssize_t(rows.size()));
        REQUIRE(waitForTemp(pid, dir, false, fifo));  // it holds the FIFO: it is reading
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        REQUIRE(::kill(pid, sig) == 0);
        int status = 0;
        REQUIRE(::waitpid(pid, &status, 0) == pid);
        ::close(w);
        REQUIRE(WIFEXITED(status));
        CHECK(WEXITSTATUS(status) == 128 + sig);
        CHECK(entries(dir) == std::vector<std::string>{"in.csv"});
    }
}

TEST_CASE("cli signals: under nohup (SIGHUP ignored at start) SIGHUP stays ignored", "[cli]") {
    const std::string dir = tempDir("signals_nohup");
    makeInput(dir + "/big.npy", 400000);
    const pid_t pid =
        spawn(dir, {"convert", "--from", "quat", "--to", "matrix", "--device", "cpu", "-i", "big.npy", "-o", "out.csv"},
              false, true);
    REQUIRE(waitForTemp(pid, dir, false));
    REQUIRE(::kill(pid, SIGHUP) == 0);
    int status = 0;
    REQUIRE(::waitpid(pid, &status, 0) == pid);
    CHECK((WIFEXITED(status) && WEXITSTATUS(status) == 0));
    CHECK(fs::file_size(dir + "/out.csv") > 20u * 1000 * 1000);
    CHECK(entries(dir) == std::vector<std::string>{"big.npy", "out.csv"});
}
