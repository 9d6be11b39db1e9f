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
//
//   - id: classify
//     stage: classify.xresnet
//     inputs: {tile: gantry/tile, detections: detect/detections}
//     params: {model: cell_classifier.onnx, crop_mm: 10.6, batch_size: 50,
//              views: central, tile_overlap: 0.73, grid_cols: 10, grid_rows: 9, central_margin_mm: 1}

#include <fmt/format.h>

#include <atomic>
#include <string>

#include "central_window.hpp"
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
  void EndOfScan(const ScanBoundary& scan, Outputs& out) override;

 private:
  // The detections to classify: all, or those in the tile's central window (their indices).
  std::vector<std::size_t> Selected(const Tile& tile, const Detections& detections) const;

  Options options_;
  StageContext context_;
  classifier::CellClassifier classifier_;
  mutable std::atomic<int> last_col_seen_{-1}, last_row_seen_{-1};  // concurrent calls: the grid's extent seen
  std::atomic<bool> warned_small_grid_{false};
};

}  // namespace combmap::classify
