#pragma once
// How good a comb map is against the simulator's ground truth (docs/method.md §3; docs/metrics.md,
// "Map"): coverage of every cell ever in view (open or capped, issue 14) and of the cells ever
// seen open (the thesis's figure), spurious cells, position error, class accuracy of recently
// observed, of predicted and of capped cells, and count error per class.

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "combmap/map.hpp"
#include "combmap/observation_class.hpp"

namespace combmap::eval {

// What the evaluation knows of one true cell at the map's time.
struct TrueCellState {
  std::int64_t cell_id = 0;
  Eigen::Vector2d centre_mm{0, 0};
  ObservationClass observation = ObservationClass::kOther;  // what a perfect classifier says now
  bool ever_visible = false;       // in some tile's view, not hidden by a bee, up to now (open or capped)
  bool ever_visible_open = false;  // ... while it was open (what an open-cell detector could see)
  bool in_view_now = false;        // in the view of the latest scan
};

struct MapMetricsOptions {
  double match_distance_mm = 1.3;  // a map cell within this of a true cell (after alignment) is it
  double recent_days = 2;          // "observed within the last 2 days"
  // The map frame's offset from the hive frame where known (the odometry error of the tile the
  // map is anchored to): on a lattice a nearest-cell estimate alone is ambiguous beyond half a
  // cell pitch. The median offset of pairs near this prior then refines it.
  std::optional<Eigen::Vector2d> prior_offset_mm;
};

// A confirmed map cell that matches no true cell, and what is nearest to it: a duplicate lies
// within a cell radius of a true cell another map cell already took; a phantom about one spacing
// from the nearest true cell is on the lattice's continuation (e.g. beyond the comb's edge).
struct SpuriousCell {
  std::int64_t map_cell_id = 0;
  Eigen::Vector2d position_mm{0, 0};  // in the hive frame (the map's offset removed)
  double nearest_true_mm = -1;        // distance to the nearest true cell; -1: none within 20 mm
  std::int64_t nearest_true_id = -1;
  bool nearest_true_mapped = false;   // that true cell is matched to another map cell
  ObservationClass predicted = ObservationClass::kOther;
  double last_observed_days = 0;
};

// A matched map cell not observed within recent_days: its class is the filter's prediction.
// Listed so that a wrong prediction can be traced to what the cell last showed and how long ago.
struct PredictedCell {
  std::int64_t map_cell_id = 0;
  std::int64_t true_cell_id = 0;
  ObservationClass truly = ObservationClass::kOther;     // the truth at the map's time
  ObservationClass predicted = ObservationClass::kOther;  // the belief's most likely class
  double confidence = 0;                                  // its probability
  ObservationClass last_observed = ObservationClass::kOther;
  double last_observed_days = 0;
  int observations = 0;
};

struct MapMetrics {
  double time_days = 0;
  std::int64_t map_cells = 0;        // confirmed cells: what the map reports (all of them are scored)
  std::int64_t tentative_cells = 0;  // cells the map has not judged yet (Cell::confirmed): not scored
  std::int64_t ever_visible_cells = 0;  // every cell ever in view, open or capped
  std::int64_t ever_visible_mapped = 0;
  std::int64_t ever_open_cells = 0;     // cells ever in view while open (the thesis's coverage)
  std::int64_t ever_open_mapped = 0;
  std::int64_t spurious_cells = 0;   // map cells matching no true cell
  std::vector<SpuriousCell> spurious;  // each of them (WriteSpuriousCellsCsv)
  Eigen::Vector2d map_offset_mm{0, 0};  // map frame minus hive frame (the first scan's odometry error)
  double median_error_mm = 0;
  double p95_error_mm = 0;
  double recent_days = 2;  // the options' recent_days these counts were split by (for the text)
  std::int64_t recent_cells = 0, recent_correct = 0;        // observed within recent_days
  std::int64_t predicted_cells = 0, predicted_correct = 0;  // not observed for longer
  std::vector<PredictedCell> predicted;  // each of them (WritePredictedCellsCsv)
  std::int64_t capped_cells = 0, capped_correct = 0;        // matched cells that are capped now (capped brood, honey)
  std::array<double, kNumObservationClasses> expected_count{};  // sum of the mapped cells' class probabilities
  std::array<std::int64_t, kNumObservationClasses> true_count{};  // true cells in the latest scan's view
  double coverage() const { return ever_visible_cells ? double(ever_visible_mapped) / ever_visible_cells : 0; }
  double open_coverage() const { return ever_open_cells ? double(ever_open_mapped) / ever_open_cells : 0; }
  double capped_accuracy() const { return capped_cells ? double(capped_correct) / capped_cells : 0; }
  // |expected - true| / true for class k; nullopt where no true cell has it.
  std::optional<double> count_error(int k) const {
    if (true_count[k] == 0) return std::nullopt;
    return std::abs(expected_count[k] - static_cast<double>(true_count[k])) / static_cast<double>(true_count[k]);
  }
  double spurious_share() const { return map_cells ? double(spurious_cells) / map_cells : 0; }
  double recent_accuracy() const { return recent_cells ? double(recent_correct) / recent_cells : 0; }
  double predicted_accuracy() const { return predicted_cells ? double(predicted_correct) / predicted_cells : 0; }
};

// Aligns the map to the truth by the median offset of nearest pairs, matches its confirmed cells
// one to one (closest first, within match_distance_mm) and computes the figures.
MapMetrics EvaluateMap(const CombMap& map, const std::vector<TrueCellState>& truth, const MapMetricsOptions& options = {});

// One CSV row per evaluation (header + lines) and a printable table. The last column, time_utc,
// is the season's epoch (`epoch_unix_s`, StageContext::season_epoch_unix_s) + time_days.
std::string MapMetricsCsvHeader();
std::string MapMetricsCsvLine(const MapMetrics& m, double epoch_unix_s);
std::string FormatMapMetrics(const MapMetrics& m);
// One row per spurious cell (header first): where it is and what is nearest to it.
void WriteSpuriousCellsCsv(const std::filesystem::path& path, const MapMetrics& m);
// One row per predicted cell of every evaluation in `rows` (header first), each with the map's time.
void WritePredictedCellsCsv(const std::filesystem::path& path, const std::vector<MapMetrics>& rows);

// The truth as a CSV file (id, x_mm, y_mm, class, ever_visible, ever_visible_open, in_view_now) so
// that any saved map can be scored later (`combmap eval map`); files without ever_visible_open
// (written before capped cells were cells) read as if every visible cell had been open.
void WriteTruthCsv(const std::filesystem::path& path, const std::vector<TrueCellState>& truth);
std::vector<TrueCellState> ReadTruthCsv(const std::filesystem::path& path);

// The odometry error of the tile a map is anchored at (docs/map.md), i.e. the prior offset
// eval.map scores with. eval.map writes it beside true_cells.csv, so that `combmap eval map`
// scores a saved map as eval.map did even where that error exceeds half a cell (2023 odometry).
inline constexpr const char* kMapAnchorFileName = "map_anchor.csv";
void WriteMapAnchorCsv(const std::filesystem::path& path, const Eigen::Vector2d& anchor_error_mm);
// Throws std::runtime_error naming the file and line when it is missing or malformed.
Eigen::Vector2d ReadMapAnchorCsv(const std::filesystem::path& path);

}  // namespace combmap::eval
