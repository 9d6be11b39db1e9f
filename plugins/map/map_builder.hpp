#pragma once
// The comb map itself (docs/method.md §3, §4.4, §4.5), independent of any pipeline: tiles go in, in
// scan order, and are kept until their scan ends. After the first `initial_scans` scans the
// initial map M_0 is built; every later scan is merged tile by tile: the scan's common odometry
// offset is voted for by all its tiles (registration/offset_votes.hpp), then each tile is
// registered to the map around it (Algorithm 1) and merged.
//
//   combmap::map::MapBuilder builder(options);
//   for (each scan) {
//     for (each tile) builder.AddTile(cells_of(tile));
//     for (const TileOutcome& o : builder.EndScan(scan, t)) ...  // where each tile went
//   }
//   const combmap::CombMap& m = builder.map();

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "combmap/filter/cell_filter.hpp"
#include "combmap/correspondences.hpp"
#include "combmap/map.hpp"
#include "combmap/message_key.hpp"
#include "combmap/tile.hpp"
#include "combmap/registration/cell_index.hpp"
#include "map_options.hpp"

namespace combmap::map {

// What the map needs of one tile: its detections in the hive frame at the tile's odometry, and
// (optionally) their descriptors and class probabilities, in the same order.
struct TileCells {
  MessageKey key;
  double time_days = 0;
  Eigen::Vector2d odometry_position_mm{0, 0};
  Eigen::Vector2d footprint_mm{0, 0};  // image width and height on the comb
  std::vector<Eigen::Vector2d> centres_mm;
  std::vector<double> radii_mm;
  std::vector<Descriptor> descriptors;            // empty: no descriptors (spatial criterion only)
  // Empty: no classifier (beliefs only predicted); an all-zero entry: that detection was not
  // classified in this view (combmap/classified.hpp) and updates no belief.
  std::vector<ClassProbabilities> probabilities;
  // Per detection: found by the detector itself (DetectionSource::kDetector), else proposed by
  // lattice.complete. Empty: every detection is the detector's.
  std::vector<bool> by_detector;
  bool ByDetector(std::size_t i) const { return by_detector.empty() || by_detector[i]; }
  // The tile's image shrunk to MapOptions::scan_offset_image_mm_per_px (8-bit grey); empty: the
  // scan offset comes from the detections' votes alone.
  cv::Mat thumbnail;
  std::size_t size() const { return centres_mm.size(); }
};

// The latest image of one tile index at its registered position: what the next scan's tile at
// that index is correlated with to find the scan's odometry offset.
struct ReferenceTile {
  cv::Mat thumbnail;  // 8-bit grey at MapOptions::scan_offset_image_mm_per_px
  Eigen::Vector2d position_mm{0, 0};
};
using ReferenceTiles = std::map<int, ReferenceTile>;  // by tile index

// Per-run diagnostics in the layout of the thesis's Tab. 11 (docs/method.md §4.5), plus the initial map.
struct MapDiagnostics {
  std::int64_t tiles_registered = 0;
  std::int64_t tiles_rejected = 0;
  std::int64_t tiles_without_detections = 0;
  std::int64_t detections_registered = 0;  // merged into existing cells or made new ones
  std::int64_t detections_rejected = 0;    // in rejected tiles
  std::int64_t detections_matched = 0;     // of the registered ones, those that matched a cell
  std::int64_t cells_created = 0;
  std::int64_t cells_excluded = 0;         // removed by NMS
  std::int64_t cells_unconfirmed = 0;      // removed: detected in too few of their views
  // Initial map: image pairs of one tile index across the initial scans, and tile maps merged.
  std::int64_t initial_pairs = 0;
  std::int64_t initial_pairs_rejected = 0;
  std::int64_t initial_tile_maps_rejected = 0;
};

// A scan's common odometry offset, as the votes of its tiles found it.
struct ScanOffset {
  bool estimated = false;             // false: no votes (or the search is off); tiles start at odometry
  bool from_images = false;           // tiles correlated with the reference images (else detection votes)
  Eigen::Vector2d shift_mm{0, 0};     // added to every tile's odometry before Algorithm 1
  double distinctness = 0;            // the peak over its best alias (>= 1; large: unambiguous)
  double votes = 0;                   // tiles (images) or detections that voted
  // Tiles whose own correlation agrees with the scan's (within half a cell): their own shift,
  // by tile index. The others start from shift_mm.
  std::map<int, Eigen::Vector2d> tile_shifts_mm;
  Eigen::Vector2d ShiftOf(int tile_index) const {
    const auto it = tile_shifts_mm.find(tile_index);
    return it != tile_shifts_mm.end() ? it->second : shift_mm;
  }
};

// What happened to one tile. AddTile only buffers (buffered = true); EndScan says the rest.
struct TileOutcome {
  MessageKey key;
  bool buffered = false;          // waiting for the end of its scan
  bool registered = false;
  bool rejected = false;
  bool no_detections = false;
  Eigen::Vector2d position_mm{0, 0};  // registered camera position (odometry if not registered)
  Correspondences registration;       // to the map; empty while buffered
  int matched = 0;
  int created = 0;
  int excluded = 0;
};

class MapBuilder {
 public:
  explicit MapBuilder(const MapOptions& options, int side = 0);

