#include "combmap/options_yaml.hpp"
#include "combmap/yaml_checks.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cstdlib>
#include <map>

namespace combmap {

SourceLocation LocationOf(const YAML::Node& node, const std::string& file) {
  SourceLocation loc{file, 0, 0};
  if (node && node.Mark().line >= 0) {
    loc.line = node.Mark().line + 1;
    loc.column = node.Mark().column + 1;
  }
  return loc;
}

namespace {
// Bounds the walk: aliases let a short file name one map many times, and nesting this deep is no
// pipeline.
constexpr int kMaxDepth = 100;
constexpr std::size_t kMaxVisited = 1'000'000;

void CheckDuplicateKeysIn(const YAML::Node& node, const std::string& file, Diagnostics* d, int depth, std::size_t* visited) {
  if (depth > kMaxDepth || ++*visited > kMaxVisited) return;
  if (node.IsMap()) {
    std::map<std::string, YAML::Mark> seen;
    for (const auto& kv : node) {
      if (kv.first.IsScalar()) {
        const auto [it, fresh] = seen.try_emplace(kv.first.Scalar(), kv.first.Mark());
        if (!fresh) {
          d->Error(LocationOf(kv.first, file),
                   fmt::format("key '{}' appears twice in the same map (first on line {})", kv.first.Scalar(),
                               it->second.line + 1),
                   "keep one of them: YAML readers would silently use only one");
        }
      }
      CheckDuplicateKeysIn(kv.second, file, d, depth + 1, visited);
    }
  } else if (node.IsSequence()) {
    for (const auto& item : node) CheckDuplicateKeysIn(item, file, d, depth + 1, visited);
  }
}
}  // namespace

void CheckDuplicateKeys(const YAML::Node& node, const std::string& file, Diagnostics* diagnostics) {
  std::size_t visited = 0;
  CheckDuplicateKeysIn(node, file, diagnostics, 0, &visited);
}

namespace detail {
namespace {
std::string Describe(const YAML::Node& node) {
  if (node.IsScalar()) return "'" + node.Scalar() + "'";
  if (node.IsSequence()) return "a list";
  if (node.IsMap()) return "a map";
  return "nothing";
}

bool ParseInt64(const std::string& s, std::int64_t* out) {
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (b != e && *b == '+') ++b;
  auto [p, ec] = std::from_chars(b, e, *out);
  return ec == std::errc() && p == e;
}

bool ParseDouble(const std::string& s, double* out) {
  if (s.empty()) return false;
  char* end = nullptr;
  *out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size();
}
}  // namespace

std::string ReadYamlValue(const YAML::Node& node, bool* out) {
  if (node.IsScalar()) {
    const auto& s = node.Scalar();
    if (s == "true" || s == "True" || s == "yes") { *out = true; return {}; }
    if (s == "false" || s == "False" || s == "no") { *out = false; return {}; }
  }
  return "expected true or false, got " + Describe(node);
}

std::string ReadYamlValue(const YAML::Node& node, std::int64_t* out) {
  if (node.IsScalar() && ParseInt64(node.Scalar(), out)) return {};
  return "expected an integer, got " + Describe(node);
}

std::string ReadYamlValue(const YAML::Node& node, int* out) {
  std::int64_t v = 0;
  auto e = ReadYamlValue(node, &v);
  if (!e.empty()) return e;
  if (v < INT32_MIN || v > INT32_MAX) return "integer " + node.Scalar() + " does not fit in 32 bits";
  *out = static_cast<int>(v);
  return {};
}

std::string ReadYamlValue(const YAML::Node& node, double* out) {
  if (node.IsScalar() && ParseDouble(node.Scalar(), out)) return {};
  return "expected a number, got " + Describe(node);
}

std::string ReadYamlValue(const YAML::Node& node, std::string* out) {
  if (node.IsScalar()) { *out = node.Scalar(); return {}; }
  return "expected a string, got " + Describe(node);
}

template <class T>
static std::string ReadList(const YAML::Node& node, std::vector<T>* out) {
  if (!node.IsSequence()) return "expected a list, got " + Describe(node);
  std::vector<T> values;
  for (std::size_t i = 0; i < node.size(); ++i) {
    T v{};
    auto e = ReadYamlValue(node[i], &v);
    if (!e.empty()) return fmt::format("element {}: {}", i, e);
    values.push_back(v);
  }
  *out = std::move(values);
  return {};
}
std::string ReadYamlValue(const YAML::Node& node, std::vector<double>* out) { return ReadList(node, out); }
std::string ReadYamlValue(const YAML::Node& node, std::vector<int>* out) { return ReadList(node, out); }
std::string ReadYamlValue(const YAML::Node& node, std::vector<std::string>* out) { return ReadList(node, out); }
}  // namespace detail

}  // namespace combmap
