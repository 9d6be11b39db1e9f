#pragma once
// The comb map of one side (docs/method.md §3): cells as vertices, Delaunay neighbours as edges.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "combmap/belief.hpp"
#include "combmap/cell_observation.hpp"

namespace combmap {

struct Cell {
  std::int64_t id = 0;  // stable across updates
  Eigen::Vector2d position_mm{0, 0};
  Eigen::Matrix2d position_covariance_mm2 = Eigen::Matrix2d::Zero();
  double radius_mm = 0;
  Descriptor descriptor{};
  Belief belief;
  // What the belief says (class, confidence, entropy), kept current by whoever changes the
  // belief, so that readers of a map (pictures, RViz, exports) need no filter.
  BeliefSummary summary;
  ClassProbabilities class_probabilities{};  // the belief summed per observation class
  double first_observed_days = 0;
  std::int64_t last_seen_scan = -1;  // id of the last scan that matched or created it
  double last_observed_days = 0;
  ObservationClass last_observed_class = ObservationClass::kOther;
  int observations = 0;
  // Of the observations, those the detector itself made (DetectionSource::kDetector), not
  // lattice.complete's proposals: map.update's confirmation weighs the two apart.
  int detector_observations = 0;
  int views = 0;  // registered tiles that had the cell well inside their view (detected or not)
  // false while map.update has not judged the cell yet (tentative: too few views to tell a cell
  // from a false detection); readers that report the map (eval, counts) skip tentative cells.
  bool confirmed = true;
  // Running mean and variance (Welford) of the cosine distances of this cell's matches.
  int matched_distances = 0;
  double matched_distance_mean = 0;
  double matched_distance_m2 = 0;
  // Every position measurement merged into the cell (spatial map, docs/method.md §4.8).
  std::vector<Eigen::Vector2f> measured_positions_mm;
};

struct CombMap {
  int side = 0;
  double time_days = 0;      // time of the last scan merged into it
  std::int64_t scans = 0;    // number of scans merged
  std::int64_t last_scan_id = -1;  // id of the last scan merged (resume continues after it)
  std::int64_t next_cell_id = 0;
  std::vector<std::string> state_names;  // the filter's states, index = belief entry
  std::vector<Cell> cells;
  std::vector<std::pair<std::int64_t, std::int64_t>> edges;  // cell ids, a < b
};

}  // namespace combmap
