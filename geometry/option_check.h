// The one failure every options struct's Check() reports: std::invalid_argument with the text
// "<Struct>.<field> <rule>, got <value>", so that a user reads which field broke which rule.
#pragma once

#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

namespace scenic {

// The interval a number an option takes must lie in; either end may be open or infinite (beyond
// +-1e299). Options declare it once (mission/mission_option_table.h, the commands' tables in
// cli/) and their checks and --help both read it.
struct OptionRange {
  double min = -1e300, max = 1e300;
  bool min_open = false, max_open = false;

  static constexpr OptionRange Closed(double lo, double hi) { return {lo, hi, false, false}; }     // [lo, hi]
  static constexpr OptionRange LeftOpen(double lo, double hi) { return {lo, hi, true, false}; }   // (lo, hi]
  static constexpr OptionRange RightOpen(double lo, double hi) { return {lo, hi, false, true}; }  // [lo, hi)
  static constexpr OptionRange Open(double lo, double hi) { return {lo, hi, true, true}; }        // (lo, hi)
  static constexpr OptionRange AtLeast(double lo) { return {lo, 1e300, false, false}; }           // [lo, inf)
  static constexpr OptionRange Above(double lo) { return {lo, 1e300, true, false}; }              // (lo, inf)
  static constexpr OptionRange Finite() { return {}; }

  constexpr bool Contains(double v) const {  // false for NaN and infinities
    if (!(v >= -std::numeric_limits<double>::max() && v <= std::numeric_limits<double>::max())) return false;
    return (min_open ? v > min : v >= min) && (max_open ? v < max : v <= max);
  }
  // "must be in [0, 1]", "must be >= 1", "must be finite" (infinite ends are not written; NaN and
  // infinities are outside every range).
  std::string Rule() const {
    const bool low = min > -1e299, high = max < 1e299;
    std::ostringstream s;
    if (low && high) s << "must be in " << (min_open ? "(" : "[") << min << ", " << max << (max_open ? ")" : "]");
    else if (low) s << "must be " << (min_open ? "> " : ">= ") << min;
    else if (high) s << "must be " << (max_open ? "< " : "<= ") << max;
    else s << "must be finite";
    return s.str();
  }
};

class OptionCheckFailure {
 public:
  explicit OptionCheckFailure(const char* struct_name) : struct_name_(struct_name) {}

  // Throws; call as `if (!(rule holds)) fail("field", value, "must be ...");`.
  template <typename Value>
  [[noreturn]] void operator()(const std::string& field, const Value& value, const char* rule) const {
    std::ostringstream message;
    message << struct_name_ << '.' << field << ' ' << rule << ", got " << value;
    throw std::invalid_argument(message.str());
  }
  // Throws unless `value` lies in `range`: "<Struct>.<field> must be in [a, b] (note), got v".
  void Range(const std::string& field, double value, const OptionRange& range, const std::string& note = "") const {
    if (!range.Contains(value)) (*this)(field, value, (range.Rule() + (note.empty() ? "" : " (" + note + ")")).c_str());
  }

 private:
  const char* struct_name_;
};

}  // namespace scenic
