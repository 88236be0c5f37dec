#include "bvh.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "quatvk/errors.hpp"
#include "text.hpp"

namespace quatvk::demo {

std::string BvhJoint::rotationOrder() const {
    std::string o;
    for (BvhChannel c : channels)
        if (c == BvhChannel::Xrotation) o += 'X';
        else if (c == BvhChannel::Yrotation) o += 'Y';
        else if (c == BvhChannel::Zrotation) o += 'Z';
    if (o.empty()) return o;
    for (char a : {'X', 'Y', 'Z'})
        if (o.size() < 3 && o.find(a) == std::string::npos) o += a;
    return o;
}

namespace {

struct Lexer {
    std::string_view text;
    std::string source;
    std::size_t pos = 0, line = 1;

    [[noreturn]] void fail(const std::string& msg, std::size_t at = 0) const {
        throw InputError(source + ":" + std::to_string(at ? at : line) + ": " + msg);
    }
    void skipSpace() {
        while (pos < text.size() && (text[pos] == ' ' || text[pos] == '\t' || text[pos] == '\r' || text[pos] == '\n')) {
            if (text[pos] == '\n') ++line;
            ++pos;
        }
    }
    bool atEnd() {
        skipSpace();
        return pos >= text.size();
    }
    std::string_view word() {
        skipSpace();
        if (pos >= text.size()) fail("unexpected end of file");
        std::size_t b = pos;
        while (pos < text.size() && !std::isspace(static_cast<unsigned char>(text[pos]))) ++pos;
        return text.substr(b, pos - b);
    }
    void expect(std::string_view w) {
        std::string_view got = word();
        if (got != w) fail("expected '" + std::string(w) + "', found '" + std::string(got) + "'");
    }
    double number(const char* what) {
        std::string_view w = word();
        double v = 0;
        auto [p, ec] = std::from_chars(w.data(), w.data() + w.size(), v);
        if (ec != std::errc() || p != w.data() + w.size() || !std::isfinite(v))
            fail(std::string("expected a number (") + what + "), found '" + std::string(w) + "'");
        return v;
    }
    std::size_t column(std::size_t at) const {  // 1-based column of text[at] on its line
        const std::size_t nl = text.rfind('\n', at == 0 ? 0 : at - 1);
        return at == 0 || nl == std::string_view::npos ? at + 1 : at - nl;
    }
    std::string restOfLine(std::size_t* start = nullptr) {  // for joint names (may contain spaces in some exporters)
        while (pos < text.size() && (text[pos] == ' ' || text[pos] == '\t')) ++pos;
        std::size_t b = pos;
        if (start) *start = b;
        while (pos < text.size() && text[pos] != '\n' && text[pos] != '\r') ++pos;
        std::string s(text.substr(b, pos - b));
        while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
        return s;
    }
};

BvhChannel channelOf(Lexer& lx, std::string_view w) {
    static const std::pair<const char*, BvhChannel> names[] = {
        {"Xposition", BvhChannel::Xposition}, {"Yposition", BvhChannel::Yposition},
        {"Zposition", BvhChannel::Zposition}, {"Xrotation", BvhChannel::Xrotation},
        {"Yrotation", BvhChannel::Yrotation}, {"Zrotation", BvhChannel::Zrotation}};
    for (const auto& [n, c] : names)
        if (w == n) return c;
    lx.fail("unknown channel '" + std::string(w) +
            "' (expected Xposition, Yposition, Zposition, Xrotation, Yrotation or Zrotation)");
}

void parseJoint(Lexer& lx, Bvh& b, int parent, int depth) {
    if (depth > 256) lx.fail("hierarchy nested deeper than 256 joints");
    BvhJoint j;
    j.line = lx.line;
    std::size_t nameAt = 0;
    j.name = lx.restOfLine(&nameAt);
    if (j.name.empty()) lx.fail("a joint without a name");
    // The name goes into report.html, the SVG plots and summary.json: it must be text that XML
    // and JSON carry (UTF-8, no control characters). Refused here, with its line and column,
    // rather than written as a report that no reader accepts.
    if (const std::size_t bad = text::firstBadByte(j.name); bad != std::string::npos) {
        std::string shown;
        for (std::size_t i = 0; i < j.name.size();) {
            const std::size_t n = text::xmlCharLength(j.name, i);
            if (n) {
                shown.append(j.name, i, n);
                i += n;
                continue;
            }
            char hex[8];
            std::snprintf(hex, sizeof hex, "\\x%02X", static_cast<unsigned>(static_cast<unsigned char>(j.name[i])));
            shown += hex;
            ++i;
        }
        char hex[8];
        std::snprintf(hex, sizeof hex, "0x%02X", static_cast<unsigned>(static_cast<unsigned char>(j.name[bad])));
        throw InputError(lx.source + ":" + std::to_string(j.line) + ":" + std::to_string(lx.column(nameAt) + bad) +
                         ": joint name '" + shown + "' has byte " + hex +
                         ", which is not UTF-8 text without control characters (save the file as UTF-8; "
                         "names go into the XML and JSON of the report)");
    }
    j.parent = parent;
    lx.expect("{");
    lx.expect("OFFSET");
    j.offset = {lx.number("OFFSET x"), lx.number("OFFSET y"), lx.number("OFFSET z")};
    lx.expect("CHANNELS");
    std::size_t chLine = lx.line;
    double n = lx.number("channel count");
    if (n < 0 || n > 6 || n != std::floor(n)) lx.fail("CHANNELS count must be 0..6", chLine);
    for (int k = 0; k < int(n); ++k) {
        BvhChannel c = channelOf(lx, lx.word());
        for (BvhChannel e : j.channels)
            if (e == c) lx.fail("channel listed twice in joint '" + j.name + "'");
        j.channels.push_back(c);
    }
    j.firstChannel = b.channels;
    b.channels += j.channels.size();
    int me = int(b.joints.size());
    b.joints.push_back(j);
    for (;;) {
        std::string_view w = lx.word();
        if (w == "}") return;
        if (w == "JOINT") {
            parseJoint(lx, b, me, depth + 1);
        } else if (w == "End") {
            lx.expect("Site");
            lx.expect("{");
            lx.expect("OFFSET");
            Vec3d e{lx.number("End Site x"), lx.number("End Site y"), lx.number("End Site z")};
            lx.expect("}");
            b.joints[std::size_t(me)].hasEnd = true;
            b.joints[std::size_t(me)].endOffset = e;
        } else {
            lx.fail("expected JOINT, End Site or '}', found '" + std::string(w) + "'");
        }
    }
}

}  // namespace

Bvh parseBvh(std::string_view text, const std::string& source) {
    Lexer lx{text, source};
    Bvh b;
    b.source = source;
    lx.expect("HIERARCHY");
    for (;;) {
        std::string_view w = lx.word();
        if (w == "ROOT") parseJoint(lx, b, -1, 0);
        else if (w == "MOTION") break;
        else lx.fail("expected ROOT or MOTION, found '" + std::string(w) + "'");
    }
    if (b.joints.empty()) lx.fail("no ROOT joint before MOTION");
    lx.expect("Frames:");
    std::size_t framesLine = lx.line;
    double nf = lx.number("frame count");
    if (nf < 1 || nf != std::floor(nf) || nf > 1e8) lx.fail("Frames: must be a whole number >= 1", framesLine);
    lx.expect("Frame");
    lx.expect("Time:");
    std::size_t ftLine = lx.line;
    b.frameTimeLine = ftLine;
    b.frameTime = lx.number("frame time");
    if (!(b.frameTime > 0)) lx.fail("Frame Time: must be positive", ftLine);
    b.frames = std::size_t(nf);
    if (b.channels == 0) lx.fail("no joint has channels: nothing moves");
    // The frames: one line each, exactly `channels` numbers.
    // move to the start of the next line
    while (lx.pos < text.size() && text[lx.pos] != '\n') {
        if (!std::isspace(static_cast<unsigned char>(text[lx.pos]))) lx.fail("unexpected text after the frame time");
        ++lx.pos;
    }
    // What the header claims cannot make the reader allocate more than the file holds: a frame
    // line takes at least 2 bytes per channel (a digit and a space or the newline). A file that
    // claims more frames than it has ends as "truncated" below.
    const std::size_t room = (text.size() - lx.pos) / 2;
    b.values.reserve(std::min(room, b.frames * b.channels));
    std::size_t frame = 0;
    while (lx.pos < text.size()) {
        ++lx.pos, ++lx.line;  // past '\n'
        std::size_t e = text.find('\n', lx.pos);
        if (e == std::string_view::npos) e = text.size();
        std::string_view row = text.substr(lx.pos, e - lx.pos);
        std::size_t count = 0;
        const char* p = row.data();
        const char* end = row.data() + row.size();
        for (;;) {
            while (p < end && std::isspace(static_cast<unsigned char>(*p))) ++p;
            if (p >= end) break;
            double v = 0;
            auto [q, ec] = std::from_chars(p, end, v);
            if (ec != std::errc() || (q < end && !std::isspace(static_cast<unsigned char>(*q))) || !std::isfinite(v)) {
                const char* t = p;
                while (t < end && !std::isspace(static_cast<unsigned char>(*t))) ++t;
                lx.fail("frame " + std::to_string(frame + 1) + ": value " + std::to_string(count + 1) +
                        " is not a number: '" + std::string(p, std::size_t(t - p)) + "'");
            }
            if (frame < b.frames) b.values.push_back(v);
            ++count;
            p = q;
        }
        lx.pos = e;
        if (count == 0) continue;  // blank line
        if (frame >= b.frames) {   // some exporters write one more frame than they declare: ignored, counted
            ++b.extraFrames;
            continue;
        }
        if (count != b.channels)
            lx.fail("frame " + std::to_string(frame + 1) + " has " + std::to_string(count) + " values, expected " +
                    std::to_string(b.channels) + " (one per channel)");
        ++frame;
    }
    if (frame < b.frames)
        lx.fail("the motion is truncated: " + std::to_string(frame) + " of the " + std::to_string(b.frames) +
                    " frames declared",
                lx.line);
    return b;
}

Bvh readBvh(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw InputError(path + ": cannot open the BVH file");
    std::ostringstream ss;
    ss << f.rdbuf();
    return parseBvh(ss.str(), path);
}

}  // namespace quatvk::demo
