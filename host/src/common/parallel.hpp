// A static parallel for over [0, n) on the host: the finish of many small problems, the host path,
// value scans. Each index is independent and written by exactly one thread, so results do not
// depend on the thread count.
#pragma once

#include <algorithm>
#include <cstddef>
#include <exception>
#include <thread>
#include <vector>

namespace quatvk::detail {

/// Calls fn(begin, end) on contiguous slices of [0, n): on the calling thread alone below
/// `minParallel` items, else on up to hardware_concurrency() threads (at most 16).
template <class F> void parallelFor(std::size_t n, std::size_t minParallel, F&& fn) {
    // hardware_concurrency() reads /sys on every call (glibc): read it once per process.
    static const std::size_t cores = std::max(1u, std::thread::hardware_concurrency());
    std::size_t threads = std::min<std::size_t>(16, cores);
    if (n < minParallel || threads < 2) {
        if (n) fn(std::size_t(0), n);
        return;
    }
    threads = std::min(threads, n);
    std::vector<std::thread> pool;
    std::vector<std::exception_ptr> errors(threads);
    std::size_t per = (n + threads - 1) / threads;
    for (std::size_t t = 1; t < threads; ++t)
        pool.emplace_back([&, t] {
            try {
                std::size_t b = std::min(n, t * per), e = std::min(n, b + per);
                if (b < e) fn(b, e);
            } catch (...) {
                errors[t] = std::current_exception();
            }
        });
    try {
        fn(std::size_t(0), std::min(n, per));
    } catch (...) {
        errors[0] = std::current_exception();
    }
    for (auto& th : pool) th.join();
    for (auto& e : errors)
        if (e) std::rethrow_exception(e);
}

}  // namespace quatvk::detail
