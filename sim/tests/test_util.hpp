#pragma once
// Small helpers shared by the simulator tests.

#include <algorithm>
#include <stdexcept>
#include <string>
#include <vector>

#include "combmap/sim/simulator.hpp"

namespace combmap::sim::testing {

// Options that keep a test fast: a short season unless the test needs more.
inline SimulatorOptions FastOptions(double season_days = 4) {
  SimulatorOptions o;
  o.gantry.season_days = season_days;
  return o;
}

// The message a simulator made with these options throws (std::invalid_argument), or "".
inline std::string ErrorOf(const SimulatorOptions& o) {
  try {
    HiveSimulator sim(o);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return {};
}

inline double Percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(p * (v.size() - 1) + 0.5));
  return v[i];
}

}  // namespace combmap::sim::testing
