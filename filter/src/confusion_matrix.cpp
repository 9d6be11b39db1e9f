#include "combmap/filter/confusion_matrix.hpp"

#include <fmt/format.h>

#include "combmap/csv.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <istream>
#include <ostream>
#include <stdexcept>
#include <string_view>
#include <vector>

namespace combmap::filter {
namespace {

constexpr std::string_view kCorner = "true\\predicted";
constexpr int kColumns = kNumObservationClasses + 1;  // class name + one value per class

std::string_view Trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t\r");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t\r");
  return s.substr(first, last - first + 1);
}

std::string ClassOrder() {
  std::string order;
  for (int k = 0; k < kNumObservationClasses; ++k) {
    if (k) order += ", ";
    order += kObservationClassNames[k];
  }
  return order;
}

[[noreturn]] void Fail(const std::string& source, int line, const std::string& what) {
  throw std::runtime_error(fmt::format("{}:{}: {}", source, line, what));
}

// One record (RFC 4180, csv.hpp), each field without surrounding blanks.
std::vector<std::string> Fields(const std::string& line, const std::string& source, int line_number) {
  std::vector<std::string> fields;
  if (!csv::SplitRecord(line, &fields)) Fail(source, line_number, "a quoted field is not closed");
  for (auto& f : fields) f = csv::Trim(f);
  return fields;
}

void CheckHeader(const std::vector<std::string>& fields, const std::string& source, int line) {
  if (static_cast<int>(fields.size()) != kColumns)
    Fail(source, line,
         fmt::format("header: expected {} columns ({},{}), found {}", kColumns, kCorner,
                     ClassOrder(), fields.size()));
  if (fields[0] != kCorner)
    Fail(source, line, fmt::format("header: expected first column '{}', found '{}'", kCorner, fields[0]));
  for (int k = 0; k < kNumObservationClasses; ++k) {
    if (fields[k + 1] != kObservationClassNames[k])
      Fail(source, line,
           fmt::format("header: expected column {} to be class '{}' (class order: {}), found '{}'",
                       k + 2, kObservationClassNames[k], ClassOrder(), fields[k + 1]));
  }
}

}  // namespace

Eigen::Matrix<double, kNumObservationClasses, kNumObservationClasses> ConfusionMatrix::RowNormalised()
    const {
  Eigen::Matrix<double, kNumObservationClasses, kNumObservationClasses> normalised = values;
  for (int t = 0; t < kNumObservationClasses; ++t) normalised.row(t) /= values.row(t).sum();
  return normalised;
}

std::string ConfusionMatrix::Validate() const {
  for (int t = 0; t < kNumObservationClasses; ++t) {
    for (int p = 0; p < kNumObservationClasses; ++p) {
      const double v = values(t, p);
      if (!std::isfinite(v) || v < 0)
        return fmt::format("confusion matrix row '{}', column '{}': {} is not a finite non-negative number",
                           kObservationClassNames[t], kObservationClassNames[p], v);
    }
    // An all-zero row has no distribution to normalise: the sensor model would be undefined.
    if (values.row(t).sum() <= 0)
      return fmt::format("confusion matrix row '{}' is all zero", kObservationClassNames[t]);
  }
  return {};
}

ConfusionMatrix ParseConfusionMatrixCsv(std::istream& in, const std::string& source) {
  ConfusionMatrix matrix;
  matrix.values.setZero();
  bool have_header = false;
  int rows = 0;
  int line_number = 0;
  int last_line = 0;
  std::string line;
  while (std::getline(in, line)) {
    ++line_number;
    if (Trim(line).empty()) continue;  // blank lines (a trailing newline, say) carry nothing
    last_line = line_number;
    const auto fields = Fields(line, source, line_number);
    if (!have_header) {
      CheckHeader(fields, source, line_number);
      have_header = true;
      continue;
    }
    if (rows == kNumObservationClasses)
      Fail(source, line_number,
           fmt::format("unexpected row '{}' after the {} class rows", fields[0], kNumObservationClasses));
    const std::string_view expected = kObservationClassNames[rows];
    if (static_cast<int>(fields.size()) != kColumns)
      Fail(source, line_number,
           fmt::format("row '{}': expected {} columns (class name and {} values), found {}", fields[0],
                       kColumns, kNumObservationClasses, fields.size()));
    if (fields[0] != expected)
      Fail(source, line_number,
           fmt::format("expected the row of class '{}' (rows in order: {}), found '{}'", expected,
                       ClassOrder(), fields[0]));
    for (int p = 0; p < kNumObservationClasses; ++p) {
      const std::string_view text = fields[p + 1];
      double value = 0;
      const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
      if (text.empty() || ec != std::errc() || end != text.data() + text.size() || !std::isfinite(value))
        Fail(source, line_number,
             fmt::format("row '{}', column '{}': '{}' is not a number", expected, kObservationClassNames[p],
                         text));
      if (value < 0)
        Fail(source, line_number,
             fmt::format("row '{}', column '{}': {} is negative", expected, kObservationClassNames[p], text));
      matrix.values(rows, p) = value;
    }
    if (matrix.values.row(rows).sum() <= 0)
      Fail(source, line_number,
           fmt::format("row '{}' is all zero (every class needs at least one count)", expected));
    ++rows;
  }
  if (!have_header)
    Fail(source, std::max(line_number, 1),
         fmt::format("empty file, expected the header {},{}", kCorner, ClassOrder()));
  if (rows < kNumObservationClasses)
    Fail(source, last_line,
         fmt::format("expected {} class rows, found {} (missing '{}')", kNumObservationClasses, rows,
                     kObservationClassNames[rows]));
  return matrix;
}

ConfusionMatrix ReadConfusionMatrixCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(fmt::format("{}: cannot open confusion matrix file", path));
  return ParseConfusionMatrixCsv(in, path);
}

void WriteConfusionMatrixCsv(std::ostream& out, const ConfusionMatrix& matrix) {
  out << kCorner;
  for (const auto name : kObservationClassNames) out << ',' << name;
  out << '\n';
  for (int t = 0; t < kNumObservationClasses; ++t) {
    out << kObservationClassNames[t];
    // fmt's "{}" is the shortest text that reads back as the same double.
    for (int p = 0; p < kNumObservationClasses; ++p) out << ',' << fmt::format("{}", matrix.values(t, p));
    out << '\n';
  }
}

void WriteConfusionMatrixCsv(const std::string& path, const ConfusionMatrix& matrix) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(fmt::format("{}: cannot open for writing", path));
  WriteConfusionMatrixCsv(out, matrix);
  out.flush();
  if (!out) throw std::runtime_error(fmt::format("{}: write failed", path));
}

}  // namespace combmap::filter
