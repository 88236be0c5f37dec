#include "mapped_file.hpp"

#include <atomic>
#include <cerrno>
#include <climits>
#include <csignal>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <mutex>

#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include "output.hpp"

#ifndef MADV_POPULATE_READ
#define MADV_POPULATE_READ 22  // Linux 5.14; older kernels answer EINVAL (then the faults map the pages)
#endif

namespace quatvk::cli {

namespace {

// ---- the live mappings, as the SIGBUS handler sees them ---------------------------------------------

constexpr int kMaxMappings = 8;

struct MapSlot {
    std::atomic<int> used{0};  // 1: begin, end and path are valid
    std::atomic<std::uintptr_t> begin{0}, end{0};
    char path[PATH_MAX];
};
MapSlot gMaps[kMaxMappings];

std::mutex gInstallMutex;  // the handler's installation (not used by the handler)
int gLive = 0;
struct sigaction gPrevious {};

std::size_t cstrlen(const char* s) {
    std::size_t n = 0;
    while (s[n]) ++n;
    return n;
}

void writeAll(const char* p, std::size_t n) {
    while (n > 0) {
        const ssize_t w = ::write(STDERR_FILENO, p, n);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) return;
        p += w;
        n -= std::size_t(w);
    }
}

extern "C" void onBus(int sig, siginfo_t* info, void* ucontext) {
    const int savedErrno = errno;
    const auto addr = reinterpret_cast<std::uintptr_t>(info ? info->si_addr : nullptr);
    // A fault of the kernel's (si_code > 0: BUS_ADRERR...) at an address in a live mapping.
    if (info && info->si_code > 0)
        for (auto& m : gMaps) {
            if (m.used.load() != 1) continue;
            if (addr < m.begin.load() || addr >= m.end.load()) continue;
            constexpr char a[] = "quatvk: error: input file '";
            constexpr char b[] = "' changed (shrank) while being read; no output was written\n";
            writeAll(a, sizeof a - 1);
            writeAll(m.path, cstrlen(m.path));
            writeAll(b, sizeof b - 1);
            removeTemporariesInSignalHandler();
            ::_exit(2);
        }
    // Not ours: the action in place before. A fault returns to the instruction, which faults
    // again under that action; a SIGBUS sent with kill or raise is raised again (it is delivered
    // once this handler returns).
    ::sigaction(SIGBUS, &gPrevious, nullptr);
    if (!info || info->si_code <= 0) {
        if (gPrevious.sa_handler == SIG_DFL || gPrevious.sa_handler == SIG_IGN || !(gPrevious.sa_flags & SA_SIGINFO)) {
            ::raise(sig);
        } else {
            gPrevious.sa_sigaction(sig, info, ucontext);
        }
    }
    errno = savedErrno;
}

int registerMapping(const char* begin, std::size_t size, const std::string& path) {
    std::lock_guard lock(gInstallMutex);
    int slot = -1;
    for (int i = 0; i < kMaxMappings && slot < 0; ++i)
        if (gMaps[i].used.load() == 0) slot = i;
    if (slot < 0) return -1;  // (more than 8 inputs at once: the caller reads instead)
    MapSlot& m = gMaps[slot];
    const std::size_t n = std::min(path.size(), sizeof m.path - 1);
    std::memcpy(m.path, path.data(), n);
    m.path[n] = '\0';
    m.begin.store(reinterpret_cast<std::uintptr_t>(begin));
    m.end.store(reinterpret_cast<std::uintptr_t>(begin) + size);
    if (gLive++ == 0) {
        struct sigaction sa {};
        sa.sa_sigaction = onBus;
        sa.sa_flags = SA_SIGINFO;
        sigemptyset(&sa.sa_mask);
        for (int sig : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&sa.sa_mask, sig);  // one cleanup at a time
        ::sigaction(SIGBUS, &sa, &gPrevious);
    }
    m.used.store(1);
    return slot;
}

void unregisterMapping(int slot) {
    std::lock_guard lock(gInstallMutex);
    gMaps[slot].used.store(0);
    if (--gLive == 0) ::sigaction(SIGBUS, &gPrevious, nullptr);
}

std::size_t pageSize() {
    static const std::size_t p = [] {
        const long v = ::sysconf(_SC_PAGESIZE);
        return v > 0 ? std::size_t(v) : std::size_t(4096);
    }();
    return p;
}

std::atomic<int> gMmapOverride{-1};

}  // namespace

MappedFile::MappedFile(int fd, std::size_t size, const std::string& path) {
    if (size == 0) return;
    void* p = ::mmap(nullptr, size, PROT_READ, MAP_SHARED, fd, 0);
    if (p == MAP_FAILED) return;
    slot_ = registerMapping(static_cast<char*>(p), size, path);
    if (slot_ < 0) {
        ::munmap(p, size);
        return;
    }
    data_ = static_cast<char*>(p);
    size_ = size;
    fd_ = fd;
    // The lease break comes as SIGURG (ignored by default; SIGIO would end the process).
    leased_ = npyLeaseEnabled() && ::fcntl(fd, F_SETSIG, SIGURG) == 0 && ::fcntl(fd, F_SETLEASE, F_RDLCK) == 0;
}

MappedFile::~MappedFile() {
    if (!data_) return;
    // Unmapped first, then the lease released: nothing touches the pages any more.
    unregisterMapping(slot_);
    ::munmap(data_, size_);
    if (leased_) (void)::fcntl(fd_, F_SETLEASE, F_UNLCK);
}

bool MappedFile::changed() const { return leased_ && ::fcntl(fd_, F_GETLEASE) != F_RDLCK; }

void MappedFile::releaseBefore(std::size_t end) {
    if (!data_) return;
    end = std::min(end, size_) / pageSize() * pageSize();
    if (end <= released_) return;
    (void)::madvise(data_ + released_, end - released_, MADV_DONTNEED);
    released_ = end;
}

void MappedFile::prefetch(std::size_t begin, std::size_t end) {
    if (!data_) return;
    end = std::min(end, size_);
    begin = begin / pageSize() * pageSize();
    if (begin >= end) return;
    if (::madvise(data_ + begin, end - begin, MADV_POPULATE_READ) != 0)
        (void)::madvise(data_ + begin, end - begin, MADV_WILLNEED);
}

bool npyMmapEnabled() {
    const int o = gMmapOverride.load();
    if (o >= 0) return o != 0;
    static const bool env = [] {
        const char* e = std::getenv("QUATVK_NPY_MMAP");
        return !(e && std::strcmp(e, "0") == 0);
    }();
    return env;
}

bool npyLeaseEnabled() {
    static const bool env = [] {
        const char* e = std::getenv("QUATVK_TEST_NPY_LEASE");
        return !(e && std::strcmp(e, "0") == 0);
    }();
    return env;
}

void setNpyMmapForTesting(int enabled) { gMmapOverride.store(enabled < 0 ? -1 : (enabled ? 1 : 0)); }

int liveMappingsForTesting() {
    std::lock_guard lock(gInstallMutex);
    return gLive;
}

}  // namespace quatvk::cli
