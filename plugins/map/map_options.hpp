#pragma once
// Parameters of the comb map (docs/method.md §3, §4.4, §4.5): how the initial map is built, how later
// scans update it, and the filter that keeps each cell's belief. One struct, shared by the
// map.update stage and the tools that rebuild or inspect maps.

#include <fmt/format.h>

#include <string>
#include <string_view>
#include <utility>

#include "combmap/filter/cell_filter.hpp"
#include "combmap/options.hpp"
#include "combmap/registration/cell_registration.hpp"

namespace combmap::map {

struct MapOptions {
  int initial_scans = 5;                 // N_initial: scans that build M_0 (docs/method.md §4)
  std::string initial_criterion = "visual";
  std::string update_criterion = "weighted_visual";
  double min_radius_mm = 1.5;            // detections outside [min, max] radius are not cells
  double max_radius_mm = 4.0;
  double cluster_distance_mm = 1.3;      // detections this close form one cell (L_threshold)
  double nms_iou = 0.3;                  // cells overlapping more are merged, the better-seen kept
  double descriptor_memory = 0.9;        // d <- m d + (1 - m) d_new
  double edge_max_diameters = 1.5;       // Delaunay neighbours closer than this many diameters
  int max_position_measurements = 1000;  // per cell, kept for the spatial map
  // A cell is judged once `confirm_views` registered tiles have had it in view (or it has been
  // detected that often): detected in fewer than min_detection_rate of its views, it was a false
  // detection (a bee's edge, the frame, half a cell) and leaves the map; otherwise it is
  // confirmed (with recheck_confirmed false it stays for good: a detector of open cells never
  // detects a cell capped later, its state comes from the filter).
  int confirm_views = 10;
  double min_detection_rate = 0.3;
  // A cell the detector itself found in fewer than min_detection_rate of its views is confirmed
  // only if, with lattice.complete's proposals counted, it was found in this share of them (the
  // higher of the two applies). A real capping's walls show in most views; a lattice site on
  // unbuilt wax passes the image evidence on noise now and then (docs/map.md, "Confirming cells").
  double lattice_min_detection_rate = 0.7;
  // Judge confirmed cells again at the end of every scan, on all their views: one that has fallen
  // below the bar leaves the map. A phantom that passed on the noise of its first views falls
  // as views come; a real cell stays found by a detector of every cell (open or capped). Not for
  // a detector of open cells only: a cell capped later is never detected again.
  bool recheck_confirmed = true;
  std::string history_dir = "map";       // snapshots, relative to the run's output directory
  int forecast_days = 5;                 // the `forecast` output: prediction only, this far ahead
  // Corrections made in `combmap review` (review/corrections.jsonl), taken in as observations of
  // certainty at their scan (review_corrections.hpp); relative to the run's output directory or absolute.
  std::string review_corrections;
  // Each scan's common odometry offset is found before Algorithm 1 registers each tile around it:
  // every tile's image is correlated with the latest image of its tile index (votes of the
  // detections when there are no images), and the tiles vote (registration/offset_votes.hpp).
  // 0 = off (the thesis: each tile alone around its odometry).
  double scan_offset_search_mm = 12.0;
  double scan_offset_image_mm_per_px = 0.6;  // tiles are correlated with their reference at this pixel size
  registration::CellRegistrationOptions registration;
  filter::FilterOptions filter;

  template <class V>
  void VisitParams(V&& v) {
    v("initial_scans", initial_scans, Param().Min(1).Max(1000).Doc("scans that build the initial map M_0"));
    v("initial_criterion", initial_criterion,
      Param().OneOf({"spatial", "visual"}).Doc("criterion for the image pairs of the initial map"));
    v("update_criterion", update_criterion,
      Param().OneOf({"spatial", "visual", "weighted_visual"}).Doc("criterion for tile-to-map registration"));
    v("min_radius_mm", min_radius_mm, Param().Unit("mm").Min(0).Max(20).Doc("detections with a smaller radius are ignored"));
    v("max_radius_mm", max_radius_mm, Param().Unit("mm").Above(0).Max(50).Doc("detections with a larger radius are ignored (a bee, two cells)"));
    v("cluster_distance_mm", cluster_distance_mm,
      Param().Unit("mm").Above(0).Max(10).Doc("initial map: detections this close are one cell"));
    v("nms_iou", nms_iou, Param().Min(0).Max(1).Doc("map cells overlapping more are merged"));
    v("descriptor_memory", descriptor_memory,
      Param().Min(0).Max(1).Doc("share of a cell's descriptor kept at each match (EMA)"));
    v("edge_max_diameters", edge_max_diameters,
      Param().Above(0).Max(10).Doc("Delaunay neighbours closer than this many cell diameters are edges"));
    v("max_position_measurements", max_position_measurements,
      Param().Min(0).Max(1000000).Doc("position measurements kept per cell for the spatial map"));
    v("confirm_views", confirm_views,
      Param().Min(0).Max(100000).Doc("a cell is confirmed or removed once this many registered tiles had it in view (0: never removed)"));
    v("min_detection_rate", min_detection_rate,
      Param().Min(0).Max(1).Doc("share of those views in which a cell must have been detected to stay in the map"));
    v("lattice_min_detection_rate", lattice_min_detection_rate,
      Param().Min(0).Max(1).Doc(
          "a cell the detector itself found in fewer than min_detection_rate of its views stays only if found in this "
          "share of them with lattice.complete's proposals counted (at or below min_detection_rate: no stricter bar)"));
    v("recheck_confirmed", recheck_confirmed,
      Param().Doc("judge confirmed cells again after every scan on all their views; those below the bar leave the map "
                  "(for a detector of every cell: one of open cells never detects a cell capped later)"));
    v("history_dir", history_dir, Param().Doc("map snapshots, relative to the run's output directory"));
    v("forecast_days", forecast_days,
      Param().Unit("days").Min(0).Max(365).Doc("the forecast output predicts the map this far ahead; 0: no forecast"));
    v("review_corrections", review_corrections,
      Param().Doc("corrections file of `combmap review` (e.g. review/corrections.jsonl) taken in as observations of "
                  "certainty at their scan; relative to the run's output directory; empty: none (docs/review.md)"));
    v("scan_offset_search_mm", scan_offset_search_mm,
      Param().Unit("mm").Min(0).Max(100).Doc(
          "each scan's common odometry offset is searched this far (tile images correlated with the previous "
          "scan's, or detection votes) before each tile is registered around it (0: off, every tile alone "
          "around its odometry as in the thesis)"));
    v("scan_offset_image_mm_per_px", scan_offset_image_mm_per_px,
      Param().Unit("mm/px").Above(0.05).Max(5).Doc(
          "pixel size of the tile images correlated with the previous scan's to find the scan offset"));
    // The registration's own `criterion` is replaced by the two above.
    registration.VisitParams([&v](const char* name, auto& value, Param param) {
      if (std::string_view(name) != "criterion") v(name, value, std::move(param));
    });
    filter.VisitParams(v);
  }
  bool IsValid(std::string* error) const {
    *error = CheckOutputName("history_dir", history_dir);
    if (error->empty() && min_radius_mm >= max_radius_mm)
      *error = fmt::format("min_radius_mm = {} must be < max_radius_mm = {}", min_radius_mm, max_radius_mm);
    return error->empty() && filter.IsValid(error);
  }
};

}  // namespace combmap::map
