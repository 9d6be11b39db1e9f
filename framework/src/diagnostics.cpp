#include "combmap/diagnostics.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace combmap {

std::string SourceLocation::ToString() const {
  if (line <= 0) return file;
  return fmt::format("{}:{}:{}", file, line, column);
}

std::string Diagnostic::ToString() const {
  std::string s = fmt::format("{}: error: {}", where.ToString(), message);
  if (!hint.empty()) s += fmt::format(" (hint: {})", hint);
  return s;
}

void Diagnostics::Error(SourceLocation where, std::string message, std::string hint) {
  items_.push_back({std::move(where), std::move(message), std::move(hint)});
}

std::string Diagnostics::ToString() const {
  std::string s;
  for (const auto& d : items_) s += d.ToString() + "\n";
  return s;
}

void Diagnostics::ThrowIfAny(const std::string& what) const {
  if (!items_.empty()) throw ValidationError(what + ":\n" + ToString(), items_);
}

ValidationError::ValidationError(const std::string& what, std::vector<Diagnostic> diagnostics)
    : std::runtime_error(what), diagnostics_(std::move(diagnostics)) {}

namespace {
std::size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}
}  // namespace

std::string ClosestMatch(const std::string& word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_d = std::max<std::size_t>(2, word.size() / 3) + 1;
  for (const auto& c : candidates) {
    // A name missing only its unit suffix ("radius" for "radius_mm") counts as a near miss.
    const bool prefix = word.size() >= 3 && (c.rfind(word, 0) == 0 || word.rfind(c, 0) == 0);
    const auto d = prefix ? 1 : EditDistance(word, c);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  return best;
}

}  // namespace combmap
