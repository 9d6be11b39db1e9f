#pragma once
// How the ROS sources (gantry.rosbag, gantry.ros_live) pair camera images with positions and cut
// them into scans and a grid: one field list, so the two stages cannot drift apart.

#include <string>

#include "combmap/options.hpp"
#include "combmap/tile_bounds.hpp"

namespace combmap::gantry {

struct RosScanOptions {
  std::string position_units = "m";
  double position_tolerance_s = 0.5;
  std::string scan_start_topic;
  double scan_gap_s = 600;
  int first_scan_id = 0;
  int side = 0;
  double scale_mm_per_px = 0.033;
  double grid_tolerance_mm = 5;
  template <class V> void VisitParams(V&& v) {
    v("position_units", position_units, Param().OneOf({"m", "mm"}).Doc("unit of the position messages"));
    v("position_tolerance_s", position_tolerance_s,
      Param().Unit("s").Min(0).Max(3600).Doc("largest time between an image and its position"));
    v("scan_start_topic", scan_start_topic,
      Param().Doc("each message here starts a scan (a std_msgs/Header's seq is the scan id); empty: split by scan_gap_s"));
    v("scan_gap_s", scan_gap_s, Param().Unit("s").Above(0).Max(1e7).Doc("a pause between images longer than this starts a scan"));
    v("first_scan_id", first_scan_id, Param().Min(0).Max(1e9).Doc("id of the first scan when scans are numbered"));
    v("side", side, Param().Min(0).Max(1).Doc("comb side the images show"));
    v("scale_mm_per_px", scale_mm_per_px, Param().Unit("mm/px").Min(kMinTileScaleMmPerPx).Max(kMaxTileScaleMmPerPx).Doc("pixel size on the comb"));
    v("grid_tolerance_mm", grid_tolerance_mm,
      Param().Unit("mm").Above(0).Max(1000).Doc("positions closer than this share a grid row or column"));
  }
};

}  // namespace combmap::gantry
