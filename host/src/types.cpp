#include "quatvk/types.hpp"

#include <array>
#include <string>

#include "quatvk/errors.hpp"

namespace quatvk {

namespace {

[[noreturn]] void badSequence(std::string_view name, const char* why) {
    std::string msg = "invalid Euler sequence \"";
    msg.append(name);
    msg += "\": ";
    msg += why;
    msg +=
        "; expected 3 axes from x, y, z, all lower case (extrinsic, e.g. \"xyz\") or all upper"
        " case (intrinsic, e.g. \"ZYX\"), with the middle axis different from the first and"
        " the third (Tait-Bryan such as \"xyz\" or proper Euler such as \"zxz\")";
    throw InvalidArgument(msg);
}

constexpr std::array<EulerSeq, 24> makeAll() {
    // Tait-Bryan orders first, then proper Euler orders; extrinsic (lower case) then intrinsic.
    constexpr std::uint8_t orders[12][3] = {
        {0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0},
        {0, 1, 0}, {0, 2, 0}, {1, 0, 1}, {1, 2, 1}, {2, 0, 2}, {2, 1, 2},
    };
    std::array<EulerSeq, 24> out{};
    for (std::size_t n = 0; n < 24; ++n) {
        const auto& o = orders[n % 12];
        out[n].axis[0] = o[0];
        out[n].axis[1] = o[1];
        out[n].axis[2] = o[2];
        out[n].intrinsic = n >= 12;
    }
    return out;
}

constexpr std::array<EulerSeq, 24> kAllSequences = makeAll();

}  // namespace

EulerSeq EulerSeq::parse(std::string_view name) {
    if (name.size() != 3) badSequence(name, "it must have exactly 3 letters");
    bool lower = true, upper = true;
    EulerSeq seq;
    for (std::size_t n = 0; n < 3; ++n) {
        char c = name[n];
        if (c >= 'x' && c <= 'z') {
            upper = false;
            seq.axis[n] = static_cast<std::uint8_t>(c - 'x');
        } else if (c >= 'X' && c <= 'Z') {
            lower = false;
            seq.axis[n] = static_cast<std::uint8_t>(c - 'X');
        } else {
            badSequence(name, "it contains a letter other than x, y, z");
        }
    }
    if (!lower && !upper) badSequence(name, "it mixes lower and upper case");
    if (seq.axis[1] == seq.axis[0] || seq.axis[1] == seq.axis[2])
        badSequence(name, "two consecutive axes are the same");
    seq.intrinsic = upper;
    return seq;
}

std::string EulerSeq::name() const {
    std::string s(3, '?');
    for (std::size_t n = 0; n < 3; ++n)
        if (axis[n] <= 2) s[n] = static_cast<char>((intrinsic ? 'X' : 'x') + axis[n]);
    return s;
}

const EulerSeq* EulerSeq::all(std::size_t* count) {
    if (count) *count = kAllSequences.size();
    return kAllSequences.data();
}

}  // namespace quatvk
