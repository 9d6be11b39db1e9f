#pragma once
// Detections at the true cells of a simulated tile, as a perfect detector would report them: the
// input a test of a describer, a classifier or a registration gives when the detector is not
// under test.
//
//   const combmap::Detections d = combmap::testing::TrueDetections(tile);                   // open cells
//   const auto all = combmap::testing::TrueDetections(tile, {.open_cells_only = false, .inside_image = true});

#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "combmap/cell_truth.hpp"
#include "combmap/detection.hpp"
#include "combmap/tile.hpp"

namespace combmap::testing {

struct TrueDetectionsOptions {
  bool open_cells_only = true;  // open and in view (OpenInView: what the open-cell detectors find)
  bool inside_image = false;    // only cells whose centre lies in the image
  std::size_t max_cells = std::numeric_limits<std::size_t>::max();
};

// In the ground truth's order; `ids` (if given) gets each detection's true cell id.
inline Detections TrueDetections(const Tile& tile, const TrueDetectionsOptions& options = {},
                                 std::vector<std::int64_t>* ids = nullptr) {
  Detections d;
  d.key = tile.key();
  d.scale_mm_per_px = tile.scale_mm_per_px;
  for (const auto& c : tile.ground_truth->cells) {
    if (d.cells.size() >= options.max_cells) break;
    if (options.open_cells_only && !OpenInView(c)) continue;
    const bool inside = c.centre_px.x() >= 0 && c.centre_px.y() >= 0 && c.centre_px.x() < tile.image.cols &&
                        c.centre_px.y() < tile.image.rows;
    if (options.inside_image && !inside) continue;
    Detection det;
    det.centre_px = c.centre_px;
    det.radius_px = c.radius_px;
    det.box_px = cv::Rect2d(c.centre_px.x() - c.radius_px, c.centre_px.y() - c.radius_px, 2 * c.radius_px, 2 * c.radius_px);
    d.cells.push_back(det);
    if (ids) ids->push_back(c.cell_id);
  }
  return d;
}

}  // namespace combmap::testing
