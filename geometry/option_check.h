// The one failure every options struct's Check() reports: std::invalid_argument with the text
// "<Struct>.<field> <rule>, got <value>", so that a user reads which field broke which rule.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace scenic {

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

 private:
  const char* struct_name_;
};

}  // namespace scenic
