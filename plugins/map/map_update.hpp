#pragma once
// map.update — the comb map of one side, kept current scan after scan (docs/method.md §3, §4.4, §4.5).
// The first `initial_scans` scans are buffered and build M_0; every later scan is buffered until
// its end, its common odometry offset voted for by all its tiles, and then each tile is
// registered to the map around it (weighted visual criterion by default): matched detections
// update their cells
// (incremental means, descriptor EMA, the Bayes filter, counts, match history, covariance) and
// the rest become new cells; NMS at IoU 0.3 then removes duplicates. After every scan all
// beliefs advance to the scan's time, Delaunay edges are refreshed and the map is written
// atomically to <output>/<history_dir>/scan_<n>.cmap and latest.cmap (`combmap map show`,
// `combmap run --resume`). What a scan keeps until its end is what registration needs — each
// tile's detections, descriptors, classes and a thumbnail for the scan offset — never the full
// images: the registered camera positions go out as `positions`, which the viewers join to the
// tiles they took (and downscaled) as they came (inputs: {tile: gantry/tile, positions: map/positions}).
//
//   - id: map
//     stage: map.update
//     inputs: {tile: gantry/tile, detections: detect/detections,
//              descriptors: describe/descriptors, classes: classify/classes}
//     params: {initial_scans: 5, update_criterion: weighted_visual,
//              confusion_matrix_path: cell_classifier_confusion.csv,
//              confirm_views: 10, min_detection_rate: 0.3, lattice_min_detection_rate: 0.7, recheck_confirmed: true}

#include <deque>
#include <memory>

#include "combmap/stage.hpp"
#include "combmap/tile_positions.hpp"
#include "map_builder.hpp"

namespace combmap::map {

class MapUpdate final : public Stage {
 public:
  using Options = MapOptions;
  static constexpr Input<Tile> kTile{"tile", "the tile (odometry position, scale, image)"};
  static constexpr Input<Detections> kDetections{"detections", "open cells found in the tile"};
  static constexpr Input<CellDescriptors> kDescriptors{"descriptors", "a descriptor per detection (visual criteria)", true};
  static constexpr Input<CellClasses> kClasses{"classes", "class probabilities per detection (the filter's measurements)", true};
  static constexpr Output<CombMap> kMap{"map", "the map after each scan (keyed by the whole scan)"};
  static constexpr Output<CombMap> kForecast{"forecast", "the map predicted forecast_days ahead (after each scan)"};
  static constexpr Output<TilePositions> kPositions{
      "positions", "each tile's registered camera position, after each scan (keyed by the whole scan)"};
  static constexpr Output<Correspondences> kRegistration{"registration", "each tile's registration to the map"};
  static StageInfo Info();

  MapUpdate(const Options& options, const StageContext& context);
  void Process(const Inputs& in, Outputs& out) override;
  void EndOfScan(const ScanBoundary& scan, Outputs& out) override;
  void EndOfStream(Outputs& out) override;
  bool Resumable() const override { return true; }
  std::optional<std::int64_t> CheckpointedScan() const override;
  void RestoreCheckpoint(std::int64_t scan_id) override;

 private:
  void WriteDiagnostics() const;
  void EmitPositions(const ScanBoundary& scan, const std::vector<TileOutcome>& outcomes, bool was_initialised, Outputs& out);
  void TakeReviewCorrections(std::int64_t scan_id, double time_days);

  std::int64_t corrections_applied_seq_ = 0;  // review corrections applied so far (by seq)

  Options options_;
  StageContext context_;
  std::unique_ptr<MapBuilder> builder_;
  int side_ = -1;
  std::vector<TilePosition> scan_tiles_;  // the buffered scan's tiles: key, grid cell, odometry
  std::deque<std::int64_t> reference_scans_;             // scans whose reference images are on disk, oldest first
};

// The map's Tab. 11 diagnostics as JSON and as a Markdown table.
// `offset`: the scan's voted odometry offset, written with the per-scan diagnostics.
// time_utc: the season's epoch + the map's time_days, ISO-8601 UTC.
std::string DiagnosticsJson(const MapDiagnostics& d, const CombMap& map, double epoch_unix_s,
                            const ScanOffset* offset = nullptr);
std::string DiagnosticsMarkdown(const MapDiagnostics& d, const CombMap& map);
MapDiagnostics DiagnosticsFromJson(const std::string& json);

}  // namespace combmap::map
