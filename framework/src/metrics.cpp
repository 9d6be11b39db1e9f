#include "combmap/metrics.hpp"

namespace combmap {

void MetricsRecorder::Set(const std::string& name, double value, const std::string& unit, const std::string& doc) {
  std::lock_guard lock(mutex_);
  metrics_[name] = {value, unit, doc};
}

void MetricsRecorder::Add(const std::string& name, double delta, const std::string& unit) {
  std::lock_guard lock(mutex_);
  auto& m = metrics_[name];
  m.value += delta;
  if (m.unit.empty()) m.unit = unit;
}

std::map<std::string, Metric> MetricsRecorder::Snapshot() const {
  std::lock_guard lock(mutex_);
  return metrics_;
}

}  // namespace combmap
