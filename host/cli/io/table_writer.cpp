// TableWriter: a table chunk after chunk through one OutputFile (CSV text on a writer thread).
#include "table.hpp"

#include <memory>
#include <optional>
#include <system_error>
#include <utility>
#include <vector>

#include "async_writer.hpp"
#include "common.hpp"
#include "csv_write.hpp"
#include "npy.hpp"
#include "output.hpp"
#include "quatvk/errors.hpp"

namespace quatvk::cli {

using namespace io;

struct TableWriter::State {
    explicit State(const std::string& target) : out(target) {}
    OutputFile out;
    std::string path, buf;
    std::size_t cols = 0, written = 0;
    std::optional<std::size_t> rows;
    bool npy = false;
    // CSV: the writer thread (declared after `out`: stopped before it is destroyed); null where
    // no thread could be had (then written here).
    std::unique_ptr<AsyncWriter> async;
    bool asyncTried = false;
    void send(std::vector<std::string>&& batch) {
        if (!asyncTried) {
            asyncTried = true;
            try {
                async = std::make_unique<AsyncWriter>(out);
            } catch (const std::system_error&) {  // no thread: written on this one
            }
        }
        if (async) {
            async->push(std::move(batch));
        } else {
            for (const auto& t : batch) out.write(t);
        }
    }
};

bool TableWriter::isNpy(const std::string& path) { return !isStdio(path) && hasNpyExtension(path); }

TableWriter::TableWriter(const std::string& path, std::size_t cols, std::optional<std::size_t> rows)
    : s_(std::make_unique<State>(path)) {
    State& s = *s_;
    s.path = path;
    s.cols = cols;
    s.rows = rows;
    s.npy = isNpy(path);
    if (s.npy) {
        if (!rows) throw InvalidArgument("TableWriter(" + path + "): a .npy output needs the row count first");
        s.out.write(npyHeaderBytes(4, *rows, cols));
    }
}

TableWriter::~TableWriter() = default;

void TableWriter::append(std::span<const float> values) {
    State& s = *s_;
    if (s.cols == 0 ? !values.empty() : values.size() % s.cols != 0)
        throw InvalidArgument("TableWriter(" + s.path + "): " + std::to_string(values.size()) +
                              " values are not whole rows of " + std::to_string(s.cols));
    const std::size_t rows = s.cols ? values.size() / s.cols : 0;
    if (s.rows && s.written + rows > *s.rows)
        throw InvalidArgument("TableWriter(" + s.path + "): more than the " + std::to_string(*s.rows) +
                              " rows announced");
    s.written += rows;
    if (s.npy) {
        appendNpyData(s.out, values);
        return;
    }
    // CSV: small appends gather in buf (sent at 1 MiB); large ones are formatted on all cores
    // and sent with what buf held before them, in order.
    std::vector<std::string> texts = formatCsvPieces(s.cols, values, s.buf);
    if (!texts.empty()) {
        if (!s.buf.empty()) texts.insert(texts.begin(), std::move(s.buf));
        s.buf = std::string();
        s.send(std::move(texts));
    } else if (s.buf.size() >= kChunk) {
        std::vector<std::string> one;
        one.push_back(std::move(s.buf));
        s.buf = std::string();
        s.send(std::move(one));
    }
}

void TableWriter::commit() {
    State& s = *s_;
    if (s.rows && s.written != *s.rows)
        throw InvalidArgument("TableWriter(" + s.path + "): " + std::to_string(s.written) + " rows written, " +
                              std::to_string(*s.rows) + " announced");
    if (s.async) {  // everything sent is written (or its error thrown), then the thread ends
        s.async->drain();
        s.async->stop();
    }
    if (!s.buf.empty()) s.out.write(s.buf);
    s.buf.clear();
    s.out.commit();
}

}  // namespace quatvk::cli
