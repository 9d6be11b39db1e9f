#pragma once
// A small simulated world for plugin tests: 640 x 480 px tiles over one region of side 0, two
// days, half a tile of overlap, bees on 10 % of the comb. Tests set the rest (odometry, seed).

#include <vector>

#include "combmap/sim/options.hpp"

namespace combmap::sim {

inline SimulatorOptions SmallWorld(std::vector<double> scan_region_side0_mm) {
  SimulatorOptions o;
  o.render.image_width_px = 640;
  o.render.image_height_px = 480;
  o.render.bee_coverage = 0.1;
  o.gantry.season_days = 2;
  o.gantry.tile_overlap = 0.5;
  o.gantry.scan_region_side0_mm = std::move(scan_region_side0_mm);
  return o;
}

}  // namespace combmap::sim
