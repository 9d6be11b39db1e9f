#pragma once
// How the map pictures are drawn (docs/method.md §4.8). One field list serves the viewer.pictures stage
// and `combmap render --set name=value`.

#include <string>

#include "combmap/options.hpp"

namespace combmap::viewer {

struct PictureOptions {
  double px_per_mm = 10;           // a 5.3 mm cell is 53 px across: room for its LS and E labels
  int max_image_px = 4500;         // longest side: a whole 420 mm side at 10 px/mm; larger maps get coarser
  double margin_mm = 4;            // around the cells (and the stitched scan)
  double forecast_after_days = 1;  // semantic view: cells unseen this long are marked as forecasts
  double label_min_cell_px = 28;   // per-cell text only where a cell is this wide or wider
  template <class V> void VisitParams(V&& v) {
    v("px_per_mm", px_per_mm, Param().Unit("px/mm").Min(0.5).Max(100).Doc("resolution of the pictures"));
    v("max_image_px", max_image_px,
      Param().Unit("px").Min(200).Max(30000).Doc("longest side of the map area; a larger map is drawn at a lower px_per_mm"));
    v("margin_mm", margin_mm, Param().Unit("mm").Min(0).Max(100).Doc("blank border around the map"));
    v("forecast_after_days", forecast_after_days,
      Param().Unit("days").Min(0).Max(365).Doc("semantic view: cells not observed for this long are hatched as the filter's forecast"));
    v("label_min_cell_px", label_min_cell_px,
      Param().Unit("px").Min(0).Max(1000).Doc("cells drawn narrower than this get no text (LS, E, observation count)"));
  }
};

}  // namespace combmap::viewer
