// Argument parsing shared by the subcommands.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>

namespace scenic::cli {

// Whole-string numbers only ("3x" and "" are errors, unlike std::stod); the message names the option.
double ParseNumber(const std::string& option, const std::string& text);

// A whole number in [-1e9, 1e9] (a cast of an out-of-range double to int would be undefined).
int ParseInt(const std::string& option, const std::string& text);

// A non-negative whole number below 2^53 (sizes and counts).
std::size_t ParseCount(const std::string& option, const std::string& text);

// This executable's own path.
std::filesystem::path Executable();

// Files installed beside the executable by the build: <bin>/../share/scenic/<name>. Throws
// std::runtime_error naming the path when it is missing.
std::filesystem::path Installed(const std::string& name);

// The default folder of the world cache: $XDG_CACHE_HOME/scenic, else $HOME/.cache/scenic; empty
// (no cache) when neither variable is set.
std::filesystem::path DefaultWorldCache();

}  // namespace scenic::cli
