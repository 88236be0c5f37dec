// A small SVG plot writer for the demo's report: line plots, markers, shaded spans and grouped
// bars, with axes (units), ticks, labels and a legend. Output is well-formed XML; a standalone
// document carries the SVG namespace, a fragment for inline HTML does not need it.
#pragma once

#include <string>
#include <vector>

namespace quatvk::demo::svg {

struct Series {
    enum Kind { Line, Markers, Bars };
    std::string name;          ///< legend text ("" = not in the legend)
    std::vector<double> x, y;  ///< a NaN in y (or x) breaks a line; Bars: y per category, x unused
    Kind kind = Line;
    std::string color = "#1f77b4";
    std::string dash;    ///< stroke-dasharray, "" = solid
    double width = 1.5;  ///< line width or marker radius
};

/// A shaded vertical span x0..x1 (occlusion, gimbal-lock frames); the first of each name is in the legend.
struct Band {
    double x0, x1;
    std::string name, color = "#f4a582";
};

struct Label {  ///< text at data coordinates
    double x, y;
    std::string text;
};

struct Axis {
    std::string label, unit;  ///< shown as "label (unit)"
    double lo = 0, hi = 0;    ///< lo == hi: from the data (padded, rounded to ticks)
    bool log = false;         ///< log10 scale (values <= 0 are left out)
};

struct Plot {
    std::string title;
    Axis x, y;
    std::vector<Series> series;
    std::vector<Band> bands;
    std::vector<Label> labels;
    std::vector<std::string> categories;  ///< bar charts: one per bar group along x
    bool equalAspect = false;             ///< same scale on both axes (stick figures)
    bool legendBottom = false;            ///< legend in the bottom right corner (default top right)
    /// The plot as an SVG group in the box (x, y, w, h) of the enclosing document.
    std::string render(double x, double y, double w, double h) const;
};

/// A whole SVG document of panels side by side, each panelWidth x height, under an optional title.
/// standalone = true adds the XML declaration and the SVG namespace (a .svg file); false gives an
/// element for inline use in HTML.
std::string document(const std::vector<Plot>& panels, double panelWidth, double height, const std::string& title,
                     bool standalone);

/// "Nice" tick positions (1, 2, 5 x 10^k steps) covering [lo, hi] with about `target` ticks.
std::vector<double> niceTicks(double lo, double hi, int target = 6);
/// Tick label text: as few digits as the step needs.
std::string tickText(double v, double step);
/// XML text escaping (& < > " '); a byte XML 1.0 cannot carry (control characters, invalid
/// UTF-8) becomes U+FFFD (text.hpp).
std::string escape(const std::string& s);

}  // namespace quatvk::demo::svg
