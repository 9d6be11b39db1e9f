#pragma once
// What the ROS sources (gantry.rosbag, gantry.ros_live) share: an image takes the camera
// position nearest to it in time, and a scan without a grid gets one from its positions.

#include <Eigen/Core>
#include <vector>

#include "ros/bag_io.hpp"

namespace combmap::gantry {

// The position nearest in time to stamp_s within tolerance_s, nullptr if none; `sorted` is in
// stamp order. A tie goes to the earlier position.
const bag::Position* NearestInTime(const std::vector<bag::Position>& sorted, double stamp_s, double tolerance_s);

// A tile's place in its scan.
struct GridPlace {
  int tile_index = 0;
  int grid_row = 0, grid_col = 0;
};
// A bag or a topic has no grid: a tile's grid row and column are the ranks of its y and x among
// the scan's positions (positions closer than tolerance_mm share a row or column); its tile index
// is its place in the scan.
std::vector<GridPlace> GridOfScan(const std::vector<Eigen::Vector2d>& positions_mm, double tolerance_mm);

}  // namespace combmap::gantry
