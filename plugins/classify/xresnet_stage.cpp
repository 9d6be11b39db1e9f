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
                          "         views: central, tile_overlap: 0.73, grid_cols: 10, grid_rows: 9, central_margin_mm: 1,\n"
                          "         reuse_unchanged: true, reuse_window_mm: 4.4, reuse_thumbnail_px: 24, reuse_max_difference: 0.8,\n"
                          "         reuse_min_probability: 0.95, reuse_search_mm: 2, reuse_max_age_days: 2, reuse_max_stops: 4096}",
          .inputs = {kTile, kDetections},
          .outputs = {kClasses}};
}

XResNetClassifier::XResNetClassifier(const Options& options, const StageContext& context)
    : options_(options), context_(context), classifier_(ResolveModelPath(context, options.model)), memory_(options.reuse) {}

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
  if (options_.reuse_unchanged && context_.metrics) {
    context_.metrics->Set("reuse_memory_bytes", static_cast<double>(memory_.bytes()), "bytes",
                          "reuse_unchanged: thumbnails and answers remembered");
    context_.metrics->Set("reuse_stops", static_cast<double>(memory_.stops()), "count", "reuse_unchanged: gantry stops remembered");
  }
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

std::vector<ClassProbabilities> XResNetClassifier::Answer(const Tile& tile, const std::vector<Detection>& cells,
                                                          double scale_mm_per_px) {
  auto classify = [&](const std::vector<Detection>& these) {
    return classifier_.Classify(classifier_.CropDetections(tile.image, these, scale_mm_per_px, options_.crop_mm),
                                options_.batch_size);
  };
  if (!options_.reuse_unchanged) return classify(cells);
  std::vector<Eigen::Vector2d> centres_px;
  centres_px.reserve(cells.size());
  for (const Detection& d : cells) centres_px.push_back(d.centre_px);
  const CropMemory::Recall recall = memory_.Look(tile, centres_px);
  std::vector<Detection> changed;  // the cells the net has to see
  for (std::size_t k = 0; k < cells.size(); ++k)
    if (!recall.reuse[k]) changed.push_back(cells[k]);
  const std::vector<ClassProbabilities> fresh = classify(changed);
  // Each cell's answer, and what the stop remembers for the next scan.
  std::vector<ClassProbabilities> answers(cells.size());
  std::vector<RememberedCrop> remembered(cells.size());
  for (std::size_t k = 0, next = 0; k < cells.size(); ++k) {
    if (recall.reuse[k]) {
      remembered[k] = *recall.nearest[k];
    } else {
      remembered[k] = {.centre_px = centres_px[k], .thumbnail = memory_.ThumbnailAt(tile, centres_px[k]),
                       .probabilities = fresh[next++], .classified_days = tile.time_days};
    }
    answers[k] = remembered[k].probabilities;
  }
  memory_.Remember(tile, std::move(remembered));
  if (context_.metrics) {
    context_.metrics->Add("detections_reused", static_cast<double>(cells.size() - changed.size()));
    context_.metrics->Add("detections_forwarded", static_cast<double>(changed.size()));
  }
  return answers;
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
  const std::vector<Detection>& chosen = every_view ? detections.cells : cells;
  const auto probabilities = Answer(tile, chosen, scale);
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
