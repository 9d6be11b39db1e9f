#pragma once
// detect_yolo.onnx — open cells by a YOLOv5-style network run with OpenCV DNN (docs/method.md §4.1).
// The model is an ONNX file in the layout ultralytics' YOLOv5 export writes: input
// [1, 3, H, W] (RGB / 255, letterboxed with grey 114), output [1, N, 5 + nc] with rows
// (cx, cy, w, h in input pixels, objectness, nc class scores), class score = objectness x class
// probability; nc = 2 (fully visible, partially occluded). The shipped models/cell_yolo.onnx is
// one; a genuine YOLOv5 export loads the same way (docs/detectors.md has the export command).
//
// The tile is resampled to `working_scale_mm_per_px` (the pixel size the model was trained at),
// then cut into overlapping windows of the input size when it is larger than the input, or
// letterboxed into it when smaller; detections cut by an inner window edge are dropped (the
// neighbouring window sees the whole cell) and class-agnostic NMS at `nms_iou` merges the
// windows. working_scale_mm_per_px = 0 instead fits the whole tile into one input.
//
//   - id: detect
//     stage: detect_yolo.onnx
//     inputs: {tile: gantry/tile}
//     params: {model: cell_yolo.onnx, input_width_px: 768, input_height_px: 448,
//              working_scale_mm_per_px: 0.1675, confidence_threshold: 0.1}

#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <opencv2/dnn.hpp>

#include "combmap/detection.hpp"
#include "combmap/onnx_net_pool.hpp"
#include "combmap/stage.hpp"

namespace combmap::detect_yolo {

struct YoloOptions {
  std::string model = "cell_yolo.onnx";
  int input_width_px = 768;
  int input_height_px = 448;
  double working_scale_mm_per_px = 0.1675;  // 67 um/px tiles downscaled by 0.4: cells ~32 px
  double window_overlap_mm = 8;             // > one cell (5.4 mm): every cell is whole in some window
  double confidence_threshold = 0.1;
  double nms_iou = 0.3;
  int num_classes = 2;
  template <class V> void VisitParams(V&& v) {
    v("model", model, Param().Doc("ONNX file in YOLOv5 export layout; relative paths: pipeline dir, $COMBMAP_MODEL_PATH, models/"));
    v("input_width_px", input_width_px, Param().Unit("px").Min(32).Max(8192).Doc("network input width (the export's, a multiple of 32)"));
    v("input_height_px", input_height_px, Param().Unit("px").Min(32).Max(8192).Doc("network input height (the export's, a multiple of 32)"));
    v("working_scale_mm_per_px", working_scale_mm_per_px,
      Param().Unit("mm/px").Min(0).Max(10).Doc("pixel size the tile is resampled to before windowing; 0 = fit the whole tile into the input"));
    v("window_overlap_mm", window_overlap_mm,
      Param().Unit("mm").Min(0).Max(1000).Doc("overlap of neighbouring windows on the comb (keep above one cell diameter)"));
    v("confidence_threshold", confidence_threshold, Param().Min(0).Max(1).Doc("detections below this score (objectness x class) are dropped"));
    v("nms_iou", nms_iou, Param().Min(0).Max(1).Doc("class-agnostic NMS overlap"));
    v("num_classes", num_classes, Param().Min(1).Max(1000).Doc("classes the model must have (fully visible, partially occluded)"));
  }
  bool IsValid(std::string* error) const;
};

// The model's sidecar (`<model stem>.yaml`, combmap/model_sidecar.hpp), written by
// training/yolo/train.py: the input size the model was exported at and its classes. A model
// without one (an export from before it existed, ultralytics' own) runs on the stage's
// parameters alone; with one, the parameters must agree with it.
struct YoloSidecar {
  std::string format = "combmap_yolo_v1";
  int input_width_px = 768;
  int input_height_px = 448;
  std::vector<std::string> classes;
  template <class V> void VisitParams(V&& v) {
    v("format", format, Param().OneOf({"combmap_yolo_v1"}).Doc("sidecar schema and version"));
    v("input_width_px", input_width_px, Param().Unit("px").Min(32).Max(8192).Doc("input width the model was exported at"));
    v("input_height_px", input_height_px, Param().Unit("px").Min(32).Max(8192).Doc("input height the model was exported at"));
    v("classes", classes, Param().Doc("the class order of the model's scores"));
  }
};

// The detector without a pipeline (combmap detect goes through the stage; benchmarks use this).
// Thread-safe: concurrent calls each take a network of their own from a pool.
class YoloCellDetector {
 public:
  // Throws std::runtime_error naming the file if it cannot be read or its output is not
  // [1, N, 5 + num_classes].
  YoloCellDetector(const std::filesystem::path& model_file, const YoloOptions& options);
  ~YoloCellDetector();
  std::vector<Detection> Detect(const cv::Mat& image, double scale_mm_per_px) const;
  // Tile px -> resampled px.
  double ResampleFactor(cv::Size image, double scale_mm_per_px) const;
  const YoloOptions& options() const { return options_; }

 private:
  // Cells of one window of the resampled tile, in that window's pixels.
  std::vector<Detection> DetectWindow(cv::dnn::Net& net, const cv::Mat& window) const;
  std::filesystem::path model_file_;
  YoloOptions options_;
  std::unique_ptr<OnnxNetPool> nets_;  // one network per concurrent caller
};

class YoloDetector final : public Stage {
 public:
  using Options = YoloOptions;
  static constexpr Input<Tile> kTile{"tile", "the tile to search"};
  static constexpr Output<Detections> kDetections{"detections", "open cells, fully visible or partially occluded"};
  static StageInfo Info();

  YoloDetector(const Options& options, const StageContext& context);
  void Process(const Inputs& in, Outputs& out) override;

 private:
  YoloCellDetector detector_;
};

}  // namespace combmap::detect_yolo
