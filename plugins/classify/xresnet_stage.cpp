#include "xresnet_stage.hpp"

#include <fmt/format.h>

#include "combmap/model_path.hpp"

namespace combmap::classify {

StageInfo XResNetClassifier::Info() {
  return {.name = "classify.xresnet",
          .summary = "cell content (7 classes) per detection by the XResNet-18 classifier through OpenCV DNN",
          .yaml_example = "id: classify\n"
                          "stage: classify.xresnet\n"
                          "inputs: {tile: gantry/tile, detections: detect/detections}\n"
                          "params: {model: cell_classifier.onnx, crop_mm: 10.6, batch_size: 50,\n"
                          "         views: central, tile_overlap: 0.73, grid_cols: 10, grid_rows: 9, central_margin_mm: 1}",
          .inputs = {kTile, kDetections},
          .outputs = {kClasses}};
}

XResNetClassifier::XResNetClassifier(const Options& options, const StageContext& context)
    : options_(options), context_(context), classifier_(ResolveModelPath(context, options.model)) {}

std::vector<std::size_t> XResNetClassifier::Selected(const Tile& tile, const Detections& detections) const {
  std::vector<std::size_t> selected;
  selected.reserve(detections.cells.size());
  if (options_.views == "all") {
    for (std::size_t i = 0; i < detections.cells.size(); ++i) selected.push_back(i);
    return selected;
  }
  const PixelWindow window = CentralWindow(tile, options_.window);
  const auto raise = [](std::atomic<int>& seen, int v) {
    for (int old = seen.load(); v > old && !seen.compare_exchange_weak(old, v);) {
    }
  };
  raise(last_col_seen_, tile.grid_col);
  raise(last_row_seen_, tile.grid_row);
  for (std::size_t i = 0; i < detections.cells.size(); ++i)
    if (window.Contains(detections.cells[i].centre_px)) selected.push_back(i);
  return selected;
}

void XResNetClassifier::EndOfScan(const ScanBoundary& scan, Outputs& out) {
  (void)scan;
  (void)out;
  const int cols = last_col_seen_ + 1, rows = last_row_seen_ + 1;
  if (options_.views != "central" || cols == 0) return;
  if ((cols < options_.window.grid_cols || rows < options_.window.grid_rows) && !warned_small_grid_.exchange(true)) {
    context_.metrics->Set("grid_seen_smaller", 1, "count", "views: central: the tiles spanned less than grid_cols x grid_rows");
    context_.Warn(fmt::format(
        "views: central: the tiles so far span a {} x {} grid, grid_cols x grid_rows is {} x {}: the cells beyond "
        "the last column or row are left unclassified; set grid_cols and grid_rows to the gantry's grid",
        cols, rows, options_.window.grid_cols, options_.window.grid_rows));
  }
}

void XResNetClassifier::Process(const Inputs& in, Outputs& out) {
  const Tile& tile = *in.Get(kTile);
  const Detections& detections = *in.Get(kDetections);
  if (tile.image.type() != CV_8UC1)
    throw std::runtime_error(fmt::format("classify.xresnet: tile {} is not 8-bit grey", tile.key().tile));
  // Detections carry their tile's scale; the tile's is the same unless a stage resampled one.
  const double scale = detections.scale_mm_per_px > 0 ? detections.scale_mm_per_px : tile.scale_mm_per_px;
  const std::vector<std::size_t> selected = Selected(tile, detections);
  const bool every_view = selected.size() == detections.cells.size();
  std::vector<Detection> cells;  // the central window's detections (views: central); every view needs no copy
  if (!every_view) {
    cells.reserve(selected.size());
    for (std::size_t i : selected) cells.push_back(detections.cells[i]);
  }
  const auto probabilities = classifier_.Classify(
      classifier_.CropDetections(tile.image, every_view ? detections.cells : cells, scale, options_.crop_mm), options_.batch_size);
  CellClasses classes;
  classes.key = detections.key;
  classes.probabilities.assign(detections.cells.size(), ClassProbabilities{});  // all zero: not classified here
  for (std::size_t k = 0; k < selected.size(); ++k) classes.probabilities[selected[k]] = probabilities[k];
  if (context_.metrics) {
    context_.metrics->Add("detections_classified", static_cast<double>(selected.size()));
    context_.metrics->Add("detections_not_classified", static_cast<double>(detections.cells.size() - selected.size()));
  }
  out.Emit(kClasses, std::move(classes));
}

}  // namespace combmap::classify
