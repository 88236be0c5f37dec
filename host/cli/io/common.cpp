#include "common.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>

#include <unistd.h>

#include "quatvk/errors.hpp"

namespace quatvk::cli::io {

bool isStdio(const std::string& path) { return path.empty() || path == "-"; }

bool hasNpyExtension(const std::string& path) {
    if (path.size() < 4) return false;
    std::string ext = path.substr(path.size() - 4);
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return ext == ".npy";
}

std::string quoteToken(std::string_view s) {
    constexpr std::size_t limit = 40;
    std::string out = "'";
    for (std::size_t i = 0; i < s.size() && i < limit; ++i) {
        const auto c = static_cast<unsigned char>(s[i]);
        if (c >= 0x20 && c < 0x7f) {
            out += static_cast<char>(c);
        } else {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\x%02x", static_cast<unsigned>(c));
            out += buf;
        }
    }
    if (s.size() > limit) out += "...";
    out += "'";
    return out;
}

std::string columnChoice(const std::vector<std::size_t>& cols) {
    std::string s;
    for (std::size_t i = 0; i < cols.size(); ++i) {
        if (i > 0) s += (i + 1 == cols.size()) ? " or " : ", ";
        s += std::to_string(cols[i]);
    }
    s += (cols.size() == 1 && cols[0] == 1) ? " column" : " columns";
    return s;
}

std::string forWhat(const ReadSpec& spec) { return spec.what.empty() ? std::string() : " for " + spec.what; }

bool colsAllowed(const ReadSpec& spec, std::size_t n) {
    return spec.cols.empty() || std::find(spec.cols.begin(), spec.cols.end(), n) != spec.cols.end();
}

[[noreturn]] void inputError(const std::string& msg) { throw InputError(msg); }

void checkEmpty(const Table& t, const ReadSpec& spec) {
    if (t.rows == 0 && !spec.allowEmpty)
        inputError(t.source + ": no rows" + (spec.what.empty() ? "" : " (expected " + spec.what + ")"));
}

void readUpTo(int fd, std::string& out, std::size_t want, const std::string& name) {
    char buf[1 << 16];
    while (out.size() < want) {
        const std::size_t n = std::min(sizeof buf, want - out.size());
        const ssize_t got = ::read(fd, buf, n);
        if (got < 0) {
            if (errno == EINTR) continue;
            const int err = errno;
            throw InputError("cannot read " + name + ": " + std::strerror(err));
        }
        if (got == 0) return;
        out.append(buf, static_cast<std::size_t>(got));
    }
}

std::string mib(std::uint64_t bytes) {
    char b[48];
    std::snprintf(b, sizeof b, "%.1f MiB", static_cast<double>(bytes) / (1024.0 * 1024.0));
    return b;
}

}  // namespace quatvk::cli::io
