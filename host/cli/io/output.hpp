// The one output writer of the command-line tool (tables, JSON, text reports) and the process
// set-up that keeps it safe: occupied standard descriptors, signal handlers, stdout checks.
//
// Destinations, decided by the path:
//  - "-" or "": stdout (fd 1), written directly.
//  - /dev/stdout, /dev/stderr, /dev/fd/N, /proc/self/fd/N: that open descriptor, written
//    directly, so `-o /dev/stdout >> log` appends as the shell set it up.
//  - an existing file that is not a regular file (/dev/null, a FIFO, a terminal): opened and
//    written in place (no truncation, no temporary).
//  - a regular file (existing or new): written to an anonymous temporary (O_TMPFILE) in the
//    target's directory, then linked into place (linkat; over an existing file through a
//    short-lived hidden name and rename); with setSyncOutputs(true) (`--sync`, QUATVK_SYNC=1)
//    the file is fsync'ed before and its directory after. Where the file system refuses O_TMPFILE, a named
//    temporary ".NAME.tmp.PID.N" (O_EXCL, O_NOFOLLOW) + rename; SIGINT/SIGTERM/SIGHUP remove it.
//    Replacing keeps the existing file's permission bits (and owner where allowed); a target
//    without write permission is refused ("the file is read-only (mode 0444)"; on a read-only
//    file system the system's reason, "Read-only file system"); a symbolic link is written through (the file it
//    points to is replaced, the link stays); a dangling link is refused.
// Every failure throws SystemError ("cannot write PATH: reason"), exit code 3; the target is
// then left as it was.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "quatvk/errors.hpp"

namespace quatvk::cli {

/// The environment failed, not the input: output cannot be written, memory is short, a standard
/// stream is closed. Exit code 3 (like a device error).
class SystemError : public quatvk::Error {
public:
    using quatvk::Error::Error;
};

class OutputFile {
public:
    /// Opens the destination (see above). Throws SystemError.
    explicit OutputFile(const std::string& path);
    OutputFile(const OutputFile&) = delete;
    OutputFile& operator=(const OutputFile&) = delete;
    /// Without commit(): the temporary is discarded, the target is untouched.
    ~OutputFile();

    void write(std::string_view data);
    /// Makes the output visible: link/rename for files (fsync first and the directory after when
    /// syncOutputs()). Throws SystemError.
    void commit();

    /// The name used in messages: the path, or "<stdout>".
    const std::string& name() const { return name_; }

private:
    enum class Mode { direct, anonymous, named };
    [[noreturn]] void fail(int err) const;

    std::string path_, name_, target_, temp_;
    Mode mode_ = Mode::direct;
    int fd_ = -1, slot_ = -1;  // slot_: the signal handler's entry for a named temporary
    bool ownsFd_ = false, existed_ = false;
    unsigned keepMode_ = 0, keepUid_ = 0, keepGid_ = 0;
};

/// Whether OutputFile::commit fsyncs a finished file and its directory: durable across a power
/// loss or a kernel crash, at the cost of waiting for the disk (37 ms for a 72 MB file on the
/// 2-core VM, 140 ms while other files' writeback is under way). Off by default, as for cp, gzip
/// or numpy.save; either way no other process ever sees a partial file at the target, and a
/// failed or interrupted run leaves the target as it was. Initially QUATVK_SYNC (set, not "0").
bool syncOutputs();
void setSyncOutputs(bool on);

/// Writes text to a file through OutputFile, or to stdout for "-" / "".
void writeText(const std::string& path, std::string_view text);

/// Once at the start of the tool: fds 0-2 that are closed get a placeholder (/dev/null, opened
/// so that reading fd 0 or writing fd 1 fails with EBADF, as on a closed descriptor) so that no
/// file opened later becomes stdin/stdout; SIGINT, SIGTERM and SIGHUP (unless ignored, as under
/// nohup) remove any named temporary and exit 128 + signal number.
void initProcess();

/// Removes the named temporaries of the OutputFiles still open (what the SIGINT handler does
/// before it exits). Async-signal-safe (unlink(2) only): for other signal handlers that end the
/// process (the SIGBUS handler of mapped inputs, mapped_file.hpp). An O_TMPFILE temporary needs
/// nothing: it goes with the process.
void removeTemporariesInSignalHandler();

/// Bytes of memory this process can still allocate: MemAvailable (/proc/meminfo; else
/// sysconf), lowered by a cgroup memory limit (memory.max - memory.current) and RLIMIT_AS/DATA.
std::uint64_t availableMemory();

/// Throws SystemError "out of memory: WHAT needs X, Y are available" (exit 3) when `bytes` is
/// more than availableMemory(): a clear message at once, instead of std::bad_alloc or the
/// kernel's OOM killer after minutes of work.
void requireMemory(std::uint64_t bytes, const std::string& what,
                   const std::string& advice = "split the input into smaller files");

/// Whether fd (0, 1 or 2) was closed when the tool started (initProcess put a placeholder there).
bool stdioWasClosed(int fd);

/// Flushes stdout; on a write error (full disk, closed stdout) returns false and sets `error`.
bool flushStdout(std::string& error);

}  // namespace quatvk::cli
