// The demo's SVG plot writer (host/demo/svg.hpp).
#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "svg.hpp"

using namespace quatvk::demo;

namespace {

std::size_t count(const std::string& s, const std::string& what) {
    std::size_t n = 0;
    for (std::size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
    return n;
}

/// Tags balance and nest (a small well-formedness check; the CLI test runs xmllint on real output).
bool balanced(const std::string& s) {
    std::vector<std::string> stack;
    for (std::size_t p = s.find('<'); p != std::string::npos; p = s.find('<', p + 1)) {
        std::size_t e = s.find('>', p);
        if (e == std::string::npos) return false;
        std::string tag = s.substr(p + 1, e - p - 1);
        if (tag.empty() || tag[0] == '?' || tag[0] == '!') continue;
        if (tag.find('<') != std::string::npos) return false;
        if (tag.back() == '/') continue;
        std::string name = tag.substr(tag[0] == '/' ? 1 : 0, tag.find_first_of(" \n/", 1) - (tag[0] == '/' ? 1 : 0));
        if (tag[0] == '/') {
            if (stack.empty() || stack.back() != name) return false;
            stack.pop_back();
        } else stack.push_back(name);
    }
    return stack.empty();
}

svg::Plot linePlot() {
    svg::Plot p;
    p.title = "t <1> & \"q\"";
    p.x = {"time", "s"};
    p.y = {"speed", "deg/s"};
    svg::Series a{"first", {0, 1, 2, 3, 4}, {0, 1, NAN, 3, 4}};
    svg::Series b{"second", {0, 4}, {2, 2}, svg::Series::Line, "#ff0000", "4,2"};
    svg::Series m{"dots", {1, 2}, {1, 2}, svg::Series::Markers, "#000000"};
    p.series = {a, b, m};
    p.bands = {{1.5, 2.5, "occluded"}};
    return p;
}

}  // namespace

TEST_CASE("svg: nice ticks and tick labels", "[demo][svg]") {
    CHECK(svg::niceTicks(0, 10, 6) == std::vector<double>{0, 2, 4, 6, 8, 10});
    CHECK(svg::niceTicks(0, 1, 5) == std::vector<double>{0, 0.25, 0.5, 0.75, 1});
    auto t = svg::niceTicks(-3.7, 12.1, 6);
    REQUIRE(t == std::vector<double>{0, 5, 10});
    CHECK(t.front() >= -3.7);
    CHECK(t.back() <= 12.1);
    CHECK(std::fabs(t[1] - t[0] - 5) < 1e-12);
    CHECK(svg::tickText(0.5, 0.25) == "0.50");
    CHECK(svg::tickText(2, 1) == "2");
    CHECK(svg::tickText(1e6, 1e6) == "1e+06");
    CHECK(svg::escape("a<b & \"c\" 'd'>") == "a&lt;b &amp; &quot;c&quot; &#39;d&#39;&gt;");
}

TEST_CASE("svg: a line plot has axes, ticks, labels with units, legend, broken lines, markers, bands", "[demo][svg]") {
    std::string s = svg::document({linePlot()}, 600, 300, "title", true);
    CHECK(s.rfind("<?xml", 0) == 0);
    CHECK(count(s, "xmlns=\"http://www.w3.org/2000/svg\"") == 1);
    CHECK(balanced(s));
    CHECK(count(s, "<polyline") == 3);  // the NaN breaks "first" into two pieces, "second" is one
    CHECK(s.find("stroke-dasharray=\"4,2\"") != std::string::npos);
    CHECK(s.find(">time (s)</text>") != std::string::npos);
    CHECK(s.find(">speed (deg/s)</text>") != std::string::npos);
    CHECK(s.find("t &lt;1&gt; &amp; &quot;q&quot;") != std::string::npos);  // escaped title
    for (const char* l : {">first</text>", ">second</text>", ">dots</text>", ">occluded</text>"})
        CHECK(s.find(l) != std::string::npos);
    CHECK(s.find(">0</text>") != std::string::npos);  // x tick labels 0..4
    CHECK(s.find(">4</text>") != std::string::npos);
    CHECK(s.find("fill-opacity=\"0.45\"") != std::string::npos);  // the band
    // inline form: no namespace, no XML declaration
    std::string inl = svg::document({linePlot()}, 600, 300, "", false);
    CHECK(inl.find("http") == std::string::npos);
    CHECK(inl.rfind("<svg", 0) == 0);
    CHECK(balanced(inl));
}

TEST_CASE("svg: the data map onto the plot area (y grows downwards)", "[demo][svg]") {
    svg::Plot p;
    p.x = {"x", ""};
    p.y = {"y", ""};
    p.x.lo = 0, p.x.hi = 10, p.y.lo = 0, p.y.hi = 10;
    p.series = {{"", {0, 10}, {0, 10}}};
    std::string s = p.render(0, 0, 400, 300);
    // margins: left 64, right 16, top 30, bottom 46 -> (0,0) at (64, 254), (10,10) at (384, 30)
    CHECK(s.find("points=\"64.00,254.00 384.00,30.00\"") != std::string::npos);
}

TEST_CASE("svg: log axis and grouped bars", "[demo][svg]") {
    svg::Plot p;
    p.x = {"stage", ""};
    p.y = {"throughput", "items/s"};
    p.y.log = true;
    p.categories = {"one", "two"};
    p.series = {{"gpu", {}, {2e5, 3e7}, svg::Series::Bars}, {"cpu", {}, {1e6, 0}, svg::Series::Bars, "#999999"}};
    std::string s = svg::document({p}, 500, 300, "", false);
    CHECK(balanced(s));
    CHECK(s.find(">1e+05</text>") != std::string::npos);
    CHECK(s.find(">1e+08</text>") != std::string::npos);
    // 3 bars (the 0 cannot be drawn on a log axis) + background + plot area + 2 legend swatches + legend box
    CHECK(count(s, "<rect") == 3 + 2 + 2 + 1);
    CHECK(s.find(">one</text>") != std::string::npos);
}
