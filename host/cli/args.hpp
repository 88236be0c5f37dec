// A small option parser for the subcommands of the quatvk tool.
//
// Accepted forms: `--name value`, `--name=value`, `-n value`, `-nvalue` (short option taking a
// value); flags are `--name` / `-n`. A lone "-" is a value (`-o -`), and so is anything that
// parses as a number (`--angle -0.5`); any other argument after a value option that starts with
// '-' is taken as a forgotten value (`--from --to x`): write `--from=-odd-name` for such values.
// Unknown options, missing values, values given to flags, repeated options and positional
// arguments all throw UsageError naming the offending argument.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "quatvk/errors.hpp"

namespace quatvk::cli {

/// Bad command line (exit code 2, like every quatvk::InvalidArgument).
class UsageError : public quatvk::InvalidArgument {
public:
    using quatvk::InvalidArgument::InvalidArgument;
};

struct OptionSpec {
    std::string longName;  ///< "from" for --from; the key for every query
    char shortName = 0;    ///< 'i' for -i; 0 = none
    bool takesValue = false;
    std::string help;     ///< may contain '\n' for several lines
    std::string metavar;  ///< shown in help text; "VALUE" if empty
};

class Args {
public:
    /// argv: the arguments after the subcommand. Throws UsageError for a bad command line and
    /// std::logic_error for bad specs (duplicate names, empty long name).
    Args(std::vector<std::string> argv, std::vector<OptionSpec> specs);

    /// Whether the option was given (flags and value options alike).
    bool flag(const std::string& name) const;
    /// The value of a value option, if given.
    std::optional<std::string> value(const std::string& name) const;
    std::string value(const std::string& name, const std::string& dflt) const;
    /// The value as an integer (decimal, optional sign); UsageError if it is not one.
    long long integer(const std::string& name, long long dflt) const;
    /// The value as a finite floating-point number; UsageError if it is not one.
    double number(const std::string& name, double dflt) const;
    /// The value; UsageError "missing required option --name" if not given.
    std::string required(const std::string& name) const;

    // Asking for a name that is not in the specs (or value() of a flag) throws std::logic_error.

private:
    const OptionSpec& spec(const std::string& name, bool needValue) const;

    std::vector<OptionSpec> specs_;
    std::map<std::string, std::optional<std::string>> given_;  // longName -> value (nullopt for flags)
};

/// "usage: USAGE\n\noptions:\n  -i, --from FILE   help...\n" with the help texts aligned and
/// wrapped at 80 columns. An empty usage or an empty list leaves out that part.
std::string helpText(const std::string& usage, const std::vector<OptionSpec>& specs);

}  // namespace quatvk::cli
