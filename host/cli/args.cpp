#include "args.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <utility>

namespace quatvk::cli {

namespace {

bool parseDouble(std::string_view s, double& out) {
    const char* b = s.data();
    const char* e = b + s.size();
    if (b != e && *b == '+') {
        ++b;
        if (b != e && *b == '-') return false;
    }
    if (b == e || *b == '+') return false;
    auto [p, ec] = std::from_chars(b, e, out);
    return ec == std::errc() && p == e;
}

bool looksLikeNumber(std::string_view s) {
    double v = 0;
    return parseDouble(s, v);
}

/// Whether the argument after a value option can be its value.
bool isValueLike(const std::string& s) { return s.empty() || s[0] != '-' || s == "-" || looksLikeNumber(s); }

std::size_t editDistance(std::string_view a, std::string_view b) {
    std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
        cur[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j)
            cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0u : 1u)});
        std::swap(prev, cur);
    }
    return prev[b.size()];
}

std::string display(const OptionSpec& s) { return "--" + s.longName; }

std::string metavar(const OptionSpec& s) { return s.metavar.empty() ? std::string("VALUE") : s.metavar; }

}  // namespace

Args::Args(std::vector<std::string> argv, std::vector<OptionSpec> specs) : specs_(std::move(specs)) {
    for (std::size_t i = 0; i < specs_.size(); ++i) {
        const OptionSpec& s = specs_[i];
        if (s.longName.empty()) throw std::logic_error("Args: an option without a long name");
        for (std::size_t j = 0; j < i; ++j) {
            if (specs_[j].longName == s.longName)
                throw std::logic_error("Args: option --" + s.longName + " declared twice");
            if (s.shortName && specs_[j].shortName == s.shortName)
                throw std::logic_error(std::string("Args: option -") + s.shortName + " declared twice");
        }
    }

    auto findLong = [&](std::string_view name) -> const OptionSpec* {
        for (const auto& s : specs_)
            if (s.longName == name) return &s;
        return nullptr;
    };
    auto findShort = [&](char c) -> const OptionSpec* {
        for (const auto& s : specs_)
            if (s.shortName && s.shortName == c) return &s;
        return nullptr;
    };

    for (std::size_t i = 0; i < argv.size(); ++i) {
        const std::string& arg = argv[i];
        const OptionSpec* s = nullptr;
        std::optional<std::string> inlineValue;
        if (arg.size() > 2 && arg.compare(0, 2, "--") == 0) {
            std::string name = arg.substr(2);
            if (const auto eq = name.find('='); eq != std::string::npos) {
                inlineValue = name.substr(eq + 1);
                name.resize(eq);
            }
            s = findLong(name);
            if (!s) {
                std::string msg = "unknown option '" + arg + "'";
                const OptionSpec* best = nullptr;
                std::size_t bestDist = 3;
                for (const auto& cand : specs_) {
                    const std::size_t d = editDistance(name, cand.longName);
                    if (d < bestDist && d < std::max<std::size_t>(name.size(), 2)) {
                        bestDist = d;
                        best = &cand;
                    }
                }
                if (best) msg += " (did you mean " + display(*best) + "?)";
                throw UsageError(msg);
            }
            if (inlineValue && !s->takesValue)
                throw UsageError("option " + display(*s) + " takes no value (got '" + arg + "')");
        } else if (arg.size() >= 2 && arg[0] == '-' && arg != "--" && !looksLikeNumber(arg)) {
            s = findShort(arg[1]);
            if (!s) throw UsageError("unknown option '" + arg + "'");
            if (arg.size() > 2) {
                if (!s->takesValue)
                    throw UsageError(std::string("option -") + arg[1] + " (" + display(*s) + ") takes no value (got '" +
                                     arg + "')");
                inlineValue = arg.substr(arg[2] == '=' ? 3 : 2);
            }
        } else {
            throw UsageError("unexpected argument '" + arg + "'");
        }

        if (given_.count(s->longName))
            throw UsageError("option " + display(*s) + " given more than once (again as '" + arg + "')");
        if (!s->takesValue) {
            given_.emplace(s->longName, std::nullopt);
            continue;
        }
        if (!inlineValue && i + 1 >= argv.size())
            throw UsageError("option '" + arg + "' needs a value (" + display(*s) + " " + metavar(*s) + ")");
        if (!inlineValue && !isValueLike(argv[i + 1]))
            throw UsageError("option '" + arg + "' needs a value, got option '" + argv[i + 1] + "' (write " +
                             display(*s) + "=" + metavar(*s) + " for a value that starts with '-')");
        std::string v = inlineValue ? std::move(*inlineValue) : argv[++i];
        // An empty value is never meant (a script's unset variable): no silent stdin or stdout.
        if (v.empty())
            throw UsageError("option " + display(*s) + " got an empty value (" + metavar(*s) +
                             "; '-' means stdin or stdout)");
        given_.emplace(s->longName, std::move(v));
    }
}

