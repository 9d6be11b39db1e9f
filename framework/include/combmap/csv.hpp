#pragma once
// CSV records as RFC 4180 writes them, for every table combmap reads (manifests, side tables,
// truth and metric files): a field in double quotes may hold commas and doubled quotes.

#include <charconv>
#include <cmath>
#include <string>
#include <system_error>
#include <type_traits>
#include <vector>

namespace combmap::csv {

// Splits one record into its fields (quotes removed, "" read as "). Returns false when a quote
// is left open; `fields` then holds what was read.
bool SplitRecord(const std::string& line, std::vector<std::string>* fields);

// The text without leading and trailing blanks and tabs (and a '\r' left by CRLF line ends).
std::string Trim(const std::string& text);

// The whole field (blanks around it allowed) as a number; a floating-point one must be finite.
template <class T>
bool ParseNumber(const std::string& field, T* value) {
  const std::string t = Trim(field);
  if (t.empty()) return false;
  const char* end = t.data() + t.size();
  const auto [ptr, ec] = std::from_chars(t.data(), end, *value);
  if constexpr (std::is_floating_point_v<T>) {
    if (ec == std::errc() && !std::isfinite(*value)) return false;
  }
  return ec == std::errc() && ptr == end;
}

// Drops the UTF-8 byte order mark that spreadsheet programs put before a CSV's first line.
void DropByteOrderMark(std::string* first_line);

// A field with a comma, a quote or a line break, quoted as RFC 4180 asks; others as they are.
std::string Quote(const std::string& field);

}  // namespace combmap::csv
