#include "combmap/options.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>

namespace combmap {

const char* ToString(ParamType t) {
  switch (t) {
    case ParamType::kBool: return "bool";
    case ParamType::kInt: return "int";
    case ParamType::kDouble: return "double";
    case ParamType::kString: return "string";
    case ParamType::kDoubleList: return "list of double";
    case ParamType::kIntList: return "list of int";
    case ParamType::kStringList: return "list of string";
  }
  return "?";
}

namespace {
std::string Number(double v) { return fmt::format("{:g}", v); }
}  // namespace

std::string Param::RangeText() const {
  if (!allowed_.empty()) return fmt::format("one of {{{}}}", fmt::join(allowed_, ", "));
  if (!min_ && !max_) return {};
  return fmt::format("{}{}, {}{}", min_exclusive_ || !min_ ? "(" : "[", min_ ? Number(*min_) : "-inf",
                     max_ ? Number(*max_) : "inf", max_exclusive_ || !max_ ? ")" : "]");
}

std::string Param::CheckNumber(const std::string& name, double value) const {
  if (!std::isfinite(value)) return fmt::format("{} = {} is not a finite number", name, value);
  if (min_ && (min_exclusive_ ? value <= *min_ : value < *min_)) {
    return fmt::format("{} = {} is below the bound: must be {} {}", name, Number(value),
                       min_exclusive_ ? ">" : ">=", Number(*min_));
  }
  if (max_ && (max_exclusive_ ? value >= *max_ : value > *max_)) {
    return fmt::format("{} = {} is above the bound: must be {} {}", name, Number(value),
                       max_exclusive_ ? "<" : "<=", Number(*max_));
  }
  return {};
}

std::string Param::CheckString(const std::string& name, const std::string& value) const {
  if (allowed_.empty() || std::find(allowed_.begin(), allowed_.end(), value) != allowed_.end()) return {};
  return fmt::format("{} = '{}' is not allowed: must be one of {{{}}}", name, value, fmt::join(allowed_, ", "));
}

std::string Param::CheckSize(const std::string& name, std::size_t n) const {
  if (!size_ || *size_ == n) return {};
  return fmt::format("{} has {} elements: must have {}", name, n, *size_);
}

std::string CheckOutputName(const std::string& name, const std::string& value) {
  if (!value.empty() && value.find("..") == std::string::npos && value.front() != '/') return {};
  return fmt::format("{} = '{}' must be a non-empty relative name inside the output directory", name, value);
}

namespace detail {
std::string ToYamlFlow(bool v) { return v ? "true" : "false"; }
std::string ToYamlFlow(int v) { return std::to_string(v); }
std::string ToYamlFlow(std::int64_t v) { return std::to_string(v); }
std::string ToYamlFlow(double v) {
  std::string s = fmt::format("{}", v);  // shortest round-trip form
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}
std::string ToYamlFlow(const std::string& v) {
  std::string out = "\"";
  for (char c : v) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}
template <class T>
static std::string ListFlow(const std::vector<T>& v) {
  std::vector<std::string> parts;
  for (const auto& x : v) parts.push_back(ToYamlFlow(x));
  return fmt::format("[{}]", fmt::join(parts, ", "));
}
std::string ToYamlFlow(const std::vector<double>& v) { return ListFlow(v); }
std::string ToYamlFlow(const std::vector<int>& v) { return ListFlow(v); }
std::string ToYamlFlow(const std::vector<std::string>& v) { return ListFlow(v); }
}  // namespace detail

}  // namespace combmap
