#include "batch/side_table.hpp"

#include <fmt/format.h>

#include <fstream>
#include <optional>
#include <regex>
#include <set>

#include "combmap/csv.hpp"
#include "combmap/diagnostics.hpp"

namespace combmap::batch {

namespace {

struct Header {
  int name_column = -1;
  std::vector<std::string> parameters;  // per column; empty for the name column
};

Header ReadHeader(const std::vector<std::string>& fields, const SourceLocation& where, Diagnostics* d) {
  static const std::regex kParameter(R"([A-Za-z_][A-Za-z0-9_]*\.[A-Za-z_][A-Za-z0-9_.]*)");
  Header h;
  for (std::size_t c = 0; c < fields.size(); ++c) {
    const auto column = csv::Trim(fields[c]);
    h.parameters.push_back(column == "name" ? std::string() : column);
    if (column == "name") {
      h.name_column = static_cast<int>(c);
    } else if (!std::regex_match(column, kParameter)) {
      d->Error(where, fmt::format("column {} '{}' is neither 'name' nor a parameter node.param", c + 1, column));
    }
  }
  if (h.name_column < 0) d->Error(where, "no column 'name' (each side needs a name: its output folder)");
  return h;
}

void CheckName(const std::string& name, const SourceLocation& where, std::set<std::string>* seen, Diagnostics* d) {
  static const std::regex kFolderName(R"([A-Za-z0-9][A-Za-z0-9._-]*)");
  if (!std::regex_match(name, kFolderName)) {
    d->Error(where, fmt::format("side name '{}' is not a folder name (letters, digits, . _ -)", name));
  } else if (!seen->insert(name).second) {
    d->Error(where, fmt::format("side name '{}' appears twice", name));
  }
}

CombSide ReadRow(const std::vector<std::string>& fields, const Header& h, const SourceLocation& where,
                 std::set<std::string>* names, Diagnostics* d) {
  CombSide side;
  side.line = where.line;
  if (fields.size() != h.parameters.size()) {
    d->Error(where, fmt::format("{} fields where the header has {}", fields.size(), h.parameters.size()));
    return side;
  }
  side.name = csv::Trim(fields[h.name_column]);
  CheckName(side.name, where, names, d);
  for (std::size_t c = 0; c < fields.size(); ++c) {
    const auto value = csv::Trim(fields[c]);
    if (!h.parameters[c].empty() && !value.empty()) side.overrides.push_back(h.parameters[c] + "=" + value);
  }
  return side;
}

}  // namespace

std::vector<CombSide> ReadSideTable(const std::filesystem::path& csv_file) {
  std::ifstream in(csv_file);
  if (!in) throw std::runtime_error(fmt::format("cannot open the side table {}", csv_file.string()));
  Diagnostics d;
  std::optional<Header> header;
  std::set<std::string> names;
  std::vector<CombSide> sides;
  std::vector<std::string> fields;
  std::string line;
  for (int line_no = 1; std::getline(in, line); ++line_no) {
    if (line_no == 1) csv::DropByteOrderMark(&line);
    if (csv::Trim(line).empty()) continue;
    const SourceLocation where{csv_file.string(), line_no, 1};
    if (!csv::SplitRecord(line, &fields)) {
      d.Error(where, "a quoted field is not closed");
      continue;
    }
    if (!header) {
      header = ReadHeader(fields, where, &d);
      continue;
    }
    if (header->name_column < 0) continue;  // reported at the header; rows cannot be named
    sides.push_back(ReadRow(fields, *header, where, &names, &d));
  }
  if (header && header->name_column >= 0 && sides.empty()) d.Error({csv_file.string(), 1, 1}, "no side rows under the header");
  if (!header) d.Error({csv_file.string(), 1, 1}, "the side table is empty (expected a header row with 'name')");
  d.ThrowIfAny("side table " + csv_file.string() + " is not valid");
  return sides;
}

}  // namespace combmap::batch