const OptionSpec& Args::spec(const std::string& name, bool needValue) const {
    for (const auto& s : specs_) {
        if (s.longName == name) {
            if (needValue && !s.takesValue) throw std::logic_error("Args: option --" + name + " is a flag");
            return s;
        }
    }
    throw std::logic_error("Args: no option --" + name + " declared");
}

bool Args::flag(const std::string& name) const {
    spec(name, false);
    return given_.count(name) != 0;
}

std::optional<std::string> Args::value(const std::string& name) const {
    spec(name, true);
    const auto it = given_.find(name);
    if (it == given_.end()) return std::nullopt;
    return it->second;
}

std::string Args::value(const std::string& name, const std::string& dflt) const { return value(name).value_or(dflt); }

long long Args::integer(const std::string& name, long long dflt) const {
    const auto v = value(name);
    if (!v) return dflt;
    const char* b = v->data();
    const char* e = b + v->size();
    if (b != e && *b == '+') ++b;
    if (b == e || *b == '+' || (b != v->data() && *b == '-'))
        throw UsageError("option --" + name + " expects an integer, got '" + *v + "'");
    long long out = 0;
    auto [p, ec] = std::from_chars(b, e, out);
    if (ec == std::errc::result_out_of_range && p == e)
        throw UsageError("option --" + name + ": integer out of range: '" + *v + "'");
    if (ec != std::errc() || p != e) throw UsageError("option --" + name + " expects an integer, got '" + *v + "'");
    return out;
}

double Args::number(const std::string& name, double dflt) const {
    const auto v = value(name);
    if (!v) return dflt;
    double out = 0;
    if (!parseDouble(*v, out) || !std::isfinite(out))
        throw UsageError("option --" + name + " expects a finite number, got '" + *v + "'");
    return out;
}

std::string Args::required(const std::string& name) const {
    const auto v = value(name);
    if (!v) throw UsageError("missing required option --" + name);
    return *v;
}

// ---- help text --------------------------------------------------------------------------------------

namespace {

/// Splits `text` into lines of at most `width` characters at spaces ('\n' forces a break).
std::vector<std::string> wrap(const std::string& text, std::size_t width) {
    std::vector<std::string> lines;
    std::size_t start = 0;
    while (true) {
        const std::size_t nl = text.find('\n', start);
        const std::string para = text.substr(start, nl == std::string::npos ? std::string::npos : nl - start);
        std::string line;
        std::size_t p = 0;
        while (p < para.size()) {
            const std::size_t sp = para.find(' ', p);
            const std::string word = para.substr(p, sp == std::string::npos ? std::string::npos : sp - p);
            p = sp == std::string::npos ? para.size() : sp + 1;
            if (word.empty()) continue;
            if (!line.empty() && line.size() + 1 + word.size() > width) {
                lines.push_back(line);
                line.clear();
            }
            if (!line.empty()) line += ' ';
            line += word;
        }
        lines.push_back(line);
        if (nl == std::string::npos) break;
        start = nl + 1;
    }
    return lines;
}

}  // namespace

std::string helpText(const std::string& usage, const std::vector<OptionSpec>& specs) {
    constexpr std::size_t totalWidth = 80, maxLeft = 30, minHelp = 30;
    std::string out;
    if (!usage.empty()) out += "usage: " + usage + "\n";
    if (specs.empty()) return out;
    if (!out.empty()) out += "\n";
    out += "options:\n";

    std::vector<std::string> left;
    std::size_t width = 0;
    for (const auto& s : specs) {
        std::string l = "  ";
        if (s.shortName) {
            l += '-';
            l += s.shortName;
            l += ", ";
        } else {
            l += "    ";
        }
        l += "--";
        l += s.longName;
        if (s.takesValue) {
            l += ' ';
            l += metavar(s);
        }
        if (l.size() <= maxLeft) width = std::max(width, l.size());
        left.push_back(std::move(l));
    }
    const std::size_t helpCol = width + 2;
    const std::size_t helpWidth = totalWidth > helpCol + minHelp ? totalWidth - helpCol : minHelp;
    for (std::size_t i = 0; i < specs.size(); ++i) {
        const std::vector<std::string> help =
            specs[i].help.empty() ? std::vector<std::string>{} : wrap(specs[i].help, helpWidth);
        out += left[i];
        std::size_t k = 0;
        if (!help.empty() && left[i].size() <= width) {
            out.append(helpCol - left[i].size(), ' ');
            out += help[0];
            k = 1;
        }
        out += "\n";
        for (; k < help.size(); ++k) {
            if (!help[k].empty()) out.append(helpCol, ' ') += help[k];
            out += "\n";
        }
    }
    return out;
}

}  // namespace quatvk::cli
