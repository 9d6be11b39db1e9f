#pragma once
// CSV records as RFC 4180 writes them, for every table combmap reads (manifests, side tables,
// truth and metric files): a field in double quotes may hold commas and doubled quotes.

#include <string>
#include <vector>

namespace combmap::csv {

// Splits one record into its fields (quotes removed, "" read as "). Returns false when a quote
// is left open; `fields` then holds what was read.
bool SplitRecord(const std::string& line, std::vector<std::string>* fields);

// The text without leading and trailing blanks and tabs (and a '\r' left by CRLF line ends).
std::string Trim(const std::string& text);

// Drops the UTF-8 byte order mark that spreadsheet programs put before a CSV's first line.
void DropByteOrderMark(std::string* first_line);

// A field with a comma, a quote or a line break, quoted as RFC 4180 asks; others as they are.
std::string Quote(const std::string& field);

}  // namespace combmap::csv
