#include "combmap/viewer/rviz_markers.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <unordered_map>

#include "combmap/viewer/class_colours.hpp"
#include "combmap/map.hpp"
#include "combmap/season_time.hpp"

namespace combmap::viewer {

namespace {
constexpr double kMmToM = 1e-3;

std::array<float, 4> Rgba(ObservationClass c) {
  const Rgb rgb = ClassColour(c);
  return {rgb.r / 255.0f, rgb.g / 255.0f, rgb.b / 255.0f, 1.0f};
}
}  // namespace

RvizMarkerArray MarkersForMap(const CombMap& map, const RvizMarkerOptions& options) {
  RvizMarkerArray out;
  out.frame_id = options.frame_id;
  out.stamp_s = SeasonDaysToUnixSeconds(map.time_days, options.season_epoch_unix_s);
  out.markers.reserve(1 + map.cells.size() * (options.labels ? 2 : 1) + 1);
  RvizMarker clear;
  clear.shape = RvizMarker::Shape::kDeleteAll;
  out.markers.push_back(clear);

  for (const Cell& c : map.cells) {
    if (c.id < 0 || c.id > std::numeric_limits<std::int32_t>::max()) {
      throw std::runtime_error(fmt::format("cell id {} does not fit an RViz marker id (0 .. 2^31-1)", c.id));
    }
    RvizMarker m;
    m.ns = c.confirmed ? kCellsNamespace : kTentativeCellsNamespace;
    m.id = static_cast<int>(c.id);
    m.shape = RvizMarker::Shape::kCylinder;
    m.position_m = {c.position_mm.x() * kMmToM, c.position_mm.y() * kMmToM, 0};
    const double d = 2 * c.radius_mm * kMmToM;
    m.scale_m = {d, d, options.cell_height_mm * kMmToM};
    m.rgba = Rgba(c.summary.predicted_class);
    if (!c.confirmed) m.rgba = {0.45f, 0.45f, 0.45f, kTentativeAlpha};  // no class claimed yet
    out.markers.push_back(std::move(m));
  }
  if (options.labels) {
    for (const Cell& c : map.cells) {
      RvizMarker t;
      t.ns = kLastSeenNamespace;
      t.id = static_cast<int>(c.id);
      t.shape = RvizMarker::Shape::kText;
      // Negative hive z is towards the viewer (the parent frame's +z): the text floats above the cell.
      t.position_m = {c.position_mm.x() * kMmToM, c.position_mm.y() * kMmToM,
                      -(options.cell_height_mm + options.label_height_mm) * kMmToM};
      t.scale_m = {0, 0, options.label_height_mm * kMmToM};
      t.rgba = {0.05f, 0.05f, 0.05f, 1.0f};
      t.text = fmt::format("LS {}", static_cast<long long>(std::floor(std::max(0.0, map.time_days - c.last_observed_days))));
      out.markers.push_back(std::move(t));
    }
  }
  if (options.edges && !map.edges.empty()) {
    std::unordered_map<std::int64_t, const Cell*> by_id;
    for (const Cell& c : map.cells) by_id[c.id] = &c;
    RvizMarker lines;
    lines.ns = kEdgesNamespace;
    lines.id = 0;
    lines.shape = RvizMarker::Shape::kLineList;
    lines.scale_m = {0.1 * kMmToM, 0, 0};  // line width
    lines.rgba = {0.55f, 0.55f, 0.55f, 1.0f};
    const double z = options.cell_height_mm * kMmToM;  // behind the cells, seen only between them
    for (const auto& [a, b] : map.edges) {
      auto ia = by_id.find(a), ib = by_id.find(b);
      if (ia == by_id.end() || ib == by_id.end()) continue;
      lines.points_m.push_back({ia->second->position_mm.x() * kMmToM, ia->second->position_mm.y() * kMmToM, z});
      lines.points_m.push_back({ib->second->position_mm.x() * kMmToM, ib->second->position_mm.y() * kMmToM, z});
    }
    if (!lines.points_m.empty()) out.markers.push_back(std::move(lines));
  }
  return out;
}

StaticTransform HiveFrameTransform(const std::string& parent_frame, const std::string& hive_frame) {
  StaticTransform t;
  t.parent_frame = parent_frame;
  t.child_frame = hive_frame;
  t.rotation_xyzw = {1, 0, 0, 0};  // 180 degrees about x: (x, y, z) -> (x, -y, -z)
  return t;
}

}  // namespace combmap::viewer
