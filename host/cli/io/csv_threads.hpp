// The threads CSV text is parsed and formatted on (csv_read.cpp, csv_write.cpp). Internal to the
// command-line tool.
#pragma once

#include <cstddef>
#include <exception>
#include <thread>
#include <vector>

namespace quatvk::cli::io {

/// Threads for parsing and formatting CSV text: hardware_concurrency() (read once: glibc reads
/// /sys on every call), at most 16; QUATVK_CSV_THREADS (a test hook, 1..16, read once) or
/// setCsvThreadsForTesting() override it.
std::size_t csvThreads();

/// Calls fn(k) for k in [0, parts): parts - 1 new threads and the calling thread (part 0).
/// Returns what each part threw (null where it did not).
template <class F> std::vector<std::exception_ptr> runParts(std::size_t parts, F&& fn) {
    std::vector<std::exception_ptr> errors(parts);
    auto call = [&](std::size_t k) {
        try {
            fn(k);
        } catch (...) {
            errors[k] = std::current_exception();
        }
    };
    std::vector<std::thread> threads;
    threads.reserve(parts);
    try {
        for (std::size_t k = 1; k < parts; ++k) threads.emplace_back(call, k);
    } catch (...) {  // no thread to be had: the parts not started run here
        for (std::size_t k = threads.size() + 1; k < parts; ++k) call(k);
    }
    call(0);
    for (auto& th : threads) th.join();
    return errors;
}

}  // namespace quatvk::cli::io
