// Read-only memory mappings of input files (the .npy reader of the element-wise commands), and
// what keeps them safe. A file truncated by another process while it is mapped makes the next
// access to a page past its new end raise SIGBUS, on whichever thread touches it.
//
//  - A read lease (fcntl F_SETLEASE F_RDLCK, taken where the file system and the file's owner
//    allow it) makes another process's truncate(2) or open for writing wait (up to
//    /proc/sys/fs/lease-break-time, 45 s by default) until the lease is released, and tells us
//    (F_GETLEASE; the break signal is set to SIGURG, ignored by default). Only under a lease are
//    the pages handed to the device in place: the Vulkan driver's own threads read them, and
//    Mesa's threads block SIGBUS, so a fault there kills the process whatever handler is set.
//    The reader asks changed() before each chunk and stops with an input error; the chunk in
//    flight was still the old file's (the truncation was waiting for us).
//  - Without a lease the reader copies each chunk on its own thread, and a fault there is caught:
//    while at least one mapping is live, a SIGBUS handler (SA_SIGINFO) checks whether the
//    faulting address lies in a live mapping; if so it writes "quatvk: error: input file 'PATH'
//    changed (shrank) while being read" to stderr (write(2) only), removes the named output
//    temporaries (as the SIGINT handler does; an O_TMPFILE temporary vanishes with the process),
//    and _exits with code 2 (bad input, like a file that was short when read). The same handler
//    covers a lease broken by force (the break time passed). A fault anywhere else goes to the
//    action that was in place before (the default: the process dies of SIGBUS).
// Internal to the command-line tool.
#pragma once

#include <cstddef>
#include <string>

namespace quatvk::cli {

class MappedFile {
public:
    /// Maps bytes [0, size) of the regular file open at fd read-only (PROT_READ, MAP_SHARED) and
    /// registers the range for the SIGBUS handler under `path` (the name used in the message).
    /// Returns an empty mapping (data() == nullptr) where size is 0 or mmap fails: the caller then
    /// reads the file with read() as before.
    MappedFile(int fd, std::size_t size, const std::string& path);
    ~MappedFile();  ///< unregisters, then unmaps
    MappedFile(const MappedFile&) = delete;
    MappedFile& operator=(const MappedFile&) = delete;

    const char* data() const { return data_; }
    std::size_t size() const { return size_; }
    /// Whether a read lease protects the mapping (then its pages may go to other threads).
    bool leased() const { return leased_; }
    /// Under a lease: another process is waiting to truncate or write the file (the lease is
    /// being broken). The mapping's pages are intact until this object is destroyed.
    bool changed() const;
    /// Drops the pages wholly inside [0, end) from this process (MADV_DONTNEED: they stay in the
    /// page cache; a later access faults them in again from the file), so that a streamed read
    /// keeps about one chunk resident. Pages already released are skipped.
    void releaseBefore(std::size_t end);
    /// Asks the kernel to read [begin, end) ahead (MADV_WILLNEED) and, where the kernel has
    /// MADV_POPULATE_READ (5.14), maps it in one call instead of a fault per 16 pages.
    void prefetch(std::size_t begin, std::size_t end);

private:
    char* data_ = nullptr;
    std::size_t size_ = 0, released_ = 0;
    int slot_ = -1, fd_ = -1;
    bool leased_ = false;
};

/// Whether the .npy reader maps float32 inputs: QUATVK_NPY_MMAP=0 turns it off (read() into a
/// buffer, as before); setNpyMmapForTesting(0 or 1) overrides both (-1: back to the default).
bool npyMmapEnabled();
void setNpyMmapForTesting(int enabled);

/// Test hook: QUATVK_TEST_NPY_LEASE=0 maps without a lease (chunks copied, SIGBUS handler).
bool npyLeaseEnabled();

/// The number of live mappings (tests: a reader's mapping is gone after it is destroyed).
int liveMappingsForTesting();

}  // namespace quatvk::cli
