#pragma once
// Filter parameters on the command line (`--params FILE --set name=value`), shared by
// `combmap filter` and `combmap eval classification`, and the CSV field splitter they use.

#include <sstream>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "combmap/csv.hpp"
#include "combmap/options_yaml.hpp"
#include "combmap/filter/filter_model.hpp"

namespace combmap::cli {

struct FilterArgs {
  std::vector<std::string> overrides;  // param=value
  std::string params_file;             // YAML map of filter parameters
  void AddTo(CLI::App* cmd) {
    cmd->add_option("--params", params_file, "YAML file with filter parameters (see docs/filter.md)");
    AddSetOption(cmd, &overrides, "a filter parameter: name=value (repeatable)");
  }
  filter::FilterOptions Load() const {
    filter::FilterOptions options;
    Diagnostics d;
    const auto sources = CommandLineParams(params_file, overrides, "p_egg=0.04", &d);
    for (std::size_t i = 0; i < sources.size(); ++i) {
      LoadOptions(sources[i].params, sources[i].file, "filter", &options, &d, i + 1 == sources.size());
    }
    if (sources.empty()) {
      std::string error;
      if (!ValidateOptions(options, &error)) d.Error({"defaults", 0, 0}, error);
    }
    d.ThrowIfAny("invalid filter parameters");
    return options;
  }
};

// Comma-separated fields (RFC 4180, combmap/csv.hpp: a trailing empty field is a field), blanks
// and a trailing \r trimmed.
inline std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  csv::SplitRecord(line, &out);
  for (std::string& f : out) f = csv::Trim(f);
  return out;
}

}  // namespace combmap::cli
