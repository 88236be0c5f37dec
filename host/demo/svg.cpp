#include "svg.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>

#include "text.hpp"

namespace quatvk::demo::svg {

namespace {

std::string num(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.2f", v);
    return b;
}

struct Range {
    double lo = std::numeric_limits<double>::infinity(), hi = -std::numeric_limits<double>::infinity();
    void add(double v) {
        if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
    }
    bool empty() const { return !(lo <= hi); }
};

struct Scale {
    double lo, hi, p0, p1;
    bool log;
    double operator()(double v) const {
        double a = log ? std::log10(v) : v, l = log ? std::log10(lo) : lo, h = log ? std::log10(hi) : hi;
        return p0 + (a - l) / (h - l) * (p1 - p0);
    }
};

/// The axis range: given, or the data's padded to ticks.
void resolve(const Axis& ax, Range r, double& lo, double& hi, bool forceZero) {
    if (ax.lo != ax.hi) {
        lo = ax.lo, hi = ax.hi;
        return;
    }
    if (r.empty()) r.lo = 0, r.hi = 1;
    if (forceZero && !ax.log) r.lo = std::min(r.lo, 0.0);
    if (ax.log) {
        lo = std::pow(10, std::floor(std::log10(r.lo)));
        hi = std::pow(10, std::ceil(std::log10(r.hi)));
        if (hi <= lo) hi = lo * 10;
        return;
    }
    if (r.hi - r.lo < 1e-12 * std::max(1.0, std::fabs(r.hi))) r.lo -= 0.5, r.hi += 0.5;
    auto t = niceTicks(r.lo, r.hi);
    double step = t.size() > 1 ? t[1] - t[0] : 1;
    lo = std::floor(r.lo / step + 1e-9) * step;
    hi = std::ceil(r.hi / step - 1e-9) * step;
}

std::vector<double> logTicks(double lo, double hi) {
    std::vector<double> t;
    for (double v = lo; v <= hi * 1.0001; v *= 10) t.push_back(v);
    return t;
}

std::string axisTitle(const Axis& a) { return a.unit.empty() ? a.label : a.label + " (" + a.unit + ")"; }

}  // namespace

std::string escape(const std::string& s) {
    std::string o;
    for (std::size_t i = 0; i < s.size(); ++i) {
        const char c = s[i];
        if (const std::size_t n = text::xmlCharLength(s, i); n != 1) {
            // a multi-byte character as it is; a byte XML cannot carry (a control character,
            // invalid UTF-8: a Latin-1 file name) becomes U+FFFD, so the document stays well-formed
            if (n == 0) o += "\xEF\xBF\xBD";
            else o.append(s, i, n);
            if (n > 1) i += n - 1;
            continue;
        }
        switch (c) {
            case '&': o += "&amp;"; break;
            case '<': o += "&lt;"; break;
            case '>': o += "&gt;"; break;
            case '"': o += "&quot;"; break;
            case '\'': o += "&#39;"; break;
            default: o += c;
        }
    }
    return o;
}

std::vector<double> niceTicks(double lo, double hi, int target) {
    std::vector<double> t;
    if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi)) return {lo};
    double raw = (hi - lo) / std::max(1, target - 1);
    double mag = std::pow(10, std::floor(std::log10(raw)));
    double step = mag;
    for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
        if (m * mag >= raw) {
            step = m * mag;
            break;
        }
    for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + 1e-9 * step; v += step)
        t.push_back(std::fabs(v) < 1e-12 * step ? 0.0 : v);
    return t;
}

std::string tickText(double v, double step) {
    char b[32];
    double a = std::fabs(v);
    if (a != 0 && (a >= 1e5 || a < 1e-3)) {
        std::snprintf(b, sizeof b, "%.0e", v);
        return b;
    }
    int digits = step > 0 ? std::max(0, int(std::ceil(-std::log10(step) - 1e-9))) : 0;
    if (step > 0 && std::fabs(step * std::pow(10, digits) - std::round(step * std::pow(10, digits))) > 1e-6) ++digits;
    std::snprintf(b, sizeof b, "%.*f", std::min(digits, 6), v);
    return b;
}

