#include "output.hpp"

#include <algorithm>
#include <atomic>
#include <bitset>
#include <cerrno>
#include <climits>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <optional>

#include <fcntl.h>
#include <pthread.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

namespace quatvk::cli {

namespace {

bool gClosed[3] = {false, false, false};
// Descriptors open when the tool started (set by initProcess): only those can be named as
// /dev/fd/N, never one the tool opened itself (an input file, the Vulkan driver's).
bool gInitDone = false;
std::atomic<int> gSync{-1};  // -1: not decided yet (QUATVK_SYNC on first use)
std::bitset<1024> gInherited;

// ---- named temporaries the signal handler removes ---------------------------------------------------

struct TempSlot {
    std::atomic<int> used{0};  ///< 0 free, 2 claimed (path being written), 1 holds a path
    char path[PATH_MAX];
};
TempSlot gSlots[8];

}  // namespace

void removeTemporariesInSignalHandler() {
    for (auto& s : gSlots)
        if (s.used.load() == 1) ::unlink(s.path);
}

namespace {

int registerTemp(const std::string& path) {
    if (path.size() >= PATH_MAX) return -1;
    for (int i = 0; i < 8; ++i) {
        // Claim the slot first, then write its path: two threads never write one slot's path,
        // and the signal handler reads only slots whose path is complete (used == 1).
        int expected = 0;
        if (gSlots[i].used.compare_exchange_strong(expected, 2)) {
            std::memcpy(gSlots[i].path, path.c_str(), path.size() + 1);
            gSlots[i].used.store(1);
            return i;
        }
    }
    return -1;
}

void unregisterTemp(int& slot) {
    if (slot >= 0) gSlots[slot].used.store(0);
    slot = -1;
}

extern "C" void onSignal(int sig) {
    removeTemporariesInSignalHandler();
    ::_exit(128 + sig);
}

/// SIGINT, SIGTERM and SIGHUP held back while a named temporary comes or goes, so that the
/// handler never sees a temporary it does not know about.
class BlockSignals {
public:
    BlockSignals() {
        sigset_t set;
        sigemptyset(&set);
        sigaddset(&set, SIGINT);
        sigaddset(&set, SIGTERM);
        sigaddset(&set, SIGHUP);
        pthread_sigmask(SIG_BLOCK, &set, &old_);
    }
    ~BlockSignals() { pthread_sigmask(SIG_SETMASK, &old_, nullptr); }
    BlockSignals(const BlockSignals&) = delete;
    BlockSignals& operator=(const BlockSignals&) = delete;

private:
    sigset_t old_;
};

// ---- paths ------------------------------------------------------------------------------------------

bool isStdio(const std::string& path) { return path.empty() || path == "-"; }

/// /dev/stdout, /dev/stderr, /dev/stdin, /dev/fd/N, /proc/self/fd/N, /proc/PID/fd/N (our PID).
std::optional<int> fdAlias(const std::string& path) {
    if (path == "/dev/stdin") return 0;
    if (path == "/dev/stdout") return 1;
    if (path == "/dev/stderr") return 2;
    std::string rest;
    const std::string self = "/proc/" + std::to_string(::getpid()) + "/fd/";
    for (const std::string& prefix : {std::string("/dev/fd/"), std::string("/proc/self/fd/"), self})
        if (path.compare(0, prefix.size(), prefix) == 0) rest = path.substr(prefix.size());
    if (rest.empty() || rest.size() > 9) return std::nullopt;
    int n = 0;
    for (char c : rest) {
        if (c < '0' || c > '9') return std::nullopt;
        n = n * 10 + (c - '0');
    }
    return n;
}

/// A descriptor that is not 0, 1 or 2 (those belong to the standard streams).
int aboveStdio(int fd) {
    if (fd < 0 || fd > 2) return fd;
    const int moved = ::fcntl(fd, F_DUPFD_CLOEXEC, 3);
    const int err = errno;
    ::close(fd);
    errno = err;
    return moved;
}

std::atomic<unsigned> gCounter{0};

std::string tempName(const std::string& dir, const std::string& name) {
    std::string base = name.size() > 200 ? name.substr(0, 200) : name;
    return dir + "/." + base + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(gCounter.fetch_add(1));
}

/// Links the anonymous file `fd` at `dst` (fails with EEXIST if dst exists).
int linkAt(int fd, const std::string& dst) {
    const std::string proc = "/proc/self/fd/" + std::to_string(fd);
    if (::linkat(AT_FDCWD, proc.c_str(), AT_FDCWD, dst.c_str(), AT_SYMLINK_FOLLOW) == 0) return 0;
    const int err = errno;
    if (err == EEXIST) return err;
    // Without /proc: AT_EMPTY_PATH (needs CAP_DAC_READ_SEARCH).
    if (::linkat(fd, "", AT_FDCWD, dst.c_str(), AT_EMPTY_PATH) == 0) return 0;
    return errno == EEXIST ? EEXIST : err;
}

void syncDir(const std::string& dir) {
    const int d = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (d < 0) return;
    (void)::fsync(d);  // best effort: some file systems refuse fsync on directories
    ::close(d);
}

}  // namespace

bool syncOutputs() {
    int v = gSync.load(std::memory_order_relaxed);
    if (v < 0) {
        const char* e = std::getenv("QUATVK_SYNC");
        v = e && *e && std::strcmp(e, "0") != 0 ? 1 : 0;
        int unset = -1;
        if (!gSync.compare_exchange_strong(unset, v, std::memory_order_relaxed)) v = unset;  // set meanwhile
    }
    return v == 1;
}

void setSyncOutputs(bool on) { gSync.store(on ? 1 : 0, std::memory_order_relaxed); }

// ---- OutputFile -------------------------------------------------------------------------------------

void OutputFile::fail(int err) const {
    std::string why = std::strerror(err);
    if (mode_ == Mode::direct && fd_ >= 0 && fd_ <= 2 && gClosed[fd_])
        why = std::string(fd_ == 1 ? "stdout" : fd_ == 2 ? "stderr" : "stdin") + " is closed";
    throw SystemError("cannot write " + name_ + ": " + why);
}

OutputFile::OutputFile(const std::string& path) : path_(path), name_(isStdio(path) ? "<stdout>" : path) {
    if (isStdio(path) || fdAlias(path)) {
        const int fd = isStdio(path) ? STDOUT_FILENO : *fdAlias(path);
        mode_ = Mode::direct;
        fd_ = fd;
        if (gInitDone && fd > 2 && (fd >= int(gInherited.size()) || !gInherited[std::size_t(fd)]))
            throw SystemError("cannot write " + path + ": descriptor " + std::to_string(fd) +
                              " was not open when quatvk started (give it with the shell, e.g. " + std::to_string(fd) +
                              ">file)");
        if (fd == STDOUT_FILENO && std::fflush(stdout) != 0) fail(errno);  // keep the order of earlier text
        if (fd == STDERR_FILENO) std::fflush(stderr);
        const int fl = ::fcntl(fd, F_GETFL);
        if (fl < 0) fail(errno);
        if ((fl & O_ACCMODE) == O_RDONLY) fail(EBADF);
        return;
    }

    // Follow a symbolic link to the file it names; a dangling link is refused.
    std::string target = path;
    struct stat st {};
    if (::lstat(path.c_str(), &st) == 0 && S_ISLNK(st.st_mode)) {
        char* real = ::realpath(path.c_str(), nullptr);
        if (!real) {
            const int err = errno;
            char buf[PATH_MAX];
            const ssize_t n = ::readlink(path.c_str(), buf, sizeof buf - 1);
            const std::string dest = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string("?");
            if (err == ENOENT)
                throw SystemError(
                    "cannot write " + path + ": it is a symbolic link to '" + dest +
                    "', which does not exist (quatvk writes through links but does not create their targets)");
            fail(err);
        }
        target = real;
        std::free(real);
    }
    if (!target.empty() && target.back() == '/') fail(EISDIR);  // "dir/" names a directory

    if (::stat(target.c_str(), &st) == 0) {
        if (S_ISDIR(st.st_mode)) fail(EISDIR);
        if (!S_ISREG(st.st_mode)) {  // /dev/null, a FIFO, a terminal: written in place
            mode_ = Mode::direct;
            const int fd = ::open(target.c_str(), O_WRONLY | O_NOCTTY | O_CLOEXEC);
            if (fd < 0) fail(errno);
            fd_ = aboveStdio(fd);
            if (fd_ < 0) fail(errno);
            ownsFd_ = true;
            return;
        }
        const bool noWriteBit = (st.st_mode & 0222) == 0;
        if (!noWriteBit && ::access(target.c_str(), W_OK) != 0 && errno != EACCES) fail(errno);  // EROFS, ETXTBSY
        if (noWriteBit || ::access(target.c_str(), W_OK) != 0) {
            char mode[16];
            std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
            throw SystemError("cannot write " + path + ": the file is read-only (mode " + mode +
                              "); quatvk does not replace it (chmod u+w it, or remove it first)");
        }
        existed_ = true;
        keepMode_ = static_cast<unsigned>(st.st_mode & 0777);
        keepUid_ = st.st_uid;
        keepGid_ = st.st_gid;
    } else if (errno != ENOENT) {
        fail(errno);
    }

    const std::size_t slash = target.rfind('/');
    const std::string dir = slash == std::string::npos ? "." : slash == 0 ? "/" : target.substr(0, slash);
    const std::string base = slash == std::string::npos ? target : target.substr(slash + 1);
    if (base.empty() || base == "." || base == "..") fail(EISDIR);
    target_ = target;

    int fd = -1;
    const char* noTmp = std::getenv("QUATVK_NO_TMPFILE");  // test hook: force the named temporary
    if (!(noTmp && *noTmp && std::strcmp(noTmp, "0") != 0)) {
        fd = ::open(dir.c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0666);
        if (fd < 0 && errno != EOPNOTSUPP && errno != EISDIR && errno != EINVAL && errno != ENOTSUP) fail(errno);
        if (fd >= 0) mode_ = Mode::anonymous;
    }
    if (fd < 0) {
        BlockSignals block;
        for (int attempt = 0; attempt < 100; ++attempt) {
            std::string name = tempName(dir, base);
            slot_ = registerTemp(name);
            fd = ::open(name.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666);
            if (fd >= 0) {
                temp_ = name;
                break;
            }
            const int err = errno;
            unregisterTemp(slot_);
            if (err != EEXIST) fail(err);
        }
        if (fd < 0) fail(EEXIST);
        mode_ = Mode::named;
    }
    fd_ = aboveStdio(fd);
    if (fd_ < 0) fail(errno);
    ownsFd_ = true;
    if (existed_) {
        if (keepUid_ != ::geteuid() || keepGid_ != ::getegid())
            (void)::fchown(fd_, static_cast<uid_t>(keepUid_), static_cast<gid_t>(keepGid_));  // where permitted
        (void)::fchmod(fd_, static_cast<mode_t>(keepMode_));
    }
}

OutputFile::~OutputFile() {
    if (ownsFd_ && fd_ >= 0) ::close(fd_);
    if (mode_ == Mode::named && !temp_.empty()) {
        BlockSignals block;
        ::unlink(temp_.c_str());
        unregisterTemp(slot_);
    }
}

void OutputFile::write(std::string_view data) {
    const char* p = data.data();
    std::size_t n = data.size();
    while (n > 0) {
        const ssize_t w = ::write(fd_, p, n);
        if (w < 0) {
            if (errno == EINTR) continue;
            fail(errno);
        }
        if (w == 0) fail(EIO);
        p += w;
        n -= static_cast<std::size_t>(w);
    }
}

void OutputFile::commit() {
    if (mode_ == Mode::direct) {
        if (ownsFd_) {
            const int fd = fd_;
            fd_ = -1;
            ownsFd_ = false;
            if (::close(fd) != 0 && errno != EINTR) fail(errno);
        }
        return;
    }
    const bool sync = syncOutputs();
    if (sync && ::fsync(fd_) != 0) fail(errno);
    const std::size_t slash = target_.rfind('/');
    const std::string dir = slash == std::string::npos ? "." : slash == 0 ? "/" : target_.substr(0, slash);
    const std::string base = slash == std::string::npos ? target_ : target_.substr(slash + 1);
    if (mode_ == Mode::named) {
        if (::close(fd_) != 0 && errno != EINTR) fail(errno);
        ownsFd_ = false;
        fd_ = -1;
        BlockSignals block;
        if (::rename(temp_.c_str(), target_.c_str()) != 0) fail(errno);  // the destructor removes temp_
        temp_.clear();
        unregisterTemp(slot_);
    } else {
        int err = existed_ ? EEXIST : linkAt(fd_, target_);
        if (err == EEXIST) {
            // Over an existing file: link under a hidden name, then rename over the target.
            BlockSignals block;
            std::string name;
            for (int attempt = 0; attempt < 100; ++attempt) {
                name = tempName(dir, base);
                slot_ = registerTemp(name);
                err = linkAt(fd_, name);
                if (err == 0) break;
                unregisterTemp(slot_);
                if (err != EEXIST) fail(err);
            }
            if (err != 0) fail(err);
            if (::rename(name.c_str(), target_.c_str()) != 0) {
                err = errno;
                ::unlink(name.c_str());
                unregisterTemp(slot_);
                fail(err);
            }
            unregisterTemp(slot_);
        } else if (err != 0) {
            fail(err);
        }
        const int fd = fd_;
        fd_ = -1;
        ownsFd_ = false;
        ::close(fd);  // linked: the data is the kernel's to write
    }
    if (sync) syncDir(dir);
}

void writeText(const std::string& path, std::string_view text) {
    OutputFile out(path);
    out.write(text);
    out.commit();
}

// ---- process set-up ---------------------------------------------------------------------------------

void initProcess() {
    for (std::size_t fd = 3; fd < gInherited.size(); ++fd) gInherited[fd] = ::fcntl(int(fd), F_GETFD) != -1;
    gInitDone = true;
    for (int fd = 0; fd <= 2; ++fd) {
        if (::fcntl(fd, F_GETFD) != -1 || errno != EBADF) continue;
        // Reading a placeholder stdin or writing a placeholder stdout fails with EBADF, as the
        // closed descriptor would; stderr goes to /dev/null.
        const int f = ::open("/dev/null", (fd == 1 ? O_RDONLY : O_WRONLY) | O_CLOEXEC);
        if (f < 0) continue;
        if (f != fd) {
            ::dup2(f, fd);
            ::close(f);
        } else {
            ::fcntl(fd, F_SETFD, 0);
        }
        gClosed[fd] = true;
    }
    struct sigaction sa {};
    sa.sa_handler = onSignal;
    sigemptyset(&sa.sa_mask);
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&sa.sa_mask, sig);
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
        struct sigaction old {};
        if (::sigaction(sig, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;  // nohup
        ::sigaction(sig, &sa, nullptr);
    }
}

namespace {

std::uint64_t readNumberFile(const char* path) {
    std::FILE* f = std::fopen(path, "r");
    if (!f) return 0;
    char buf[64] = {0};
    const bool ok = std::fgets(buf, sizeof buf, f) != nullptr;
    std::fclose(f);
    if (!ok || buf[0] < '0' || buf[0] > '9') return 0;  // "max" = no limit
    return std::strtoull(buf, nullptr, 10);
}

std::string gib(std::uint64_t bytes) {
    char b[48];
    std::snprintf(b, sizeof b, "%.1f GiB", static_cast<double>(bytes) / (1024.0 * 1024.0 * 1024.0));
    return b;
}

}  // namespace

std::uint64_t availableMemory() {
    std::uint64_t avail = 0;
    if (std::FILE* f = std::fopen("/proc/meminfo", "r")) {
        char line[256];
        while (std::fgets(line, sizeof line, f))
            if (std::strncmp(line, "MemAvailable:", 13) == 0) avail = std::strtoull(line + 13, nullptr, 10) * 1024;
        std::fclose(f);
    }
    if (avail == 0) {
        const long pages = ::sysconf(_SC_AVPHYS_PAGES), page = ::sysconf(_SC_PAGESIZE);
        if (pages > 0 && page > 0) avail = static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(page);
    }
    if (avail == 0) avail = UINT64_MAX;  // unknown: do not refuse
    const std::uint64_t cgMax = readNumberFile("/sys/fs/cgroup/memory.max");
    if (cgMax > 0) {
        const std::uint64_t cur = readNumberFile("/sys/fs/cgroup/memory.current");
        avail = std::min(avail, cgMax > cur ? cgMax - cur : 0);
    }
    for (int res : {RLIMIT_AS, RLIMIT_DATA}) {
        struct rlimit rl {};
        if (::getrlimit(res, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY)
            avail = std::min<std::uint64_t>(avail, rl.rlim_cur);
    }
    return avail;
}

void requireMemory(std::uint64_t bytes, const std::string& what, const std::string& advice) {
    const std::uint64_t avail = availableMemory();
    if (bytes <= avail) return;
    throw SystemError("out of memory: " + what + " needs " + gib(bytes) + ", " + gib(avail) +
                      " are available (MemAvailable, cgroup and ulimit limits); " + advice);
}

bool stdioWasClosed(int fd) { return fd >= 0 && fd <= 2 && gClosed[fd]; }

bool flushStdout(std::string& error) {
    errno = 0;
    std::cout.flush();  // with stdio sync this is fflush(stdout): keep the errno it leaves
    int err = errno;
    errno = 0;
    const bool flushFailed = std::fflush(stdout) != 0;
    if (errno) err = errno;
    if (!flushFailed && !std::ferror(stdout) && std::cout.good()) return true;
    error = gClosed[1] ? std::string("stdout is closed") : std::strerror(err ? err : EIO);
    std::clearerr(stdout);
    std::cout.clear();
    return false;
}

}  // namespace quatvk::cli
