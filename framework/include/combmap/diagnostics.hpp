#pragma once
// Errors found while reading and validating a pipeline, each with where it is and a hint.
// Validation collects every error before reporting, so a user fixes them all in one pass.

#include <stdexcept>
#include <string>
#include <vector>

#include "combmap/export.hpp"

namespace combmap {

struct SourceLocation {
  std::string file;  // "pipelines/default.yaml", or "--set" for command-line overrides
  int line = 0;      // 1-based; 0 when unknown
  int column = 0;    // 1-based
  std::string ToString() const;  // "file:line:column"
};

struct Diagnostic {
  SourceLocation where;
  std::string message;  // names the node, the key and the value
  std::string hint;     // "did you mean 'x'?", the allowed range, ... (may be empty)
  std::string ToString() const;  // "file:12:7: error: message (hint: ...)"
};

class COMBMAP_API Diagnostics {
 public:
  void Error(SourceLocation where, std::string message, std::string hint = {});
  bool empty() const { return items_.empty(); }
  std::size_t size() const { return items_.size(); }
  const std::vector<Diagnostic>& items() const { return items_; }
  std::string ToString() const;  // one line per diagnostic
  // Throws ValidationError carrying every diagnostic, if there are any.
  void ThrowIfAny(const std::string& what) const;

 private:
  std::vector<Diagnostic> items_;
};

class COMBMAP_API ValidationError : public std::runtime_error {
 public:
  ValidationError(const std::string& what, std::vector<Diagnostic> diagnostics);
  const std::vector<Diagnostic>& diagnostics() const { return diagnostics_; }

 private:
  std::vector<Diagnostic> diagnostics_;
};

// The closest candidate by edit distance, or empty if none is close enough to suggest.
std::string ClosestMatch(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace combmap
