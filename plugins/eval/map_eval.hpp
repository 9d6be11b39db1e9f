#pragma once
// eval.map — scores the comb map after every scan against the simulator's ground truth
// (docs/metrics.md, "Map"): share of the ever-visible cells that are mapped, spurious cells,
// median and 95th-percentile position error (after removing the map's global offset), class
// accuracy of cells observed within the last 2 days and of predicted ones, and the count per
// class. Writes map_metrics.csv (one row per scan), map_metrics.txt (the last one),
// predicted_cells.csv (every scan's cells not observed within recent_days: the filter's
// prediction beside the truth and the cell's last observation) and true_cells.csv (the truth,
// so saved maps can be scored with `combmap eval map`). Given the
// map's forecast (optional input), each forecast is scored against the truth of the first later
// scan at most 0.6 days before its time (forecast_metrics.csv: class accuracy of the forecast cells).
// Resumes (docs/runtime.md, "Resume"): what each scan brought (the truth so far, the map, the
// forecast) is kept in <output>/resume/<id>/ and replayed, so a resumed run scores as an
// uninterrupted one.
//
//   - id: score_map
//     stage: eval.map
//     inputs: {tile: gantry/tile, map: map/map, forecast: map/forecast}

#include <map>
#include <optional>
#include <vector>

#include "combmap/eval/map_metrics.hpp"
#include "combmap/scan_journal.hpp"
#include "combmap/stage.hpp"

namespace combmap::eval_stages {

class MapEval final : public Stage {
 public:
  struct Options {
    double match_distance_mm = 1.3;
    double recent_days = 2;
    template <class V> void VisitParams(V&& v) {
      v("match_distance_mm", match_distance_mm,
        Param().Unit("mm").Above(0).Max(10).Doc("a map cell this close to a true cell (after alignment) is that cell"));
      v("recent_days", recent_days, Param().Unit("days").Min(0).Max(365).Doc("cells observed within this are 'recent'"));
    }
  };
  static constexpr Input<Tile> kTile{"tile", "the source's tiles, with their ground truth", true};
  static constexpr Input<CombMap> kMap{"map", "the map after each scan", true};
  static constexpr Input<CombMap> kForecast{"forecast", "the map predicted ahead after each scan (scored when the scans reach its time)", true};
  static StageInfo Info();

  MapEval(const Options& options, const StageContext& context);
  void Process(const Inputs& in, Outputs& out) override;
  void EndOfStream(Outputs& out) override;
  bool Resumable() const override { return true; }
  std::optional<std::int64_t> CheckpointedScan() const override;
  void RestoreCheckpoint(std::int64_t scan_id) override;

 private:
  void AddTruth(const Tile& tile);
  void ScoreMap(const CombMap& map, const CombMap* forecast);
  void SaveScan(const CombMap& map, const CombMap* forecast) const;
  std::string TruthJson() const;
  void RestoreTruth(const std::string& json);
  void WriteScores() const;
  void SetRunMetrics();
  std::vector<eval::TrueCellState> TruthNow(std::int64_t scan_id) const;
  eval::MapMetricsOptions MetricsOptions() const;
  void ScoreDueForecasts(const CombMap& map);
  void WriteForecastMetrics() const;
  double ForecastAccuracy() const;  // pooled over every scored forecast

  struct ScoredForecast {
    double made_days, target_days, scored_days;
    eval::MapMetrics metrics;
  };

  Options options_;
  StageContext context_;
  std::map<std::int64_t, eval::TrueCellState> truth_;
  std::map<std::int64_t, std::int64_t> last_scan_in_view_;
  std::vector<eval::MapMetrics> rows_;
  std::vector<std::pair<double, CombMap>> pending_forecasts_;  // (time made, forecast)
  std::vector<ScoredForecast> forecasts_;
  std::int64_t last_map_scan_ = -1;
  std::optional<Eigen::Vector2d> first_tile_error_mm_;  // odometry - truth of the first tile seen
  ScanJournal journal_;
  std::optional<std::int64_t> restored_through_;  // a resume's scans after it are forgotten at the first write
};

}  // namespace combmap::eval_stages
