// The command line of every subcommand: one table of options (name, argument, help, setter,
// current value) that parsing, --help and, for the experiment, JSON configs and study checks
// share; and the parsers of the values, whose errors all read "--name: <what is wrong>".
#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>
#include <optional>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include "geometry/option_check.h"

namespace scenic::cli {

// Whole-string numbers only ("3x" and "" are errors, unlike std::stod); the message names the option.
double ParseNumber(const std::string& option, const std::string& text);

// A whole number in [-1e9, 1e9] (a cast of an out-of-range double to int would be undefined).
int ParseInt(const std::string& option, const std::string& text);

// A non-negative whole number below 2^53 (sizes and counts).
std::size_t ParseCount(const std::string& option, const std::string& text);

// One option of a command. `argument` is how --help shows its value; empty: a switch, given alone
// (`--dry-run`). `set` throws std::invalid_argument saying what is wrong with the text (the parser
// puts the option's name before it); `current` is shown in --help (empty text: nothing shown).
struct Option {
  std::string name, argument, help;
  std::function<void(const std::string&)> set;
  std::function<std::string()> current = [] { return std::string(); };
};

// Setters by kind; with a range, a value outside it is refused as "must be in [0, 65535], got 70000".
std::function<void(const std::string&)> SetNumber(double* field, std::optional<OptionRange> range = std::nullopt);
std::function<void(const std::string&)> SetInteger(int* field, std::optional<OptionRange> range = std::nullopt);
std::function<void(const std::string&)> SetCount(std::size_t* field, std::optional<OptionRange> range = std::nullopt);
std::function<void(const std::string&)> SetText(std::string* field);
std::function<void(const std::string&)> SetPath(std::filesystem::path* field);
std::function<void(const std::string&)> SetOnOff(bool* field);  // "on" or "off"
std::function<void(const std::string&)> SetSwitch(bool* field);  // a switch: given, it is true

// Current values for --help.
template <typename T>
std::function<std::string()> Show(const T* field) {
  return [field]() {
    std::ostringstream s;
    s << *field;
    return s.str();
  };
}
std::function<std::string()> ShowOnOff(const bool* field);

// Sets option `name` of `command`'s table from its text; std::invalid_argument "--name: ..." for a
// bad value, "unknown option --name (see scenic COMMAND --help)" for a name not in the table.
void Set(std::vector<Option>& table, const std::string& command, const std::string& name, const std::string& value);

// Reads `args` against the table: `--name VALUE`, or `--name` alone for a switch; words that do
// not start with "--" go to *positional (refused when it is null). Returns false when --help was
// given (nothing else is read then: the caller prints its help). Throws as Set does, and
// "--name needs a value" for an option at the end without one.
bool ParseArguments(std::vector<Option>& table, const std::string& command, const std::vector<std::string>& args,
                    std::vector<std::string>* positional = nullptr);

// The table as --help lists it: "  --name ARG   help (current)".
void PrintOptions(std::ostream& out, const std::vector<Option>& table);

// This executable's own path.
std::filesystem::path Executable();

// Files installed beside the executable by the build: <bin>/../share/scenic/<name>. Throws
// std::runtime_error naming the path when it is missing.
std::filesystem::path Installed(const std::string& name);

// The default folder of the world cache: $XDG_CACHE_HOME/scenic, else $HOME/.cache/scenic; empty
// (no cache) when neither variable is set.
std::filesystem::path DefaultWorldCache();

}  // namespace scenic::cli
