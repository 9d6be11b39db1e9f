#pragma once
// The one way stages and sinks report figures (counts, errors, AP, timings). The run summary,
// `combmap compare` and every eval tool read them from here. Thread-safe.

#include <map>
#include <mutex>
#include <string>

#include "combmap/export.hpp"

namespace combmap {

struct Metric {
  double value = 0;
  std::string unit;  // "mm", "%", "count", "" ...
  std::string doc;
};

class COMBMAP_API MetricsRecorder {
 public:
  // Replaces the metric's value.
  void Set(const std::string& name, double value, const std::string& unit = {}, const std::string& doc = {});
  // Adds to a counter (created at 0).
  void Add(const std::string& name, double delta, const std::string& unit = "count");
  std::map<std::string, Metric> Snapshot() const;

 private:
  mutable std::mutex mutex_;
  std::map<std::string, Metric> metrics_;
};

}  // namespace combmap
