#pragma once
// Options structs, declared once (Drake's field list, Ceres' IsValid).
//
// An options struct lists its fields in one visitor function. From that one list the framework
// derives the parameter specs (inspect, docs), strict YAML loading (unknown keys are errors),
// range validation whose message names the field, the value and the bound, and a dump of the
// effective values:
//
//   struct HoughOptions {
//     double min_distance_mm = 2.7;
//     std::string preprocess = "clahe";
//     template <class V> void VisitParams(V&& v) {
//       v("min_distance_mm", min_distance_mm,
//         Param().Unit("mm").Min(0.1).Max(50).Doc("least distance between two cell centres"));
//       v("preprocess", preprocess, Param().OneOf({"equalize", "clahe"}).Doc("contrast step"));
//     }
//     // Optional: checks across fields; name the field and the bound.
//     bool IsValid(std::string* error) const;
//   };
//
//   std::string error;
//   if (!combmap::ValidateOptions(options, &error)) throw std::invalid_argument(error);

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace combmap {

enum class ParamType { kBool, kInt, kDouble, kString, kDoubleList, kIntList, kStringList };
const char* ToString(ParamType t);

template <class T> struct ParamTypeOf;
template <> struct ParamTypeOf<bool> { static constexpr ParamType value = ParamType::kBool; };
template <> struct ParamTypeOf<int> { static constexpr ParamType value = ParamType::kInt; };
template <> struct ParamTypeOf<std::int64_t> { static constexpr ParamType value = ParamType::kInt; };
template <> struct ParamTypeOf<double> { static constexpr ParamType value = ParamType::kDouble; };
template <> struct ParamTypeOf<std::string> { static constexpr ParamType value = ParamType::kString; };
template <> struct ParamTypeOf<std::vector<double>> { static constexpr ParamType value = ParamType::kDoubleList; };
template <> struct ParamTypeOf<std::vector<int>> { static constexpr ParamType value = ParamType::kIntList; };
template <> struct ParamTypeOf<std::vector<std::string>> { static constexpr ParamType value = ParamType::kStringList; };

// Metadata of one parameter. Bounds apply to numbers and to every element of number lists.
class Param {
 public:
  Param& Doc(std::string doc) { doc_ = std::move(doc); return *this; }
  Param& Unit(std::string unit) { unit_ = std::move(unit); return *this; }
  Param& Min(double v) { min_ = v; return *this; }
  Param& Max(double v) { max_ = v; return *this; }
  // Strict bounds: the value must be greater (less) than v.
  Param& Above(double v) { min_ = v; min_exclusive_ = true; return *this; }
  Param& Below(double v) { max_ = v; max_exclusive_ = true; return *this; }
  Param& OneOf(std::vector<std::string> allowed) { allowed_ = std::move(allowed); return *this; }
  // List parameters: required number of elements.
  Param& Size(std::size_t n) { size_ = n; return *this; }

  const std::string& doc() const { return doc_; }
  const std::string& unit() const { return unit_; }
  const std::optional<double>& min() const { return min_; }
  const std::optional<double>& max() const { return max_; }
  bool min_exclusive() const { return min_exclusive_; }
  bool max_exclusive() const { return max_exclusive_; }
  const std::vector<std::string>& allowed() const { return allowed_; }
  const std::optional<std::size_t>& size() const { return size_; }

  // Empty when `value` satisfies the bounds; otherwise why not, naming `name`.
  std::string CheckNumber(const std::string& name, double value) const;
  std::string CheckString(const std::string& name, const std::string& value) const;
  std::string CheckSize(const std::string& name, std::size_t n) const;
  std::string RangeText() const;  // "[0.1, 50]", "(0, inf)", "one of {a, b}", "" if none

 private:
  std::string doc_, unit_;
  std::optional<double> min_, max_;
  bool min_exclusive_ = false, max_exclusive_ = false;
  std::vector<std::string> allowed_;
  std::optional<std::size_t> size_;
};

// For parameters naming a file or folder a sink writes: empty when `value` is a non-empty path that
// stays inside the run's output directory, otherwise an error naming `name`.
std::string CheckOutputName(const std::string& name, const std::string& value);

// Everything `inspect` shows about a parameter.
struct ParamSpec {
  std::string name;
  ParamType type = ParamType::kDouble;
  std::string default_yaml;  // the default, written as YAML flow
  Param meta;
};

namespace detail {
std::string ToYamlFlow(bool v);
std::string ToYamlFlow(int v);
std::string ToYamlFlow(std::int64_t v);
std::string ToYamlFlow(double v);
std::string ToYamlFlow(const std::string& v);
std::string ToYamlFlow(const std::vector<double>& v);
std::string ToYamlFlow(const std::vector<int>& v);
std::string ToYamlFlow(const std::vector<std::string>& v);

template <class T>
std::string CheckValue(const std::string& name, const T& value, const Param& p) {
  if constexpr (std::is_same_v<T, bool>) {
    return {};
  } else if constexpr (std::is_arithmetic_v<T>) {
    return p.CheckNumber(name, static_cast<double>(value));
  } else if constexpr (std::is_same_v<T, std::string>) {
    return p.CheckString(name, value);
  } else {
    if (auto e = p.CheckSize(name, value.size()); !e.empty()) return e;
    for (std::size_t i = 0; i < value.size(); ++i) {
      auto e = CheckValue(name + "[" + std::to_string(i) + "]", value[i], p);
      if (!e.empty()) return e;
    }
    return {};
  }
}

template <class O, class = void> struct HasIsValid : std::false_type {};
template <class O>
struct HasIsValid<O, std::void_t<decltype(std::declval<const O&>().IsValid(std::declval<std::string*>()))>>
    : std::true_type {};
}  // namespace detail

// The parameter specs of an options type, defaults taken from a default-constructed instance.
template <class Options>
std::vector<ParamSpec> ParamSpecsOf() {
  Options defaults{};
  std::vector<ParamSpec> specs;
  defaults.VisitParams([&](const char* name, auto& field, const Param& meta) {
    using T = std::decay_t<decltype(field)>;
    specs.push_back({name, ParamTypeOf<T>::value, detail::ToYamlFlow(field), meta});
  });
  return specs;
}

// Checks every field against its declared bounds, then the struct's own IsValid (if any).
// On failure `error` names the field, the value and the violated bound.
template <class Options>
bool ValidateOptions(const Options& options, std::string* error) {
  std::string first;
  const_cast<Options&>(options).VisitParams([&](const char* name, auto& field, const Param& meta) {
    if (!first.empty()) return;
    first = detail::CheckValue(name, field, meta);
  });
  if (!first.empty()) {
    if (error) *error = first;
    return false;
  }
  if constexpr (detail::HasIsValid<Options>::value) return options.IsValid(error);
  return true;
}

}  // namespace combmap
