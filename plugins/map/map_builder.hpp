#pragma once
// The comb map itself (METHOD §3, §4.4, §4.5), independent of any pipeline: tiles go in, in
// scan order; after the first `initial_scans` scans the initial map M_0 is built, and every
// later tile is registered to the map and merged into it.
//
//   combmap::map::MapBuilder builder(options);
//   for (each scan) { for (each tile) builder.AddTile(cells_of(tile)); builder.EndScan(scan, t); }
//   const combmap::CombMap& m = builder.map();

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "cell_filter.hpp"
#include "combmap/correspondences.hpp"
#include "combmap/map.hpp"
#include "combmap/message_key.hpp"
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
  std::vector<ClassProbabilities> probabilities;  // empty: no classifier (beliefs only predicted)
  std::size_t size() const { return centres_mm.size(); }
};

// Per-run diagnostics in the layout of the thesis's Tab. 11 (METHOD §4.5), plus the initial map.
struct MapDiagnostics {
  std::int64_t tiles_registered = 0;
  std::int64_t tiles_rejected = 0;
  std::int64_t tiles_without_detections = 0;
  std::int64_t detections_registered = 0;  // merged into existing cells or made new ones
  std::int64_t detections_rejected = 0;    // in rejected tiles
  std::int64_t detections_matched = 0;     // of the registered ones, those that matched a cell
  std::int64_t cells_created = 0;
  std::int64_t cells_excluded = 0;         // removed by NMS
  // Initial map: image pairs of one tile index across the initial scans, and tile maps merged.
  std::int64_t initial_pairs = 0;
  std::int64_t initial_pairs_rejected = 0;
  std::int64_t initial_tile_maps_rejected = 0;
};

// What happened to one tile. Before the initial map exists tiles are only buffered.
struct TileOutcome {
  bool buffered = false;          // waiting for the initial map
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
  // Closes a scan: builds M_0 after the initial scans, then every time advances all beliefs to
  // `time_days`, refreshes summaries and neighbour edges. Returns the registered positions of
  // the tiles buffered for the initial map (keys and positions) once it is built, else empty.
  std::vector<std::pair<MessageKey, Eigen::Vector2d>> EndScan(std::int64_t scan_id, double time_days);

  bool initialised() const { return initialised_; }
  int buffered_scans() const { return static_cast<int>(initial_scans_.size()); }
  const CombMap& map() const { return map_; }
  const MapDiagnostics& diagnostics() const { return diagnostics_; }
  const filter::CellFilter& filter() const { return filter_; }
  // The map predicted `days` ahead (prediction only), summaries refreshed.
  CombMap Forecast(int days) const;
  // Continues from a saved map (resume); the map must have been built with these options.
  void Restore(CombMap map, const MapDiagnostics& diagnostics);

 private:
  struct Member {  // one detection merged into an initial-map cell
    Eigen::Vector2d position_mm;
    double radius_mm;
    const Descriptor* descriptor;
    const ClassProbabilities* probabilities;
    double time_days;
    std::int64_t scan_id;
  };
  void BuildInitialMap(std::vector<std::pair<MessageKey, Eigen::Vector2d>>* positions);
  Cell CellFromMembers(std::vector<Member> members);
  void MergeMeasurement(Cell& cell, const TileCells& tile, std::size_t i, const Eigen::Vector2d& position_mm);
  int SuppressOverlaps(const Eigen::Vector2d& centre_mm, const Eigen::Vector2d& half_extent_mm);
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
};

}  // namespace combmap::map
