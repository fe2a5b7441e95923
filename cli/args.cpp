#include "cli/args.h"

#include <cmath>
#include <cstdlib>
#include <stdexcept>

namespace scenic::cli {

double ParseNumber(const std::string& option, const std::string& text) {
  std::size_t used = 0;
  double value = 0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size()) throw std::invalid_argument(option + ": '" + text + "' is not a number");
  return value;
}

int ParseInt(const std::string& option, const std::string& text) {
  const double value = ParseNumber(option, text);
  if (value != std::floor(value) || std::abs(value) > 1e9) throw std::invalid_argument(option + ": '" + text + "' is not an integer");
  return int(value);
}

std::size_t ParseCount(const std::string& option, const std::string& text) {
  const double value = ParseNumber(option, text);
  if (value != std::floor(value) || value < 0 || value > 9007199254740992.0) {
    throw std::invalid_argument(option + ": '" + text + "' is not a non-negative whole number");
  }
  return std::size_t(value);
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