  TileOutcome AddTile(const TileCells& tile);
  // Closes a scan: builds M_0 after the initial scans, or registers and merges the scan's tiles;
  // then advances all beliefs to `time_days`, refreshes summaries and neighbour edges. Returns
  // the outcome of every tile merged now (all initial scans' tiles when M_0 is built; empty
  // while the initial scans are still being collected).
  std::vector<TileOutcome> EndScan(std::int64_t scan_id, double time_days);

  bool initialised() const { return initialised_; }
  int buffered_scans() const { return static_cast<int>(initial_scans_.size()); }
  const CombMap& map() const { return map_; }
  // For edits from outside the method (review corrections, review_corrections.hpp) between scans.
  CombMap& mutable_map() { return map_; }
  const MapDiagnostics& diagnostics() const { return diagnostics_; }
  const filter::CellFilter& filter() const { return filter_; }
  // The offset of the last scan merged after M_0 (not estimated before).
  const ScanOffset& last_scan_offset() const { return last_scan_offset_; }
  // The map predicted `days` ahead (prediction only), summaries refreshed.
  CombMap Forecast(int days) const;
  // Continues from a saved map (resume); the map must have been built with these options.
  // `references`: the reference images saved with it (empty: the next scan votes by detections).
  void Restore(CombMap map, const MapDiagnostics& diagnostics, ReferenceTiles references = {});
  // The images the next scan is correlated with (after M_0).
  const ReferenceTiles& references() const { return references_; }

 private:
  struct Member {  // one detection merged into an initial-map cell
    Eigen::Vector2d position_mm;
    double radius_mm;
    const Descriptor* descriptor;
    const ClassProbabilities* probabilities;
    double time_days;
    std::int64_t scan_id;
    bool by_detector;
  };
  // The initial map M_0 and its steps (map_builder.cpp says the order).
  using TilesByIndex = std::map<int, std::vector<const TileCells*>>;
  struct InitialScanOffsets {
    std::map<std::int64_t, ScanOffset> by_scan;  // each initial scan's offset from the first
    bool image_aligned = false;                  // the first scan's tiles were placed by their images
  };
  struct TilePlacement {  // one tile index's images across the initial scans
    std::vector<Eigen::Vector2d> positions_mm;
    std::vector<bool> tied_to_first;  // registered (through others) to the first image
  };
  struct TileMap {  // the cells of one tile index's images
    std::vector<Cell> cells;
    std::vector<std::vector<Member>> members;  // per cell
    std::vector<std::pair<MessageKey, Eigen::Vector2d>> positions;
  };
  void BuildInitialMap(std::vector<TileOutcome>* outcomes);
  InitialScanOffsets EstimateInitialScanOffsets(const TilesByIndex& by_index) const;
  ScanOffset InitialScanOffset(const std::vector<TileCells>& scan, const TilesByIndex& by_index,
                               std::int64_t reference_scan, const ReferenceTiles& first_images) const;
  TileMap BuildTileMap(int tile_index, const std::vector<const TileCells*>& tiles, const InitialScanOffsets& offsets);
  TilePlacement PlaceTileImages(int tile_index, const std::vector<const TileCells*>& tiles,
                                const InitialScanOffsets& offsets);
  std::vector<std::vector<Member>> ClusterMembers(const std::vector<Member>& members) const;
  std::vector<Cell> MergeTileMaps(std::vector<TileMap>& tile_maps, bool image_aligned, std::vector<TileOutcome>* outcomes);
  Correspondences RegisterTileMap(const std::vector<Cell>& merged, const TileMap& tm, bool image_aligned) const;
  void CountInitialViews(std::vector<Cell>& cells, const std::vector<TileOutcome>& outcomes) const;
  void AdoptInitialCells(std::vector<Cell> cells);

