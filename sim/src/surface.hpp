#pragma once
// A real comb face as the simulator's comb (CombOptions::surface_image): a bee-free photo whose
// every cell is marked. The photo replaces the rendered wax and cells; its marks, in millimetres,
// are the lattice and the cells' truth (open where the marks or the interior grey say so, else
// capped). Only the photo's content is fixed: bees, odometry, lighting and camera are simulated.

#include <filesystem>
#include <memory>
#include <vector>

#include <opencv2/core.hpp>

#include "combmap/sim/comb.hpp"
#include "combmap/sim/options.hpp"
#include "combmap/sim/simulator.hpp"

namespace combmap::sim::detail {

struct Surface {
  std::filesystem::path image_file, marks_file;
  cv::Mat image;                  // CV_8UC1, the photo as read
  double mm_per_px = 0;           // its pixel size; pixel (u, v) lies at (u, v) * mm_per_px in the hive frame
  Comb comb;                      // side 0: one frame over the photo, the marked cells (ids in the marks' order)
  std::vector<CellState> states;  // per cell of comb: kEmpty (open) or the capped content
  int open_cells = 0, capped_cells = 0;
};

// The photo and its marks for options.comb.surface_image, checked against the scan region and
// the tile scale; nullptr when surface_image is empty. Throws std::invalid_argument naming
// surface_image and the file or option at fault.
std::shared_ptr<const Surface> LoadSurface(const SimulatorOptions& options);

}  // namespace combmap::sim::detail
