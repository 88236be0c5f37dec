#include "csv_threads.hpp"

#include <algorithm>
#include <atomic>
#include <cstdlib>

#include "table.hpp"

namespace quatvk::cli {

namespace {

std::atomic<std::size_t> gThreadsForTesting{0};

}  // namespace

namespace io {

std::size_t csvThreads() {
    static const std::size_t cores = [] {
        if (const char* e = std::getenv("QUATVK_CSV_THREADS")) {
            char* end = nullptr;
            const unsigned long v = std::strtoul(e, &end, 10);
            if (end != e && *end == '\0' && v > 0) return static_cast<std::size_t>(std::min<unsigned long>(v, 16));
        }
        return std::min<std::size_t>(16, std::max(1u, std::thread::hardware_concurrency()));
    }();
    const std::size_t forced = gThreadsForTesting.load(std::memory_order_relaxed);
    return forced ? forced : cores;
}

}  // namespace io

void setCsvThreadsForTesting(std::size_t threads) { gThreadsForTesting.store(threads, std::memory_order_relaxed); }

}  // namespace quatvk::cli