std::string Plot::render(double X, double Y, double W, double H) const {
    const double ml = 64, mr = 16, mt = 30, mb = 46;
    double px0 = X + ml, px1 = X + W - mr, py0 = Y + H - mb, py1 = Y + mt;  // py0 bottom
    const bool bars = !categories.empty();
    Range rx, ry;
    for (const auto& s : series) {
        for (std::size_t i = 0; i < s.y.size(); ++i) {
            if (!bars) rx.add(s.x[i]);
            if (!y.log || s.y[i] > 0) ry.add(s.y[i]);
        }
    }
    for (const auto& b : bands) rx.add(b.x0), rx.add(b.x1);
    double xlo, xhi, ylo, yhi;
    if (bars) xlo = 0, xhi = double(categories.size());
    else resolve(x, rx, xlo, xhi, false);
    resolve(y, ry, ylo, yhi, bars);
    if (equalAspect && !bars) {  // widen the range of the axis that has room to spare
        double sx = (xhi - xlo) / (px1 - px0), sy = (yhi - ylo) / (py0 - py1);
        if (sx > sy) {
            double c = (ylo + yhi) / 2, h = sx * (py0 - py1) / 2;
            ylo = c - h, yhi = c + h;
        } else {
            double c = (xlo + xhi) / 2, h = sy * (px1 - px0) / 2;
            xlo = c - h, xhi = c + h;
        }
    }
    Scale sx{xlo, xhi, px0, px1, x.log && !bars}, sy{ylo, yhi, py0, py1, y.log};
    std::string o = "<g class=\"plot\">\n";
    o += "<rect x=\"" + num(px0) + "\" y=\"" + num(py1) + "\" width=\"" + num(px1 - px0) + "\" height=\"" +
         num(py0 - py1) + "\" fill=\"#ffffff\" stroke=\"none\"/>\n";
    // bands
    std::map<std::string, std::string> legendBands;
    for (const auto& b : bands) {
        double a = std::clamp(sx(b.x0), px0, px1), c = std::clamp(sx(b.x1), px0, px1);
        if (c - a < 0.8) c = a + 0.8;
        o += "<rect x=\"" + num(a) + "\" y=\"" + num(py1) + "\" width=\"" + num(c - a) + "\" height=\"" +
             num(py0 - py1) + "\" fill=\"" + b.color + "\" fill-opacity=\"0.45\" stroke=\"none\"/>\n";
        if (!b.name.empty()) legendBands.emplace(b.name, b.color);
    }
    // grid and ticks
    auto xt = bars ? std::vector<double>{} : (x.log ? logTicks(xlo, xhi) : niceTicks(xlo, xhi, 7));
    auto yt = y.log ? logTicks(ylo, yhi) : niceTicks(ylo, yhi, 6);
    double xstep = xt.size() > 1 ? xt[1] - xt[0] : 1, ystep = yt.size() > 1 ? yt[1] - yt[0] : 1;
    std::string grid, ticks;
    for (double v : xt) {
        if (v < xlo - 1e-9 || v > xhi + 1e-9) continue;
        double p = sx(v);
        grid += "M" + num(p) + " " + num(py0) + "V" + num(py1);
        ticks += "M" + num(p) + " " + num(py0) + "v5";
        o += "<text x=\"" + num(p) + "\" y=\"" + num(py0 + 18) + "\" text-anchor=\"middle\" font-size=\"11\">" +
             escape(x.log ? tickText(v, v) : tickText(v, xstep)) + "</text>\n";
    }
    for (double v : yt) {
        if (v < ylo - 1e-9 * std::fabs(ystep) || v > yhi + 1e-9 * std::fabs(ystep)) continue;
        double p = sy(v);
        grid += "M" + num(px0) + " " + num(p) + "H" + num(px1);
        ticks += "M" + num(px0) + " " + num(p) + "h-5";
        o += "<text x=\"" + num(px0 - 8) + "\" y=\"" + num(p + 4) + "\" text-anchor=\"end\" font-size=\"11\">" +
             escape(y.log ? tickText(v, v) : tickText(v, ystep)) + "</text>\n";
    }
    if (!grid.empty()) o += "<path d=\"" + grid + "\" stroke=\"#e5e5e5\" stroke-width=\"1\" fill=\"none\"/>\n";
    // data
    const std::size_t nb = std::max<std::size_t>(
        1, std::count_if(series.begin(), series.end(), [](const Series& s) { return s.kind == Series::Bars; }));
    std::size_t bi = 0;
    o += "<g clip-path=\"none\">\n";
    for (const auto& s : series) {
        if (s.kind == Series::Line) {
            std::string pts;
            auto flush = [&] {
                if (pts.find(' ') != std::string::npos)
                    o += "<polyline points=\"" + pts + "\" fill=\"none\" stroke=\"" + s.color + "\" stroke-width=\"" +
                         num(s.width) + "\"" + (s.dash.empty() ? "" : " stroke-dasharray=\"" + s.dash + "\"") +
                         " stroke-linejoin=\"round\"/>\n";
                pts.clear();
            };
            for (std::size_t i = 0; i < s.y.size(); ++i) {
                if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]) || (y.log && s.y[i] <= 0)) {
                    flush();
                    continue;
                }
                double a = std::clamp(sx(s.x[i]), px0 - 1, px1 + 1), b = std::clamp(sy(s.y[i]), py1 - 1, py0 + 1);
                if (!pts.empty()) pts += ' ';
                pts += num(a);
                pts += ',';
                pts += num(b);
            }
            flush();
        } else if (s.kind == Series::Markers) {
            std::string d;
            double r = s.width;
            for (std::size_t i = 0; i < s.y.size(); ++i) {
                if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]) || (y.log && s.y[i] <= 0)) continue;
                double a = sx(s.x[i]), b = sy(s.y[i]);
                if (a < px0 - 1 || a > px1 + 1 || b < py1 - 1 || b > py0 + 1) continue;
                d += "M" + num(a - r) + " " + num(b) + "a" + num(r) + " " + num(r) + " 0 1 0 " + num(2 * r) + " 0a" +
                     num(r) + " " + num(r) + " 0 1 0 " + num(-2 * r) + " 0";
            }
            if (!d.empty()) o += "<path d=\"" + d + "\" fill=\"" + s.color + "\" stroke=\"none\"/>\n";
        } else {
            double gw = (px1 - px0) / double(categories.size()), bw = gw * 0.7 / double(nb);
            for (std::size_t i = 0; i < s.y.size() && i < categories.size(); ++i) {
                if (!std::isfinite(s.y[i]) || (y.log && s.y[i] <= 0)) continue;
                double a = px0 + gw * double(i) + gw * 0.15 + bw * double(bi), top = std::max(sy(s.y[i]), py1);
                double base = y.log ? py0 : sy(std::max(0.0, ylo));
                o += "<rect x=\"" + num(a) + "\" y=\"" + num(top) + "\" width=\"" + num(bw) + "\" height=\"" +
                     num(std::max(0.0, base - top)) + "\" fill=\"" + s.color + "\"/>\n";
            }
            ++bi;
        }
    }
    o += "</g>\n";
    for (const auto& l : labels)
        o += "<text x=\"" + num(sx(l.x)) + "\" y=\"" + num(sy(l.y)) +
             "\" text-anchor=\"middle\" font-size=\"11\" fill=\"#333333\">" + escape(l.text) + "</text>\n";
    if (bars) {
        double gw = (px1 - px0) / double(categories.size());
        for (std::size_t i = 0; i < categories.size(); ++i)
            o += "<text x=\"" + num(px0 + gw * (double(i) + 0.5)) + "\" y=\"" + num(py0 + 16) +
                 "\" text-anchor=\"middle\" font-size=\"10\">" + escape(categories[i]) + "</text>\n";
    }
    // frame, ticks, titles
    o += "<path d=\"M" + num(px0) + " " + num(py1) + "V" + num(py0) + "H" + num(px1) + (ticks.empty() ? "" : ticks) +
         "\" stroke=\"#333333\" stroke-width=\"1\" fill=\"none\"/>\n";
    o += "<text x=\"" + num((px0 + px1) / 2) + "\" y=\"" + num(Y + 18) +
         "\" text-anchor=\"middle\" font-size=\"13\" font-weight=\"bold\">" + escape(title) + "</text>\n";
    o += "<text x=\"" + num((px0 + px1) / 2) + "\" y=\"" + num(Y + H - 8) +
         "\" text-anchor=\"middle\" font-size=\"12\">" + escape(axisTitle(x)) + "</text>\n";
    o += "<text transform=\"translate(" + num(X + 14) + " " + num((py0 + py1) / 2) +
         ") rotate(-90)\" text-anchor=\"middle\" font-size=\"12\">" + escape(axisTitle(y)) + "</text>\n";
    // legend (top right, inside)
    std::vector<std::pair<const Series*, std::pair<std::string, std::string>>> items;
    for (const auto& s : series)
        if (!s.name.empty()) items.push_back({&s, {s.name, s.color}});
    for (const auto& [n, c] : legendBands) items.push_back({nullptr, {n, c}});
    if (!items.empty()) {
        std::size_t longest = 0;
        for (const auto& it : items) longest = std::max(longest, it.second.first.size());
        double lw = 34 + 6.2 * double(longest), lh = 16 * double(items.size()) + 8;
        double lx = px1 - lw - 6, ly = legendBottom ? py0 - lh - 6 : py1 + 6;
        o += "<rect x=\"" + num(lx) + "\" y=\"" + num(ly) + "\" width=\"" + num(lw) + "\" height=\"" + num(lh) +
             "\" fill=\"#ffffff\" fill-opacity=\"0.85\" stroke=\"#999999\" stroke-width=\"0.5\"/>\n";
        for (std::size_t i = 0; i < items.size(); ++i) {
            double yy = ly + 12 + 16 * double(i);
            const Series* s = items[i].first;
            const std::string& color = items[i].second.second;
            if (!s || s->kind == Series::Bars)
                o += "<rect x=\"" + num(lx + 6) + "\" y=\"" + num(yy - 5) + "\" width=\"18\" height=\"9\" fill=\"" +
                     color + "\"" + (s ? "" : " fill-opacity=\"0.45\"") + "/>\n";
            else if (s->kind == Series::Markers)
                o += "<circle cx=\"" + num(lx + 15) + "\" cy=\"" + num(yy) + "\" r=\"3\" fill=\"" + color + "\"/>\n";
            else
                o += "<path d=\"M" + num(lx + 6) + " " + num(yy) + "h18\" stroke=\"" + color + "\" stroke-width=\"2\"" +
                     (s->dash.empty() ? "" : " stroke-dasharray=\"" + s->dash + "\"") + "/>\n";
            o += "<text x=\"" + num(lx + 30) + "\" y=\"" + num(yy + 4) + "\" font-size=\"11\">" +
                 escape(items[i].second.first) + "</text>\n";
        }
    }
    o += "</g>\n";
    return o;
}

std::string document(const std::vector<Plot>& panels, double panelWidth, double height, const std::string& title,
                     bool standalone) {
    double top = title.empty() ? 0 : 26;
    double W = panelWidth * double(panels.size()), H = height + top;
    std::string o;
    if (standalone) o += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
    o += "<svg" + std::string(standalone ? " xmlns=\"http://www.w3.org/2000/svg\"" : "") + " width=\"" + num(W) +
         "\" height=\"" + num(H) + "\" viewBox=\"0 0 " + num(W) + " " + num(H) + "\" font-family=\"sans-serif\">\n";
    o += "<rect width=\"" + num(W) + "\" height=\"" + num(H) + "\" fill=\"#fafafa\"/>\n";
    if (!title.empty())
        o += "<text x=\"" + num(W / 2) + "\" y=\"18\" text-anchor=\"middle\" font-size=\"15\" font-weight=\"bold\">" +
             escape(title) + "</text>\n";
    for (std::size_t i = 0; i < panels.size(); ++i)
        o += panels[i].render(panelWidth * double(i), top, panelWidth, height);
    o += "</svg>\n";
    return o;
}

}  // namespace quatvk::demo::svg
