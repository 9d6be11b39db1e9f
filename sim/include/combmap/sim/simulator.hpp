#pragma once
// The hive simulator: comb lattice, colony biology over days, gantry scans with odometry
// errors, and IR tile rendering with full ground truth. Deterministic from the seed: the same
// options give the same bytes, whatever the order or thread in which tiles are rendered.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "combmap/ground_truth.hpp"
#include "combmap/sim/comb.hpp"
#include "combmap/sim/options.hpp"
#include "combmap/tile.hpp"

namespace combmap::sim {

// The biological state of one cell on one day.
struct CellState {
  TrueCellContent content = TrueCellContent::kEmpty;
  int day_in_stage = 0;  // 0-based days in the current stage (storage states: days in that state)
};

struct PlannedTile {
  int tile_index = 0;  // along the snake path
  int grid_row = 0;
  int grid_col = 0;
  double time_days = 0;
  Eigen::Vector2d true_position_mm{0, 0};
  Eigen::Vector2d odometry_position_mm{0, 0};
  bool missing = false;  // the gantry skipped it; a source should not emit it
};

struct ScanPlan {
  std::int64_t scan_id = 0;
  int side = 0;
  double time_days = 0;  // start of the scan
  Eigen::Vector2d odometry_offset_mm{0, 0};  // this scan's common odometry error
  std::vector<PlannedTile> tiles;            // in snake order, tiles[j].tile_index == j
};

// The tile grid of one side.
struct TileGrid {
  int rows = 0, cols = 0;
  std::vector<PlannedTile> tiles;  // snake order, true positions only
};

// The stops of a scan: the fewest tiles of fov_w x fov_h mm with the given overlap that cover the
// region {x0, y0, x1, y1} mm, centred on it, in snake order (row 0 left to right, row 1 back, ...).
// The simulator plans its scans with it and the live gantry drives the table along it.
TileGrid SnakePath(const std::vector<double>& region_mm, double fov_w_mm, double fov_h_mm, double overlap);

// Extra per-pixel truth, for tests and evaluation.
struct TileExtras {
  cv::Mat bee_mask;  // CV_8UC1, 255 where a bee body covers the pixel (before distortion)
};

// Every frame of the burst at a stop, in order: the tiles, and their images and bee masks apart.
struct RenderedBurst {
  std::vector<Tile> frames;
  std::vector<cv::Mat> images;     // frames[k].image
  std::vector<cv::Mat> bee_masks;  // as TileExtras::bee_mask
};

class HiveSimulator {
 public:
  // Throws std::invalid_argument naming the field on bad options.
  explicit HiveSimulator(const SimulatorOptions& options);
  ~HiveSimulator();
  HiveSimulator(const HiveSimulator&) = delete;
  HiveSimulator& operator=(const HiveSimulator&) = delete;

  const SimulatorOptions& options() const { return options_; }
  int num_sides() const { return options_.gantry.num_sides; }
  const Comb& comb(int side) const;
  TileGrid Grid(int side) const;

  // Every scan of the season, sorted by time (scan ids count up from 0).
  std::vector<ScanPlan> PlanScans() const;

  // Image and ground truth of one tile. Thread-safe; depends only on the options and
  // (plan.scan_id, tile_index).
  Tile RenderTile(const ScanPlan& plan, int tile_index, TileExtras* extras = nullptr) const;
  // Frame `frame` (0 <= frame < burst.frames_per_stop) of the burst the camera takes at a stop:
  // the bees have walked on for frame x seconds_per_frame; the comb, the lighting and the sensor
  // noise are frame 0's, so away from bees every frame has the same pixels. Frame 0 is RenderTile.
  Tile RenderFrame(const ScanPlan& plan, int tile_index, int frame, TileExtras* extras = nullptr) const;
  // Frames 0 .. frames_per_stop - 1 of the stop.
  RenderedBurst RenderBurst(const ScanPlan& plan, int tile_index) const;
  // The ground truth of a tile were bees to cover `bee_mask` (a TileExtras::bee_mask, or where an
  // image fused from a burst still shows bees): cells there are hidden or partly occluded.
  TileGroundTruth TruthUnderBeeMask(const ScanPlan& plan, int tile_index, const cv::Mat& bee_mask) const;

  // State on floor(time_days); valid for 0 <= time_days < season_days + 1.
  CellState StateAt(int side, std::int64_t cell_id, double time_days) const;
  // All cells of a side (in Comb::cells order) on floor(time_days).
  std::vector<CellState> StatesAt(int side, double time_days) const;

 private:
  struct Impl;
  const PlannedTile& Planned(const ScanPlan& plan, int tile_index) const;
  int DayOf(const PlannedTile& tile) const;
  SimulatorOptions options_;
  std::unique_ptr<const Impl> impl_;
};

}  // namespace combmap::sim
