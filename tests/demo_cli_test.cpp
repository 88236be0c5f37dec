// quatvk demo end to end: the stage lines, the report folder (report.html self-contained and
// well-formed, every plot a well-formed .svg, summary.json), bad options, replacing the folder,
// --json, --export, and the report rendered by a real browser (headless Chromium) where installed.
#include <catch2/catch.hpp>

#include <zlib.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "support.hpp"

using quatvk_test::readFile;
using quatvk_test::runCli;
using quatvk_test::tempDir;
namespace fs = std::filesystem;

namespace {

int sh(const std::string& cmd) {
    int st = std::system(cmd.c_str());
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

bool haveXmllint() { return sh("command -v xmllint >/dev/null 2>&1") == 0; }

/// Everything in dir except the runner's own .stdin/.stdout/.stderr.
std::vector<std::string> entries(const std::string& dir) {
    std::vector<std::string> v;
    for (const auto& e : fs::directory_iterator(dir)) {
        std::string n = e.path().filename().string();
        if (n != ".stdin" && n != ".stdout" && n != ".stderr") v.push_back(n);
    }
    return v;
}

const char* kStages[] = {"1 poses", "2 resample SLERP", "2 resample NLERP", "3 joints",   "3 Euler",
                         "4 means", "5 skin LBS",       "5 skin DQS",       "6 validation"};

}  // namespace

TEST_CASE("demo cli: --seconds 1 --performers 2 writes the report folder", "[cli][gpu][demo]") {
    std::string dir = tempDir("demo-cli");
    auto r = runCli("demo --seconds 1 --performers 2 --out rep", "", dir);
    INFO(r.out << r.err);
    REQUIRE(r.rc == 0);
    for (const char* s : kStages) CHECK(r.out.find(std::string("\n") + s) != std::string::npos);
    CHECK(r.out.find("all stages ok") != std::string::npos);
    CHECK(r.out.find("report: rep/report.html") != std::string::npos);
    CHECK(r.err.find("%") == std::string::npos);  // no progress when stderr is not a terminal
    // the folder, swapped into place: nothing else left next to it
    CHECK(entries(dir) == std::vector<std::string>{"rep"});
    std::string rep = dir + "/rep";
    std::string html = readFile(rep + "/report.html");
    CHECK(html.find("http") == std::string::npos);  // self-contained: no links, no fetches
    CHECK(html.find("<script") == std::string::npos);
    CHECK(html.find("<link") == std::string::npos);
    CHECK(html.find("<img") == std::string::npos);
    std::size_t inlineSvg = 0;
    for (std::size_t p = html.find("<svg"); p != std::string::npos; p = html.find("<svg", p + 1)) ++inlineSvg;
    CHECK(inlineSvg == 6);
    for (const char* s : kStages) CHECK(html.find(std::string("<td class=\"l\">") + s) != std::string::npos);
    CHECK(html.find("quatvk align --groups") != std::string::npos);  // the reproducing commands
    std::size_t svgs = 0;
    for (const auto& e : fs::directory_iterator(rep)) {
        if (e.path().extension() != ".svg") continue;
        ++svgs;
        std::string s = readFile(e.path().string());
        INFO(e.path());
        CHECK((s.find("<polyline") != std::string::npos || s.find("<path") != std::string::npos));
        CHECK(s.find("xmlns=\"http://www.w3.org/2000/svg\"") != std::string::npos);
    }
    CHECK(svgs == 6);
    if (haveXmllint()) {  // well-formed XML (report.html is written as XHTML-compatible HTML5)
        CHECK(sh("xmllint --noout '" + rep + "/report.html'") == 0);
        CHECK(sh("xmllint --noout '" + rep + "'/*.svg") == 0);
    } else {
        WARN("xmllint not installed (Debian libxml2-utils): XML well-formedness not checked");
    }
    auto j = nlohmann::json::parse(readFile(rep + "/summary.json"));
    REQUIRE(j["stages"].size() == 9);
    for (const auto& s : j["stages"]) {
        INFO(s.dump());
        CHECK(s["verdict"] == "ok");
        for (const char* k : {"name", "items", "gpu_ms", "cpu_ms", "max_err_vs_cpu", "truth_err_median",
                              "truth_err_p99", "truth_err_max"})
            CHECK(s.contains(k));
    }
    CHECK(j["take"]["performers"] == 2);
    CHECK(j["take"]["frames"] == 121);
    CHECK(j["device"]["name"].get<std::string>().size() > 0);

    // a second run replaces the folder (a stray file in it is gone)
    { std::ofstream(rep + "/stray.txt") << "x"; }
    auto r2 = runCli("demo --seconds 0.5 --performers 1 --out rep --json", "", dir);
    REQUIRE(r2.rc == 0);
    CHECK_FALSE(fs::exists(rep + "/stray.txt"));
    CHECK(fs::exists(rep + "/report.html"));
    auto j2 = nlohmann::json::parse(r2.out);  // --json: summary.json on stdout instead of the table
    CHECK(j2["take"]["performers"] == 1);
    CHECK(entries(dir) == std::vector<std::string>{"rep"});
}

TEST_CASE("demo cli: bad options exit 2 and write nothing", "[cli][demo]") {
    std::string dir = tempDir("demo-bad");
    const std::pair<const char*, const char*> cases[] = {
        {"--performers 0", "--performers must be"},
        {"--performers x", "--performers"},
        {"--seconds -1", "--seconds must be"},
        {"--seconds nan", "--seconds"},
        {"--segments 1", "--segments must be"},
        {"--segments 99", "--segments must be"},
        {"--noise -1", "--noise"},
        {"--noise 6", "--noise (mm) must be 0..5"},
        {"--seed -3", "--seed must be"},
        {"--device cpu", "--device cpu"},
        {"--bogus", "--bogus"},
        {"--performers 4000 --seconds 600", "at most 10^7"},
        {"--out ''", "--out"},
    };
    for (const auto& [args, msg] : cases) {
        auto r = runCli(
            std::string("demo ") + args + (std::string(args).find("--out") == std::string::npos ? " --out rep" : ""),
            "", dir);
        INFO(args << "\nstderr: " << r.err);
        CHECK(r.rc == 2);
        CHECK(r.err.find(msg) != std::string::npos);
        CHECK(entries(dir).empty());
    }
    {  // QUATVK_DEVICE=cpu (honoured by the data commands) is refused like --device cpu, and says so
        std::string sub = dir + "/envcpu";
        std::filesystem::create_directories(sub);
        auto r = quatvk_test::runCliEnv("cd '" + sub + "' && QUATVK_DEVICE=cpu",
                                        "demo --seconds 0.5 --performers 1 --out rep");
        INFO("stderr: " << r.err);
        CHECK(r.rc == 2);
        CHECK(r.err.find("QUATVK_DEVICE=cpu") != std::string::npos);
        CHECK(entries(sub).empty());
        std::filesystem::remove(sub);
    }
    // an existing folder that the demo did not write is never replaced
    fs::create_directories(dir + "/mine");
    { std::ofstream(dir + "/mine/keep.txt") << "precious"; }
    auto r = runCli("demo --seconds 0.5 --performers 1 --out mine", "", dir);
    CHECK(r.rc == 2);
    CHECK(r.err.find("not written by quatvk demo") != std::string::npos);
    CHECK(readFile(dir + "/mine/keep.txt") == "precious");
    CHECK(entries(dir + "/mine") == std::vector<std::string>{"keep.txt"});
    auto h = runCli("demo --help", "", dir);
    CHECK(h.rc == 0);
    for (const char* o :
         {"--device", "--performers", "--seconds", "--segments", "--noise", "--seed", "--out", "--json", "--export"})
        CHECK(h.out.find(o) != std::string::npos);
}

TEST_CASE("demo cli: --export writes .npy files that the quatvk commands in the report read", "[cli][gpu][demo]") {
    std::string dir = tempDir("demo-export");
    auto r = runCli("demo --seconds 0.5 --performers 1 --segments 3 --out rep --export", "", dir);
    INFO(r.err);
    REQUIRE(r.rc == 0);
    std::string rep = dir + "/rep";
    for (const char* f : {"markers_src.npy", "markers_dst.npy", "marker_weights.npy", "poses.npy", "keys.npy",
                          "queries.npy", "tracks_slerp.npy", "tracks_nlerp.npy", "nlerp_pairs.npy",
                          "joint_parent_inv.npy", "joint_child.npy", "joints.npy", "euler_in.npy", "mean_in.npy"})
        CHECK(fs::exists(rep + "/" + f));
    CHECK(readFile(rep + "/report.html").find("were written by <code>--export</code>") != std::string::npos);
    // stage 1 again through `quatvk align`: the same poses (CSV out, 10 columns per group)
    auto a =
        runCli("align --groups --src markers_src.npy --dst markers_dst.npy --weights marker_weights.npy -o again.csv",
               "", rep);
    INFO(a.err);
    REQUIRE(a.rc == 0);
    auto again = quatvk_test::numbers(readFile(rep + "/again.csv"));
    auto j = nlohmann::json::parse(readFile(rep + "/summary.json"));
    std::size_t groups = j["take"]["pose_problems"];
    REQUIRE(again.size() == groups * 10);
    // stage 2 (SLERP) again through `quatvk slerp --tracks`
    auto s = runCli("slerp --tracks --keys keys.npy --times queries.npy --clamp -o again_tracks.csv", "", rep);
    INFO(s.err);
    CHECK(s.rc == 0);
    auto m = runCli("mean --groups -i mean_in.npy -o again_means.csv", "", rep);
    CHECK(m.rc == 0);
    CHECK(quatvk_test::numbers(readFile(rep + "/again_means.csv")).size() == 4 * (3 + 61));
    // stage 5 through `quatvk skin`, as the report gives it: a point per vertex per character
    const std::string html = readFile(rep + "/report.html"), skin = "quatvk skin --vertices";
    const std::size_t at = html.find(skin);
    REQUIRE(at != std::string::npos);
    std::string cmd = html.substr(at + 7, html.find('\n', at) - at - 7);
    cmd.replace(cmd.find("skin_lbs.npy"), 12, "again_skin.csv");
    auto k = runCli(cmd, "", rep);
    INFO(cmd << "\n" << k.err);
    REQUIRE(k.rc == 0);
    const std::size_t points = j["stages"][6]["items"];
    CHECK(quatvk_test::numbers(readFile(rep + "/again_skin.csv")).size() == 3 * points);
}

namespace {

/// Decodes an 8-bit RGB/RGBA PNG (non-interlaced) and returns the share of pixels that differ from
/// the most common colour (the page background); -1 if it is not such a PNG.
double nonBackgroundShare(const std::string& png, int& width, int& height) {
    if (png.size() < 33 || png.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0) return -1;
    auto be32 = [&](std::size_t p) {
        return (std::uint32_t(std::uint8_t(png[p])) << 24) | (std::uint32_t(std::uint8_t(png[p + 1])) << 16) |
               (std::uint32_t(std::uint8_t(png[p + 2])) << 8) | std::uint32_t(std::uint8_t(png[p + 3]));
    };
    std::string idat;
    int depth = 0, ctype = 0, interlace = 0;
    for (std::size_t p = 8; p + 8 <= png.size();) {
        std::uint32_t len = be32(p);
        std::string type = png.substr(p + 4, 4);
        if (type == "IHDR") {
            width = int(be32(p + 8)), height = int(be32(p + 12));
            depth = std::uint8_t(png[p + 16]), ctype = std::uint8_t(png[p + 17]), interlace = std::uint8_t(png[p + 20]);
        } else if (type == "IDAT") idat += png.substr(p + 8, len);
        p += 12 + len;
    }
    if (depth != 8 || (ctype != 2 && ctype != 6) || interlace != 0 || width <= 0 || height <= 0) return -1;
    const int bpp = ctype == 6 ? 4 : 3;
    const std::size_t stride = std::size_t(width) * bpp;
    std::vector<unsigned char> raw((stride + 1) * std::size_t(height));
    uLongf n = uLongf(raw.size());
    if (uncompress(raw.data(), &n, reinterpret_cast<const Bytef*>(idat.data()), uLong(idat.size())) != Z_OK ||
        n != raw.size())
        return -1;
    std::vector<unsigned char> img(stride * std::size_t(height)), prev(stride, 0);
    for (int y = 0; y < height; ++y) {
        const unsigned char* row = &raw[std::size_t(y) * (stride + 1)];
        unsigned char* out = &img[std::size_t(y) * stride];
        for (std::size_t x = 0; x < stride; ++x) {
            int a = x >= std::size_t(bpp) ? out[x - bpp] : 0, b = prev[x],
                c = x >= std::size_t(bpp) ? prev[x - bpp] : 0, v = row[1 + x];
            switch (row[0]) {
                case 0: break;
                case 1: v += a; break;
                case 2: v += b; break;
                case 3: v += (a + b) / 2; break;
                case 4: {
                    int pa = std::abs(b - c), pb = std::abs(a - c), pc = std::abs(a + b - 2 * c);
                    v += (pa <= pb && pa <= pc) ? a : (pb <= pc ? b : c);
                    break;
                }
                default: return -1;
            }
            out[x] = static_cast<unsigned char>(v);
        }
        std::copy(out, out + stride, prev.begin());
    }
    std::map<std::uint32_t, std::size_t> hist;
    for (std::size_t i = 0; i < img.size(); i += bpp)
        hist[(std::uint32_t(img[i]) << 16) | (std::uint32_t(img[i + 1]) << 8) | img[i + 2]]++;
    std::size_t most = 0;
    for (const auto& [c, k] : hist) most = std::max(most, k);
    return 1.0 - double(most) / double(std::size_t(width) * std::size_t(height));
}

}  // namespace

// Not [gpu]: the synchronization-validation rerun adds nothing to a browser check.
TEST_CASE("demo cli: report.html renders in headless Chromium", "[cli][demo][browser]") {
    if (!fs::exists("/usr/bin/chromium")) {
        std::fprintf(
            stderr,
            "SKIPPED: /usr/bin/chromium is not installed (Debian package chromium); the report is not rendered\n");
        std::exit(77);  // CTest: skipped (SKIP_RETURN_CODE), never passed
    }
    std::string dir = tempDir("demo-browser");
    auto r = runCli("demo --seconds 1 --performers 2 --out rep", "", dir);
    if (r.rc == 3 && !std::getenv("QUATVK_REQUIRE_DEVICE")) {
        std::fprintf(stderr, "SKIPPED: no Vulkan device\n%s", r.err.c_str());
        std::exit(77);
    }
    REQUIRE(r.rc == 0);
    std::string flags =
        "--headless --no-sandbox --disable-gpu --disable-background-networking --disable-component-update "
        "--disable-sync --no-first-run --user-data-dir='" +
        dir + "/profile'";
    std::string url = "file://" + dir + "/rep/report.html";
    // the DOM the browser built: the six inline plots as svg elements with their lines, the table
    REQUIRE(sh("cd '" + dir + "' && timeout 120 /usr/bin/chromium " + flags + " --dump-dom '" + url +
               "' >dom.html 2>/dev/null") == 0);
    std::string dom = readFile(dir + "/dom.html");
    std::size_t svg = 0, poly = 0;
    for (std::size_t p = dom.find("<svg"); p != std::string::npos; p = dom.find("<svg", p + 1)) ++svg;
    for (std::size_t p = dom.find("<polyline"); p != std::string::npos; p = dom.find("<polyline", p + 1)) ++poly;
    CHECK(svg == 6);
    CHECK(poly >= 10);
    CHECK(dom.find("6 validation") != std::string::npos);
    CHECK(dom.find("twist sweep") != std::string::npos);  // the skinning plot
    CHECK(dom.find("</html>") != std::string::npos);
    // a screenshot: the page is drawn (not blank): a good share of pixels differ from the background
    REQUIRE(sh("cd '" + dir + "' && timeout 120 /usr/bin/chromium " + flags +
               " --window-size=1280,2400 --screenshot='" + dir + "/shot.png' '" + url + "' >/dev/null 2>&1") == 0);
    int w = 0, h = 0;
    double share = nonBackgroundShare(readFile(dir + "/shot.png"), w, h);
    CHECK(w == 1280);
    CHECK(h == 2400);
    INFO("non-background share " << share);
    CHECK(share > 0.05);
    // and a blank page does give a blank screenshot (the measure can fail)
    quatvk_test::writeFile(dir, "blank.html", "<!DOCTYPE html><html><body></body></html>");
    REQUIRE(sh("cd '" + dir + "' && timeout 120 /usr/bin/chromium " + flags + " --window-size=400,300 --screenshot='" +
               dir + "/blank.png' 'file://" + dir + "/blank.html' >/dev/null 2>&1") == 0);
    CHECK(nonBackgroundShare(readFile(dir + "/blank.png"), w, h) < 0.001);
}

TEST_CASE("demo cli: an --out folder that cannot be written is exit 3 before the run", "[cli][demo]") {
    // Checked before the device is opened: no stage runs (nothing on stdout), nothing is left.
    std::string dir = tempDir("demo-out");
    { std::ofstream(dir + "/afile") << "x"; }
    const std::pair<std::string, std::string> cases[] = {
        {"nodir/rep", "cannot write the report folder nodir/rep: No such file or directory"},
        {"afile/rep", "cannot write the report folder afile/rep: Not a directory"},
    };
    for (const auto& [out, msg] : cases) {
        auto r = runCli("demo --seconds 0.5 --performers 1 --out " + out, "", dir);
        INFO(out << "\n" << r.out << r.err);
        CHECK(r.rc == 3);
        CHECK_THAT(r.err, Catch::Contains(msg));
        CHECK(r.out.empty());
        CHECK(entries(dir) == std::vector<std::string>{"afile"});
    }
    for (const char* out : {"/", ".", "..", "rep/.."}) {
        auto r = runCli(std::string("demo --seconds 0.5 --performers 1 --out ") + out, "", dir);
        INFO(out << "\n" << r.err);
        CHECK(r.rc == 2);
        CHECK_THAT(r.err, Catch::Contains("--out must name a folder"));
        CHECK(r.out.empty());
    }
    // a read-only and a full file system (a private mount namespace; unshare -rm needs no
    // privileges where user namespaces are on)
    if (sh("unshare -rm true") != 0) {
        WARN("unshare -rm is not available here: read-only and full file systems are not checked");
        return;
    }
    fs::create_directories(dir + "/mnt");
    const std::string q = QUATVK_CLI_PATH " demo --seconds 0.5 --performers 1 --out mnt/rep";
    const std::pair<std::string, std::string> mounts[] = {
        {"mount -t tmpfs -o ro,size=1m none mnt", "cannot write the report folder mnt/rep: Read-only file system"},
        {"mount -t tmpfs -o size=64k none mnt && { dd if=/dev/zero of=mnt/fill bs=4k 2>/dev/null; true; }",
         "cannot write the report folder mnt/rep: No space left on device"},
    };
    for (const auto& [mnt, msg] : mounts) {
        INFO(mnt);
        const int rc = sh("cd '" + dir + "' && unshare -rm sh -c '" + mnt + " && " + q +
                          " >out.txt 2>err.txt; rc=$?; ls -A mnt >>err.txt; exit $rc'");
        const std::string err = readFile(dir + "/err.txt"), out = readFile(dir + "/out.txt");
        INFO(out << err);
        CHECK(rc == 3);
        CHECK_THAT(err, Catch::Contains(msg));
        CHECK(out.empty());
        CHECK(err.find(".rep.") == std::string::npos);  // no probe or temporary left in the folder
        fs::remove(dir + "/err.txt");
        fs::remove(dir + "/out.txt");
    }
}
