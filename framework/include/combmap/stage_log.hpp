#pragma once
// Where a stage's warnings go. A stage never prints to stderr: it calls
// `context.Warn("...")` (StageContext, stage.hpp) and the runtime writes the line to the run's
// console (between progress lines, never inside one), prefixed with "warning: <node> (<stage>): ",
// and counts it for the node in run_summary.json (`warnings`). `Note` lines go the same way and
// are not counted.
//
//   context_.Warn(fmt::format("{}: {}; tile skipped", where, reason));

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

#include "combmap/export.hpp"

namespace combmap {

class COMBMAP_API StageLog {
 public:
  // Receives one finished line (no newline). Empty: lines go to stderr.
  using Sink = std::function<void(const std::string& line)>;
  // `who` starts every line: "<node> (<stage>)" in a run.
  explicit StageLog(std::string who, Sink sink = {});

  void Warn(const std::string& message);  // "warning: <who>: <message>", counted
  void Note(const std::string& message);  // "<who>: <message>"
  std::int64_t warnings() const { return warnings_.load(); }

 private:
  void Write(const std::string& line) const;
  std::string who_;
  Sink sink_;
  std::atomic<std::int64_t> warnings_{0};
};

}  // namespace combmap
