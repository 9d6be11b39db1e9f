#pragma once
// classify.xresnet — the content of every detected cell (docs/method.md §4.6): a square of crop_mm
// around each detection, resized to the net's input (128 x 128), classified by the XResNet-18
// (models/cell_classifier.onnx, trained by training/classifier/) through OpenCV DNN, in batches
// per tile. Output: the softmax over the seven observation classes per detection, in the
// detections' order. The normalisation and class order come from the model's sidecar YAML.
// views: central classifies only the detections in the tile's central window (central_window.hpp:
// one grid step around its centre, open towards the grid's outer sides), so that each cell is
// classified in its most central view of a scan (~1.2 of its ~7.6); the others get all-zero
// probabilities (combmap/classified.hpp), which the map does not fuse.
// reuse_unchanged: true answers a crop from the stop's last scan without a forward pass when it
// looks unchanged (crop_memory.hpp: same stop, within reuse_search_mm, thumbnail difference at
// most reuse_max_difference, remembered answer at least reuse_min_probability and at most
// reuse_max_age_days old); the others go through the net as before.
//
//   - id: classify
//     stage: classify.xresnet
//     inputs: {tile: gantry/tile, detections: detect/detections}
//     params: {model: cell_classifier.onnx, crop_mm: 10.6, batch_size: 50,
//              views: central, tile_overlap: 0.73, grid_cols: 10, grid_rows: 9, central_margin_mm: 1,
//              reuse_unchanged: true, reuse_window_mm: 4.4, reuse_thumbnail_px: 24, reuse_max_difference: 0.8,
//              reuse_min_probability: 0.95, reuse_search_mm: 2, reuse_max_age_days: 2, reuse_max_stops: 4096}

#include <fmt/format.h>

#include <atomic>
#include <string>

#include "central_window.hpp"
#include "crop_memory.hpp"
#include "combmap/classifier/cell_classifier.hpp"
#include "combmap/stage.hpp"
#include "combmap/tile.hpp"

namespace combmap::classify {

struct XResNetOptions {
  std::string model = "cell_classifier.onnx";
  double crop_mm = 10.6;  // the dataset export's classification_crop_mm: ~2 cell diameters
  // 64 hits a slow path of OpenCV 4.6 DNN with this net (1.6x the time of 50 or 100 per crop).
  int batch_size = 50;
  std::string views = "all";  // all: every detection of every tile; central: the central window's only
  CentralWindowOptions window;
  bool reuse_unchanged = false;  // changes results (a remembered answer instead of the net's): off unless asked
  CropMemoryOptions reuse;
  template <class V>
  void VisitParams(V&& v) {
    v("model", model,
      Param().Doc("ONNX classifier with its .yaml sidecar; relative: pipeline dir, $COMBMAP_MODEL_PATH, models/"));
    v("crop_mm", crop_mm, Param().Unit("mm").Min(1).Max(100).Doc("side of the square cropped around each cell centre"));
    v("batch_size", batch_size, Param().Min(1).Max(4096).Doc("crops per forward pass of the net"));
    v("views", views, Param().OneOf({"all", "central"}).Doc(
        "all: classify every detection; central: only those in the tile's central window (one grid step around "
        "its centre, open at the grid's outer sides), each cell in its most central view of a scan; the rest "
        "get all-zero probabilities, which the map does not fuse"));
    v("tile_overlap", window.tile_overlap,
      Param().Min(0).Max(0.95).Doc("views: central: the gantry's tile overlap (share of the field of view); the window is the footprint x (1 - overlap)"));
    v("grid_cols", window.grid_cols, Param().Min(0).Max(10000).Doc("views: central: the gantry's grid, tiles across (0: not set)"));
    v("grid_rows", window.grid_rows, Param().Min(0).Max(10000).Doc("views: central: the gantry's grid, tiles down (0: not set)"));
    v("central_margin_mm", window.margin_mm, Param().Unit("mm").Min(0).Max(100).Doc(
        "views: central: the window widened this much each way (gantry repeatability, detection jitter)"));
    v("reuse_unchanged", reuse_unchanged, Param().Doc(
        "answer a crop that looks unchanged since the stop's last scan with the probabilities the net gave it then "
        "(no forward pass), when that answer was confident and recent"));
    v("reuse_window_mm", reuse.window_mm, Param().Unit("mm").Min(0.5).Max(50).Doc(
        "reuse_unchanged: side of the square around the cell centre the change test compares (the cell's opening)"));
    v("reuse_thumbnail_px", reuse.thumbnail_px,
      Param().Unit("px").Min(4).Max(128).Doc("reuse_unchanged: side of the thumbnail the change test compares"));
    v("reuse_max_difference", reuse.max_difference, Param().Min(0).Max(10).Doc(
        "reuse_unchanged: largest mean absolute difference of the contrast-normalised thumbnails in any 4 x 4 block"));
    v("reuse_min_probability", reuse.min_probability,
      Param().Min(0).Max(1).Doc("reuse_unchanged: the remembered answer's largest probability at least this"));
    v("reuse_search_mm", reuse.search_mm, Param().Unit("mm").Min(0).Max(20).Doc(
        "reuse_unchanged: a remembered crop's centre at most this far from the new one's, in the stop's tile"));
    v("reuse_max_age_days", reuse.max_age_days, Param().Unit("days").Min(0).Max(1000).Doc(
        "reuse_unchanged: the net ran on the remembered crop at most this long before; older ones are classified again"));
    v("reuse_max_stops", reuse.max_stops, Param().Min(1).Max(1000000).Doc(
        "reuse_unchanged: gantry stops remembered (sides x grid); beyond it the stop seen longest ago is forgotten"));
  }
  bool IsValid(std::string* error) const {
    if (views == "central" && (window.grid_cols < 1 || window.grid_rows < 1)) {
      *error = fmt::format("views: central needs grid_cols and grid_rows >= 1 (the gantry's grid), got {} x {}",
                           window.grid_cols, window.grid_rows);
      return false;
    }
    return true;
  }
};

class XResNetClassifier final : public Stage {
 public:
  using Options = XResNetOptions;
  static constexpr Input<Tile> kTile{"tile", "the tile the detections were found in"};
  static constexpr Input<Detections> kDetections{"detections", "cells to classify"};
  static constexpr Output<CellClasses> kClasses{"classes", "softmax over the 7 observation classes per detection"};
  static StageInfo Info();

  XResNetClassifier(const Options& options, const StageContext& context);
  void Process(const Inputs& in, Outputs& out) override;
  // views: central: warns (once) when the scans' tiles stop short of grid_cols x grid_rows (the
  // scan region shrank, the grid was not changed with it): beyond the last column or row seen the
  // windows stay closed and those cells go unclassified.
  // reuse_unchanged: also records what the memory holds (reuse_memory_bytes, reuse_stops).
  void EndOfScan(const ScanBoundary& scan, Outputs& out) override;

 private:
  // The detections to classify: all, or those in the tile's central window (their indices).
  std::vector<std::size_t> Selected(const Tile& tile, const Detections& detections) const;
  // The cells' probabilities: remembered where unchanged (reuse_unchanged), the net's otherwise
  // (only those cells are cropped).
  std::vector<ClassProbabilities> Answer(const Tile& tile, const std::vector<Detection>& cells, double scale_mm_per_px);

  Options options_;
  StageContext context_;
  classifier::CellClassifier classifier_;
  CropMemory memory_;
  mutable std::atomic<int> last_col_seen_{-1}, last_row_seen_{-1};  // concurrent calls: the grid's extent seen
  std::atomic<bool> warned_small_grid_{false};
};

}  // namespace combmap::classify
