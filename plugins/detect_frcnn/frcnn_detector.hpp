#pragma once
// detect_frcnn.onnx — open cells by torchvision's Faster R-CNN with FPN (ResNet-18 or -50
// backbone), run as two ONNX graphs by OpenCV DNN with the rest in C++ (frcnn_model.hpp;
// docs/method.md §4.1). `model` names the settings YAML that training/frcnn/export.py writes next to
// the two graphs; the resize, anchors, thresholds and top-k come from it. Label 1 is "fully
// visible", 2 "partially occluded"; class-agnostic NMS at `nms_iou` follows, as for every
// detector. Like detect_yolo, the tile is resampled from its own pixel size to
// `working_scale_mm_per_px` (the pixel size the model was trained at) and cut into overlapping
// windows of `window_width_px` x `window_height_px`, so a tile at any scale and of any size
// shows the model cells of the size it knows; working_scale_mm_per_px = 0 instead lets
// torchvision's min_size/max_size resize set the scale (a 1920 x 1080 tile at 67 um/px only).
//
//   - id: detect
//     stage: detect_frcnn.onnx
//     inputs: {tile: gantry/tile}
//     params: {model: cell_frcnn_r18.yaml, working_scale_mm_per_px: 0.19143, min_score: 0.05, nms_iou: 0.3}

#include <memory>
#include <string>
#include <vector>

#include "combmap/detection.hpp"
#include "combmap/stage.hpp"
#include "frcnn_model.hpp"

namespace combmap::detect_frcnn {

struct FrcnnOptions {
  std::string model = "cell_frcnn_r18.yaml";
  // The shipped model's: 1920 x 1080 tiles at 67 um/px resized by 0.35 (min_size 378) in training.
  double working_scale_mm_per_px = 0.067 / 0.35;
  int window_width_px = 672;
  int window_height_px = 384;
  double window_overlap_mm = 8;  // > one cell diameter: every cell is whole in some window
  double min_score = 0.05;
  double nms_iou = 0.3;
  template <class V> void VisitParams(V&& v) {
    v("model", model, Param().Doc("settings YAML of the two graphs (export.py); relative paths: pipeline dir, $COMBMAP_MODEL_PATH, models/"));
    v("working_scale_mm_per_px", working_scale_mm_per_px,
      Param().Unit("mm/px").Min(0).Max(10).Doc("pixel size the tile is resampled to (the model's training scale); 0 = torchvision's min_size/max_size resize"));
    v("window_width_px", window_width_px, Param().Unit("px").Min(64).Max(8192).Doc("window width at the working scale"));
    v("window_height_px", window_height_px, Param().Unit("px").Min(64).Max(8192).Doc("window height at the working scale"));
    v("window_overlap_mm", window_overlap_mm,
      Param().Unit("mm").Min(0).Max(1000).Doc("overlap of neighbouring windows on the comb (keep above one cell diameter)"));
    v("min_score", min_score, Param().Min(0).Max(1).Doc("detections scoring below this are dropped (after the model's own box_score_thresh)"));
    v("nms_iou", nms_iou, Param().Min(0).Max(1).Doc("class-agnostic NMS overlap"));
  }
  bool IsValid(std::string* error) const;
};

// The cells of a tile of `scale_mm_per_px` (the stage's work, usable without a pipeline).
std::vector<Detection> DetectCells(const FasterRcnn& model, const cv::Mat& image, double scale_mm_per_px,
                                   const FrcnnOptions& options);

// torchvision's detections -> cells after class-agnostic NMS (centre = box centre, radius = half
// the longer side, as a border-cut cell keeps its full extent along the uncut axis).
std::vector<Detection> ToCells(const std::vector<RawDetection>& raw, double min_score, double nms_iou);

class FrcnnDetector final : public Stage {
 public:
  using Options = FrcnnOptions;
  static constexpr Input<Tile> kTile{"tile", "the tile to search"};
  static constexpr Output<Detections> kDetections{"detections", "open cells, fully visible or partially occluded"};
  static StageInfo Info();

  FrcnnDetector(const Options& options, const StageContext& context);
  void Process(const Inputs& in, Outputs& out) override;

 private:
  Options options_;
  std::shared_ptr<const FasterRcnn> model_;
};

}  // namespace combmap::detect_frcnn
