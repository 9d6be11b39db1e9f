#pragma once
// Strict YAML loading and dumping of options structs (see options.hpp). Unknown keys, values of
// the wrong type and values out of range are reported with file:line:column; nothing is ignored.

#include <yaml-cpp/yaml.h>

#include <set>
#include <string>

#include "combmap/diagnostics.hpp"
#include "combmap/options.hpp"

namespace combmap {

SourceLocation LocationOf(const YAML::Node& node, const std::string& file);

namespace detail {
// Converts a YAML scalar/sequence to a field of type T; on failure returns an error text such as
// "expected a number, got 'abc'".
std::string ReadYamlValue(const YAML::Node& node, bool* out);
std::string ReadYamlValue(const YAML::Node& node, int* out);
std::string ReadYamlValue(const YAML::Node& node, std::int64_t* out);
std::string ReadYamlValue(const YAML::Node& node, double* out);
std::string ReadYamlValue(const YAML::Node& node, std::string* out);
std::string ReadYamlValue(const YAML::Node& node, std::vector<double>* out);
std::string ReadYamlValue(const YAML::Node& node, std::vector<int>* out);
std::string ReadYamlValue(const YAML::Node& node, std::vector<std::string>* out);
}  // namespace detail

// Reads `params` (a YAML map, or null for all defaults) into `options`. Every problem is added to
// `diagnostics` with its location; `context` prefixes messages (e.g. "node 'detect'"). Keys not
// in `params` keep their current value, so several maps can be applied in turn (the pipeline's,
// then `--set`); check cross-field constraints (IsValid) only after the last.
template <class Options>
void LoadOptions(const YAML::Node& params, const std::string& file, const std::string& context,
                 Options* options, Diagnostics* diagnostics, bool check_cross_field = true) {
  if (params && !params.IsNull() && !params.IsMap()) {
    diagnostics->Error(LocationOf(params, file), context + ": 'params' must be a map of name: value");
    return;
  }
  const std::size_t errors_before = diagnostics->size();
  std::set<std::string> known;
  std::vector<std::string> names;
  options->VisitParams([&](const char* name, auto& field, const Param& meta) {
    known.insert(name);
    names.push_back(name);
    if (!params || params.IsNull()) return;
    const YAML::Node value = params[name];
    if (!value) return;
    std::string error = detail::ReadYamlValue(value, &field);
    if (error.empty()) error = detail::CheckValue(name, field, meta);
    if (!error.empty()) {
      diagnostics->Error(LocationOf(value, file), context + ": parameter '" + name + "': " + error,
                         meta.RangeText().empty() ? std::string() : "allowed: " + meta.RangeText());
    }
  });
  if (params && params.IsMap()) {
    for (const auto& kv : params) {
      const auto key = kv.first.as<std::string>();
      if (!known.count(key)) {
        const auto guess = ClosestMatch(key, names);
        diagnostics->Error(LocationOf(kv.first, file), context + ": unknown parameter '" + key + "'",
                           guess.empty() ? "see `combmap inspect` for the parameters"
                                         : "did you mean '" + guess + "'?");
      }
    }
  }
  if (check_cross_field && diagnostics->size() == errors_before) {
    std::string error;
    if (!ValidateOptions(*options, &error)) diagnostics->Error(LocationOf(params, file), context + ": " + error);
  }
}

// The effective values of every field, as a YAML map.
template <class Options>
YAML::Node DumpOptions(const Options& options) {
  YAML::Node out(YAML::NodeType::Map);
  const_cast<Options&>(options).VisitParams([&](const char* name, auto& field, const Param&) {
    out[name] = YAML::Load(detail::ToYamlFlow(field));
  });
  return out;
}

}  // namespace combmap
