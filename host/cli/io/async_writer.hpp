// A writer thread for the CSV text of TableWriter (table_writer.cpp). Internal to the
// command-line tool.
#pragma once

#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "output.hpp"

namespace quatvk::cli::io {

/// Writes batches of text to an OutputFile on its own thread, in order, so that the kernel's
/// copy of one chunk's text into the page cache overlaps the parsing, conversion and formatting
/// of the next. At most one batch waits while another is written (bounded memory). A write
/// error is kept and thrown by the next push() or drain() (the same SystemError as a direct
/// write). The OutputFile is only touched by this thread between start and stop().
class AsyncWriter {
public:
    explicit AsyncWriter(OutputFile& out) : out_(out), thread_([this] { run(); }) {}
    ~AsyncWriter() { stop(); }
    AsyncWriter(const AsyncWriter&) = delete;
    AsyncWriter& operator=(const AsyncWriter&) = delete;

    void push(std::vector<std::string>&& batch) {
        std::unique_lock lk(m_);
        cv_.wait(lk, [&] { return queue_.empty() || error_; });
        if (error_) std::rethrow_exception(error_);
        queue_.push_back(std::move(batch));
        cv_.notify_all();
    }
    /// Waits until everything pushed is written; throws a write error.
    void drain() {
        std::unique_lock lk(m_);
        cv_.wait(lk, [&] { return (queue_.empty() && !busy_) || error_; });
        if (error_) std::rethrow_exception(error_);
    }
    /// Ends the thread; batches not yet written are dropped (drain() first to keep them).
    void stop() {
        {
            std::lock_guard lk(m_);
            stop_ = true;
            queue_.clear();
        }
        cv_.notify_all();
        if (thread_.joinable()) thread_.join();
    }

private:
    void run() {
        std::unique_lock lk(m_);
        while (true) {
            cv_.wait(lk, [&] { return stop_ || !queue_.empty(); });
            if (stop_) return;
            std::vector<std::string> batch = std::move(queue_.front());
            queue_.pop_front();
            busy_ = true;
            lk.unlock();
            std::exception_ptr err;
            try {
                for (const auto& t : batch) out_.write(t);
            } catch (...) {
                err = std::current_exception();
            }
            batch.clear();
            lk.lock();
            busy_ = false;
            if (err && !error_) error_ = err;
            cv_.notify_all();
        }
    }

    OutputFile& out_;
    std::mutex m_;
    std::condition_variable cv_;
    std::deque<std::vector<std::string>> queue_;
    bool stop_ = false, busy_ = false;
    std::exception_ptr error_;
    std::thread thread_;  // last: started once the members above exist
};

}  // namespace quatvk::cli::io
