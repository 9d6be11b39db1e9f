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
                          "params: {model: cell_classifier.onnx, crop_mm: 10.6, batch_size: 50}",
          .inputs = {kTile, kDetections},
          .outputs = {kClasses}};
}

XResNetClassifier::XResNetClassifier(const Options& options, const StageContext& context)
    : options_(options), classifier_(ResolveModelPath(context, options.model)) {}

void XResNetClassifier::Process(const Inputs& in, Outputs& out) {
  const Tile& tile = *in.Get(kTile);
  const Detections& detections = *in.Get(kDetections);
  if (tile.image.type() != CV_8UC1)
    throw std::runtime_error(fmt::format("classify.xresnet: tile {} is not 8-bit grey", tile.key().tile));
  // Detections carry their tile's scale; the tile's is the same unless a stage resampled one.
  const double scale = detections.scale_mm_per_px > 0 ? detections.scale_mm_per_px : tile.scale_mm_per_px;
  CellClasses classes;
  classes.key = detections.key;
  classes.probabilities =
      classifier_.Classify(classifier_.CropDetections(tile.image, detections.cells, scale, options_.crop_mm),
                           options_.batch_size);
  out.Emit(kClasses, std::move(classes));
}

}  // namespace combmap::classify
