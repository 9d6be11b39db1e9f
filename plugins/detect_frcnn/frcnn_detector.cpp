#include "frcnn_detector.hpp"

#include <fmt/format.h>

#include <cmath>

#include "combmap/detection/windows.hpp"
#include "combmap/model_path.hpp"

namespace combmap::detect_frcnn {

bool FrcnnOptions::IsValid(std::string* error) const {
  *error = detection::CheckWindowOverlap(window_overlap_mm, working_scale_mm_per_px, cv::Size(window_width_px, window_height_px));
  return error->empty();
}

std::vector<Detection> ToCells(const std::vector<RawDetection>& raw, double min_score, double nms_iou) {
  std::vector<Detection> found;
  found.reserve(raw.size());
  for (const auto& r : raw) {
    if (r.score < min_score) continue;
    Detection d;
    d.box_px = cv::Rect2d(r.box.x1, r.box.y1, r.box.x2 - r.box.x1, r.box.y2 - r.box.y1);
    d.centre_px = Eigen::Vector2d(0.5 * (r.box.x1 + r.box.x2), 0.5 * (r.box.y1 + r.box.y2));
    d.radius_px = 0.5 * std::max(d.box_px.width, d.box_px.height);
    d.detection_class = r.label == 1 ? DetectionClass::kFullyVisible : DetectionClass::kPartiallyOccluded;
    d.score = r.score;
    found.push_back(d);
  }
  std::vector<Detection> kept;
  for (int i : NonMaximumSuppression(found, nms_iou)) kept.push_back(found[i]);
  return kept;
}

std::vector<Detection> DetectCells(const FasterRcnn& model, const cv::Mat& image, double scale_mm_per_px,
                                   const FrcnnOptions& options) {
  if (options.working_scale_mm_per_px <= 0) return ToCells(model.Detect(image), options.min_score, options.nms_iou);
  detection::WindowedDetection how;
  how.resample_factor = detection::ResampleFactor(scale_mm_per_px, options.working_scale_mm_per_px);
  how.window_px = cv::Size(options.window_width_px, options.window_height_px);
  how.overlap_px = static_cast<int>(std::ceil(options.window_overlap_mm / options.working_scale_mm_per_px));
  how.nms_iou = options.nms_iou;
  how.area_when_shrinking = false;  // training resized bilinearly, as torchvision does
  return detection::DetectInWindows(image, how, [&](const cv::Mat& window) {
    return ToCells(model.Detect(window, /*torchvision_resize=*/false), options.min_score, options.nms_iou);
  });
}

StageInfo FrcnnDetector::Info() {
  return {.name = "detect_frcnn.onnx",
          .summary = "open cells by a torchvision Faster R-CNN (two ONNX graphs + C++ glue)",
          .yaml_example = "id: detect\n"
                          "stage: detect_frcnn.onnx\n"
                          "inputs: {tile: gantry/tile}\n"
                          "params: {model: cell_frcnn_r18.yaml, working_scale_mm_per_px: 0.19143, min_score: 0.05, nms_iou: 0.3}",
          .inputs = {kTile},
          .outputs = {kDetections}};
}

FrcnnDetector::FrcnnDetector(const Options& options, const StageContext& context)
    : options_(options), model_(std::make_shared<FasterRcnn>(ResolveModelPath(context, options.model))) {
  if (model_->settings().num_classes != 3)
    throw std::runtime_error("detect_frcnn: " + options.model + " has num_classes = " +
                             std::to_string(model_->settings().num_classes) +
                             "; a cell detector needs 3 (background, fully visible, partially occluded)");
}

void FrcnnDetector::Process(const Inputs& in, Outputs& out) {
  const Tile& tile = *in.Get(kTile);
  Detections d;
  d.key = tile.key();
  d.scale_mm_per_px = tile.scale_mm_per_px;
  d.cells = DetectCells(*model_, tile.image, tile.scale_mm_per_px, options_);
  out.Emit(kDetections, std::move(d));
}

}  // namespace combmap::detect_frcnn
