// A small SVG writer for `quatvk bench --svg`: one panel per operation, items/s against n (both
// log scales), one line per backend, and the two ceilings as dashed lines (memcpy bandwidth and
// the device copy kernel, divided by the op's bytes per item).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include "bench_lib.hpp"

namespace quatvk::bench {

namespace {

std::string esc(const std::string& s) {
    std::string o;
    for (char c : s) {
        if (c == '<') o += "&lt;";
        else if (c == '>') o += "&gt;";
        else if (c == '&') o += "&amp;";
        else if (c == '"') o += "&quot;";
        else o += c;
    }
    return o;
}

std::string fmt(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.1f", v);
    return b;
}

const std::map<std::string, std::string> kColour = {
    {"gpu", "#d62728"}, {"cpu_ref", "#1f77b4"}, {"glm", "#2ca02c"}, {"eigen", "#9467bd"}, {"plain_loop", "#ff7f0e"}};

}  // namespace

std::string svg(const Report& rep) {
    // Series: op -> backend -> (n, items/s), swept ops only (a group op has one point: drawn as a dot).
    std::map<std::string, std::map<std::string, std::vector<std::pair<double, double>>>> s;
    std::vector<std::string> order;
    for (const auto& [op, b] : rep.bytesPerItem) order.push_back(op);
    for (const auto& r : rep.results) {
        if (std::find(order.begin(), order.end(), r.op) == order.end() || !r.n || !r.items_per_s) continue;
        s[r.op][r.backend].push_back({*r.n, *r.items_per_s});
        if (r.backend == "gpu" && r.e2e_ms && *r.e2e_ms > 0)
            s[r.op]["gpu_e2e"].push_back({*r.n, *r.n / (*r.e2e_ms * 1e-3)});
    }
    const double memcpy = rep.header.value("memcpy_gb_per_s", 0.0);
    const double devcopy = rep.header.contains("device_copy_gb_per_s") && rep.header["device_copy_gb_per_s"].is_number()
                               ? rep.header["device_copy_gb_per_s"].get<double>()
                               : 0.0;
    const int cols = 3, pw = 360, ph = 260, ml = 60, mr = 24, mt = 28, mb = 40;
    const int rows = int((order.size() + cols - 1) / cols);
    const int W = cols * pw + 20, H = rows * ph + 80;
    std::ostringstream o;
    o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H
      << "\" font-family=\"sans-serif\" font-size=\"11\">\n";
    o << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
    o << "<text x=\"10\" y=\"18\" font-size=\"14\">quatvk bench: items/s vs n on "
      << esc(rep.header.value("device", std::string("?"))) << " (" << esc(rep.header.value("date", std::string()))
      << ", " << esc(rep.header.value("git_commit", std::string())).substr(0, 12)
      << ")</text>\n<text x=\"10\" y=\"52\">gpu: device time; gpu e2e (thin dashed): end to end from and to the "
         "caller's memory; "
         "grey dashed: memcpy ceiling; grey dotted: device copy kernel ceiling</text>\n";
    // legend
    int lx = 10;
    for (const auto& [b, c] : kColour) {
        o << "<line x1=\"" << lx << "\" y1=\"34\" x2=\"" << lx + 18 << "\" y2=\"34\" stroke=\"" << c
          << "\" stroke-width=\"2\"/>"
          << "<text x=\"" << lx + 22 << "\" y=\"38\">" << b << "</text>\n";
        lx += 100;
    }
    for (std::size_t k = 0; k < order.size(); ++k) {
        const std::string& op = order[k];
        const int x0 = int(k % cols) * pw, y0 = 64 + int(k / cols) * ph;
        const double bpi = [&] {
            for (const auto& [o2, b] : rep.bytesPerItem)
                if (o2 == op) return b;
            return 0.0;
        }();
        double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
        for (const auto& [b, pts] : s[op])
            for (auto [n, y] : pts)
                xmin = std::min(xmin, n), xmax = std::max(xmax, n), ymin = std::min(ymin, y), ymax = std::max(ymax, y);
        std::vector<std::pair<double, const char*>> ceilings;
        if (bpi > 0 && memcpy > 0) ceilings.push_back({memcpy * 1e9 / bpi, "6,4"});
        if (bpi > 0 && devcopy > 0) ceilings.push_back({devcopy * 1e9 / bpi, "2,3"});
        for (auto [c, d] : ceilings) ymax = std::max(ymax, c), ymin = std::min(ymin, c);
        o << "<g><rect x=\"" << x0 + ml << "\" y=\"" << y0 + mt << "\" width=\"" << pw - ml - mr << "\" height=\""
          << ph - mt - mb << "\" fill=\"none\" stroke=\"#888\"/>\n<text x=\"" << x0 + ml << "\" y=\"" << y0 + mt - 6
          << "\" font-size=\"13\">" << esc(op) << "</text>\n";
        if (!(xmin <= xmax) || !(ymin <= ymax) || ymin <= 0) {
            o << "</g>\n";
            continue;
        }
        const double lx0 = std::floor(std::log2(xmin)), lx1 = std::max(std::ceil(std::log2(xmax)), lx0 + 1);
        const double ly0 = std::floor(std::log10(ymin)), ly1 = std::max(std::ceil(std::log10(ymax)), ly0 + 1);
        auto X = [&](double n) { return x0 + ml + (std::log2(n) - lx0) / (lx1 - lx0) * (pw - ml - mr); };
        auto Y = [&](double y) { return y0 + ph - mb - (std::log10(y) - ly0) / (ly1 - ly0) * (ph - mt - mb); };
        for (double e = ly0; e <= ly1; e += 1)
            o << "<text x=\"" << x0 + ml - 4 << "\" y=\"" << fmt(Y(std::pow(10, e)) + 4) << "\" text-anchor=\"end\">1e"
              << int(e) << "</text>\n";
        const double step = std::max(1.0, std::ceil((lx1 - lx0) / 6));
        for (double e = lx0; e <= lx1; e += step)
            o << "<text x=\"" << fmt(X(std::pow(2, e))) << "\" y=\"" << y0 + ph - mb + 14
              << "\" text-anchor=\"middle\">2^" << int(e) << "</text>\n";
        o << "<text x=\"" << x0 + ml + (pw - ml - mr) / 2 << "\" y=\"" << y0 + ph - 8
          << "\" text-anchor=\"middle\">n</text>\n";
        for (auto [c, dash] : ceilings)
            o << "<line x1=\"" << x0 + ml << "\" x2=\"" << x0 + pw - mr << "\" y1=\"" << fmt(Y(c)) << "\" y2=\""
              << fmt(Y(c)) << "\" stroke=\"#444\" stroke-dasharray=\"" << dash << "\"/>\n";
        for (auto& [b, pts] : s[op]) {
            std::sort(pts.begin(), pts.end());
            auto it = kColour.find(b);
            const std::string col = it == kColour.end() ? "#000" : it->second;
            const bool e2e = b == "gpu_e2e";
            const std::string col2 = e2e ? kColour.at("gpu") : col;
            if (pts.size() > 1) {
                o << "<polyline fill=\"none\" stroke=\"" << col2 << "\" stroke-width=\"" << (e2e ? "1" : "1.8")
                  << (e2e ? "\" stroke-dasharray=\"4,2" : "") << "\" points=\"";
                for (auto [n, y] : pts) o << fmt(X(n)) << ',' << fmt(Y(y)) << ' ';
                o << "\"/>\n";
            }
            for (auto [n, y] : pts)
                o << "<circle cx=\"" << fmt(X(n)) << "\" cy=\"" << fmt(Y(y)) << "\" r=\"" << (e2e ? "1.5" : "2.5")
                  << "\" fill=\"" << col2 << "\"/>\n";
        }
        o << "</g>\n";
    }
    o << "</svg>\n";
    return o.str();
}

}  // namespace quatvk::bench