  // A later scan, tile by tile.
  std::vector<TileOutcome> MergeScan();
  TileOutcome MergeTile(const TileCells& tile, const Eigen::Vector2d& shift_mm);
  TileOutcome RejectTile(const TileCells& tile, TileOutcome out);
  Correspondences RegisterTileToMap(const TileCells& tile, const Eigen::Vector2d& shift_mm,
                                    const registration::CellIndex& reachable) const;
  // Matched detections update their cell; the others become new cells.
  void MergeDetections(const TileCells& tile, TileOutcome* out);
  // The map around a tile that registration and NMS look at: its footprint grown by the search
  // and weighting radii.
  Eigen::Vector2d ReachOf(const TileCells& tile) const;
  bool InitialIsVisual() const;
  bool UpdateIsVisual() const;

  // The first initial scan's tiles placed by correlating the images of overlapping tiles and the
  // least squares over those offsets (docs/method.md §4.2): each tile's shift from its odometry, by tile
  // index. Empty without images.
  std::map<int, Eigen::Vector2d> AlignByImages(const std::vector<TileCells>& scan) const;
  Tile ThumbnailTile(const cv::Mat& thumbnail, const Eigen::Vector2d& position_mm) const;
  // Offset votes of `moving` tiles against `fixed` (one index per tile, or the map for all).
  ScanOffset VoteScanOffset(const std::vector<std::pair<const registration::CellIndex*, const TileCells*>>& pairs) const;
  // The scan's offset from its tiles' images correlated with `references` (not estimated when
  // no tile has both an image and a reference, or no correlation is valid).
  ScanOffset CorrelateScanOffset(const std::vector<const TileCells*>& tiles, const ReferenceTiles& references) const;
  // The tiles' images become the references of their tile index, at their registered positions
  // (unregistered ones at odometry + fallback_shift_mm).
  void KeepReferences(const std::vector<TileCells>& tiles, const std::vector<TileOutcome>& outcomes,
                      const Eigen::Vector2d& fallback_shift_mm);
  static Member MemberOf(const TileCells& tile, std::size_t i, const Eigen::Vector2d& position_mm);
  Cell CellFromMembers(std::vector<Member> members);
  void MergeMeasurement(Cell& cell, const TileCells& tile, std::size_t i, const Eigen::Vector2d& position_mm);
  // NMS over `cells[candidates]` (counted as excluded); returns the indices removed.
  std::vector<std::size_t> EraseOverlapping(std::vector<Cell>& cells, const std::vector<std::size_t>& candidates);
  // Every cell well inside the footprint of a tile registered at `position_mm` gains a view.
  void CountViews(std::vector<Cell>& cells, const Eigen::Vector2d& position_mm, const Eigen::Vector2d& footprint_mm) const;
  // Removes the cells judged false detections (MapOptions::confirm_views).
  void RemoveUnconfirmed();
  bool IsCell(const Cell& c) const;  // a judged cell found in enough of its views to stay
  void RefreshEdges();
  void Summarise(Cell& c) const;

  MapOptions options_;
  registration::CellRegistrationOptions initial_registration_;
  registration::CellRegistrationOptions update_registration_;
  filter::CellFilter filter_;
  CombMap map_;
  MapDiagnostics diagnostics_;
  bool initialised_ = false;
  std::vector<std::vector<TileCells>> initial_scans_;  // tiles of each initial scan
  std::vector<std::int64_t> initial_scan_ids_;
  std::vector<TileCells> scan_tiles_;  // the current scan's tiles, once M_0 exists
  ScanOffset last_scan_offset_;
  ReferenceTiles references_;
};

}  // namespace combmap::map
