#pragma once
// What the simulator knows about a tile: the true camera position and every cell in view.
// Evaluation stages compare against it; real sources leave Tile::ground_truth empty.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "combmap/observation_class.hpp"

namespace combmap {

enum class CellVisibility : std::uint8_t {
  kFullyVisible = 0,
  kPartiallyOccluded,  // a bee or the tile border covers part of the opening
  kHiddenByBee,
  kCapped,  // closed with wax: never detected, its state comes from the filter
};

// The biological state of a simulated cell, finer than what a camera can tell.
enum class TrueCellContent : std::uint8_t {
  kEmpty = 0,
  kEgg,
  kWorkerLarva,
  kDroneLarva,
  kWorkerCapped,
  kDroneCapped,
  kPollen,
  kNectar,
  kHoney,
};

ObservationClass ObservationOf(TrueCellContent c);

struct CellTruth {
  std::int64_t cell_id = 0;           // stable over the whole simulation
  Eigen::Vector2d centre_mm{0, 0};    // hive frame
  double radius_mm = 0;               // inner radius of the opening
  Eigen::Vector2d centre_px{0, 0};    // in this tile's image
  double radius_px = 0;
  TrueCellContent content = TrueCellContent::kEmpty;
  int day_in_stage = 0;               // 0-based day within the current brood stage
  bool drone_cell = false;
  CellVisibility visibility = CellVisibility::kFullyVisible;
  ObservationClass observation() const { return ObservationOf(content); }
};

struct TileGroundTruth {
  Eigen::Vector2d true_camera_position_mm{0, 0};
  std::vector<CellTruth> cells;  // every cell whose centre lies inside the image
};

}  // namespace combmap
