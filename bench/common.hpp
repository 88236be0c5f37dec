// Shared benchmark helpers: wall-clock timing, medians, the machine's memory bandwidth (memcpy),
// and a tiny JSON writer. Benchmarks check their results before timing them.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

namespace bench {

inline double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

inline double median(std::vector<double> v) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/// Seconds of one call of f (after one warm-up call), median of `reps`.
inline double timeMedian(const std::function<void()>& f, int reps) {
    f();
    std::vector<double> t;
    for (int i = 0; i < reps; ++i) {
        double t0 = now();
        f();
        t.push_back(now() - t0);
    }
    return median(t);
}

/// Host memory bandwidth in GB/s (bytes read + written per second) of memcpy over `bytes`.
inline double memcpyBandwidthGBs(std::size_t bytes = std::size_t(256) << 20, int reps = 5) {
    std::vector<char> a(bytes, 1), b(bytes, 0);
    double t = timeMedian([&] { std::memcpy(b.data(), a.data(), bytes); }, reps);
    return 2.0 * double(bytes) / t / 1e9;
}

/// Minimal JSON object builder: bench::Json j; j.num("n", 1).str("op", "slerp"); j.text().
class Json {
public:
    Json& num(const std::string& k, double v) {
        char b[64];
        std::snprintf(b, sizeof b, "%.6g", v);
        return raw(k, b);
    }
    Json& str(const std::string& k, const std::string& v) { return raw(k, "\"" + v + "\""); }
    Json& raw(const std::string& k, const std::string& v) {
        body_ += (body_.empty() ? "" : ", ") + ("\"" + k + "\": " + v);
        return *this;
    }
    std::string text() const { return "{" + body_ + "}"; }
private:
    std::string body_;
};

/// Writes a JSON array of objects to `path`.
inline void writeJson(const std::string& path, const std::vector<Json>& rows) {
    std::FILE* f = std::fopen(path.c_str(), "w");
    if (!f) return;
    std::fprintf(f, "[\n");
    for (std::size_t i = 0; i < rows.size(); ++i) std::fprintf(f, "  %s%s\n", rows[i].text().c_str(), i + 1 < rows.size() ? "," : "");
    std::fprintf(f, "]\n");
    std::fclose(f);
}

}  // namespace bench
