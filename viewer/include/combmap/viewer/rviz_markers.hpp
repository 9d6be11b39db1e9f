#pragma once
// The map as RViz markers, in plain C++ (no ROS type here: the C++17 ROS code in ros/ and the
// C++20 stages both include it).
//
// Frames (docs/viewer.md): markers are in the hive frame (`frame_id`, default "hive"): origin at
// the side's top-left corner marker, x right, y down, like the pictures, but in metres as ROS
// wants. Its z = x cross y points into the comb. A latched static transform places it in a z-up
// parent frame ("world") turned 180 degrees about x, so RViz looking down the parent's z shows the
// comb the way the pictures do: x to the right, y down.
//
// Layers (marker namespaces): "cells" — one flat cylinder per confirmed cell at its position, as
// wide as the cell, in its predicted class colour; "tentative_cells" — the same for cells
// map.update has not confirmed yet (Cell::confirmed), grey and translucent, a layer of its own so
// RViz can hide it; "last_seen" — a text "LS <days>" above each cell (days
// since last observed, relative to the map time); "edges" — the neighbour graph as one line list.
// Each MarkerArray starts with a DELETEALL so cells dropped from the map disappear.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace combmap {
struct CombMap;
}

namespace combmap::viewer {

struct RvizMarker {
  enum class Shape { kCylinder, kText, kLineList, kDeleteAll };
  std::string ns;
  int id = 0;
  Shape shape = Shape::kCylinder;
  std::array<double, 3> position_m{0, 0, 0};  // in frame_id
  std::array<double, 3> scale_m{0, 0, 0};     // cylinder: diameter, diameter, height; text: z = height
  std::array<float, 4> rgba{0, 0, 0, 1};
  std::string text;                                 // kText
  std::vector<std::array<double, 3>> points_m;      // kLineList, pairs
};

struct RvizMarkerArray {
  std::string frame_id;
  double stamp_s = 0;  // map time, real: the season's epoch + time_days, as the gantry bags stamp tiles
  std::vector<RvizMarker> markers;
};

// A latched static transform parent -> child (translation in m, rotation as a quaternion).
struct StaticTransform {
  std::string parent_frame, child_frame;
  std::array<double, 3> translation_m{0, 0, 0};
  std::array<double, 4> rotation_xyzw{0, 0, 0, 1};
};

struct RvizMarkerOptions {
  std::string frame_id = "hive";
  double cell_height_mm = 0.5;   // thickness of the cylinders
  double label_height_mm = 1.2;  // height of the LS text
  bool labels = true;
  bool edges = true;
  double season_epoch_unix_s = 0;  // the stamp's: StageContext::season_epoch_unix_s
};

inline constexpr const char* kCellsNamespace = "cells";
inline constexpr const char* kLastSeenNamespace = "last_seen";
inline constexpr const char* kTentativeCellsNamespace = "tentative_cells";
inline constexpr float kTentativeAlpha = 0.35f;
inline constexpr const char* kEdgesNamespace = "edges";

// DELETEALL, one cylinder per cell, one LS text per cell (if labels), one line list (if edges
// and the map has any). Throws std::runtime_error if a cell id does not fit a marker id (int32).
RvizMarkerArray MarkersForMap(const CombMap& map, const RvizMarkerOptions& options);

// parent -> hive: the 180-degree turn about x described above.
StaticTransform HiveFrameTransform(const std::string& parent_frame, const std::string& hive_frame);

}  // namespace combmap::viewer
