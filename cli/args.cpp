#include "cli/args.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace scenic::cli {

namespace {

// What is wrong with a value's text, or nothing; the callers name the option.
std::optional<double> WholeNumber(const std::string& text) {
  std::size_t used = 0;
  double value = 0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    return std::nullopt;
  }
  if (used == 0 || used != text.size()) return std::nullopt;
  return value;
}

double NumberOrThrow(const std::string& text) {
  const std::optional<double> v = WholeNumber(text);
  if (!v) throw std::invalid_argument("'" + text + "' is not a number");
  return *v;
}

int IntegerOrThrow(const std::string& text) {
  const double value = NumberOrThrow(text);
  if (value != std::floor(value) || std::abs(value) > 1e9) throw std::invalid_argument("'" + text + "' is not an integer");
  return int(value);
}

std::size_t CountOrThrow(const std::string& text) {
  const double value = NumberOrThrow(text);
  if (value != std::floor(value) || value < 0 || value > 9007199254740992.0)
    throw std::invalid_argument("'" + text + "' is not a non-negative whole number");
  return std::size_t(value);
}

void CheckRange(double value, const std::optional<OptionRange>& range) {
  if (!range || range->Contains(value)) return;
  std::ostringstream message;
  message << range->Rule() << ", got " << value;
  throw std::invalid_argument(message.str());
}

template <typename Parse>
auto Named(const std::string& option, Parse parse) {
  try {
    return parse();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(option + ": " + e.what());
  }
}

}  // namespace

double ParseNumber(const std::string& option, const std::string& text) {
  return Named(option, [&] { return NumberOrThrow(text); });
}

int ParseInt(const std::string& option, const std::string& text) {
  return Named(option, [&] { return IntegerOrThrow(text); });
}

std::size_t ParseCount(const std::string& option, const std::string& text) {
  return Named(option, [&] { return CountOrThrow(text); });
}

std::function<void(const std::string&)> SetNumber(double* field, std::optional<OptionRange> range) {
  return [field, range](const std::string& text) {
    const double v = NumberOrThrow(text);
    CheckRange(v, range);
    *field = v;
  };
}

std::function<void(const std::string&)> SetInteger(int* field, std::optional<OptionRange> range) {
  return [field, range](const std::string& text) {
    const int v = IntegerOrThrow(text);
    CheckRange(v, range);
    *field = v;
  };
}

std::function<void(const std::string&)> SetCount(std::size_t* field, std::optional<OptionRange> range) {
  return [field, range](const std::string& text) {
    const std::size_t v = CountOrThrow(text);
    CheckRange(double(v), range);
    *field = v;
  };
}

std::function<void(const std::string&)> SetText(std::string* field) {
  return [field](const std::string& text) { *field = text; };
}

std::function<void(const std::string&)> SetPath(std::filesystem::path* field) {
  return [field](const std::string& text) {
    if (text.empty()) throw std::invalid_argument("must name a path");
    *field = text;
  };
}

std::function<void(const std::string&)> SetOnOff(bool* field) {
  return [field](const std::string& v) {
    if (v != "on" && v != "off") throw std::invalid_argument("must be on or off, got '" + v + "'");
    *field = v == "on";
  };
}

std::function<void(const std::string&)> SetSwitch(bool* field) {
  return [field](const std::string&) { *field = true; };
}

std::function<std::string()> ShowOnOff(const bool* field) {
  return [field]() { return std::string(*field ? "on" : "off"); };
}

void Set(std::vector<Option>& table, const std::string& command, const std::string& name, const std::string& value) {
  for (Option& option : table)
    if (option.name == name) {
      try {
        option.set(value);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument("--" + name + ": " + e.what());
      }
      return;
    }
  throw std::invalid_argument("unknown option --" + name + " (see scenic " + command + " --help)");
}

bool ParseArguments(std::vector<Option>& table, const std::string& command, const std::vector<std::string>& args,
                    std::vector<std::string>* positional) {
  for (const std::string& a : args)
    if (a == "--help" || a == "-h") return false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a.rfind("--", 0) != 0) {
      if (!positional) throw std::invalid_argument("unexpected argument '" + a + "' (see scenic " + command + " --help)");
      positional->push_back(a);
      continue;
    }
    const std::string name = a.substr(2);
    const auto option = std::find_if(table.begin(), table.end(), [&](const Option& o) { return o.name == name; });
    if (option == table.end()) throw std::invalid_argument("unknown option " + a + " (see scenic " + command + " --help)");
    if (option->argument.empty()) {
      option->set("");
      continue;
    }
    if (i + 1 >= args.size()) throw std::invalid_argument(a + " needs a value");
    Set(table, command, name, args[++i]);
  }
  return true;
}

void PrintOptions(std::ostream& out, const std::vector<Option>& table) {
  for (const Option& o : table) {
    const std::string head = o.name + (o.argument.empty() ? "" : " " + o.argument);
    const std::string current = o.current();
    out << "  --" << std::left << std::setw(20) << head << " " << o.help << (current.empty() ? "" : " (" + current + ")")
        << "\n";
  }
}

std::filesystem::path Executable() { return std::filesystem::read_symlink("/proc/self/exe"); }

std::filesystem::path Installed(const std::string& name) {
  const std::filesystem::path path = Executable().parent_path().parent_path() / "share" / "scenic" / name;
  if (!std::filesystem::exists(path)) throw std::runtime_error("cannot find " + path.string() + " (is scenic built or installed?)");
  return path;
}

std::filesystem::path DefaultWorldCache() {
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  if (xdg && *xdg) return std::filesystem::path(xdg) / "scenic";
  const char* home = std::getenv("HOME");
  if (home && *home) return std::filesystem::path(home) / ".cache" / "scenic";
  return {};
}

}  // namespace scenic::cli
