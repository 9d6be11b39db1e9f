#include "yolo_detector.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "combmap/detection/windows.hpp"
#include "combmap/model_path.hpp"
#include "combmap/model_sidecar.hpp"
#include "combmap/tile.hpp"

namespace combmap::detect_yolo {

namespace {
constexpr int kStride = 32;         // the coarsest YOLOv5 head: inputs are multiples of it
constexpr double kLetterboxGrey = 114;
// With a sidecar beside the model, the stage's input size and class count must be the export's.
void CheckAgainstSidecar(const std::filesystem::path& model, const YoloOptions& o) {
  const auto file = SidecarPath(model);
  if (!std::filesystem::exists(file)) return;
  const auto s = LoadModelSidecar<YoloSidecar>(file, "detect_yolo: the model's sidecar", "training/yolo/train.py");
  if (s.input_width_px != o.input_width_px || s.input_height_px != o.input_height_px)
    throw std::runtime_error(fmt::format("detect_yolo: '{}' was exported at {}x{} ({}); the stage has input_width_px = {}, "
                                         "input_height_px = {}: set them to the export's",
                                         model.string(), s.input_width_px, s.input_height_px, file.string(),
                                         o.input_width_px, o.input_height_px));
  if (static_cast<int>(s.classes.size()) != o.num_classes)
    throw std::runtime_error(fmt::format("detect_yolo: '{}' has {} classes ({}), the stage num_classes = {}", model.string(),
                                         s.classes.size(), file.string(), o.num_classes));
}

}  // namespace

bool YoloOptions::IsValid(std::string* error) const {
  if (input_width_px % kStride != 0 || input_height_px % kStride != 0) {
    *error = fmt::format("input_width_px = {} and input_height_px = {} must be multiples of {} (YOLOv5's largest stride)",
                         input_width_px, input_height_px, kStride);
    return false;
  }
  *error = detection::CheckWindowOverlap(window_overlap_mm, working_scale_mm_per_px, cv::Size(input_width_px, input_height_px));
  return error->empty();
}

namespace {

// The output in YOLOv5 export layout, [1, N, 5 + nc], as N rows; throws naming the model if not.
cv::Mat ExportOutput(cv::dnn::Net& net, const cv::Mat& blob, const std::string& model, const YoloOptions& o) {
  std::vector<cv::Mat> outs;
  try {
    net.setInput(blob);
    net.forward(outs, net.getUnconnectedOutLayersNames());
  } catch (const cv::Exception& e) {
    throw std::runtime_error(fmt::format(
        "detect_yolo: '{}' failed on a 1x3x{}x{} input (is input_width_px/input_height_px the size it was exported at?): {}",
        model, o.input_height_px, o.input_width_px, e.what()));
  }
  std::string shapes;
  for (const auto& m : outs) {
    std::vector<std::string> dims;
    for (int d = 0; d < m.dims; ++d) dims.push_back(std::to_string(m.size[d]));
    shapes += fmt::format("{}[{}]", shapes.empty() ? "" : ", ", fmt::join(dims, ", "));
    if (m.dims != 3 || m.size[0] != 1) continue;
    if (m.size[2] < 6) continue;
    if (m.size[2] != 5 + o.num_classes) {
      throw std::runtime_error(fmt::format("detect_yolo: '{}' has {} classes (output rows of {} = 5 + nc), num_classes = {} expected",
                                           model, m.size[2] - 5, m.size[2], o.num_classes));
    }
    return m.reshape(1, {m.size[1], m.size[2]});  // shares (and keeps alive) the forward's buffer
  }
  throw std::runtime_error(fmt::format(
      "detect_yolo: '{}' outputs {}, not the YOLOv5 export layout [1, N, 5 + nc] (nc = {}): export with ultralytics' export.py",
      model, shapes, o.num_classes));
}

}  // namespace

YoloCellDetector::YoloCellDetector(const std::filesystem::path& model_file, const YoloOptions& options)
    : model_file_(model_file), options_(options), nets_(std::make_unique<OnnxNetPool>(model_file, "detect_yolo")) {
  CheckAgainstSidecar(model_file_, options_);
  // Load and run once now, so a wrong model fails when the pipeline is built, not on a tile.
  auto net = nets_->Borrow();
  const cv::Mat blob(std::vector<int>{1, 3, options_.input_height_px, options_.input_width_px}, CV_32F, cv::Scalar(0.5));
  const cv::Mat rows = ExportOutput(*net, blob, model_file_.string(), options_);
  // Three anchors at strides 8, 16, 32 (or 8..64 for a P6 model): N says the size it was made for.
  const auto cells = [&](std::initializer_list<int> strides) {
    int n = 0;
    for (int s : strides) n += 3 * (options_.input_height_px / s) * (options_.input_width_px / s);
    return n;
  };
  if (rows.rows != cells({8, 16, 32}) && rows.rows != cells({8, 16, 32, 64})) {
    throw std::runtime_error(fmt::format(
        "detect_yolo: '{}' gives N = {} rows, which matches no 3-anchor YOLOv5 head at {}x{}: set input_width_px and "
        "input_height_px to the size it was exported at (--imgsz H W)",
        model_file_.string(), rows.rows, options_.input_width_px, options_.input_height_px));
  }
}

YoloCellDetector::~YoloCellDetector() = default;

double YoloCellDetector::ResampleFactor(cv::Size image, double scale_mm_per_px) const {
  if (options_.working_scale_mm_per_px > 0) return detection::ResampleFactor(scale_mm_per_px, options_.working_scale_mm_per_px);
  return std::min(static_cast<double>(options_.input_width_px) / image.width,
                  static_cast<double>(options_.input_height_px) / image.height);
}

std::vector<Detection> YoloCellDetector::DetectWindow(cv::dnn::Net& net, const cv::Mat& window) const {
  const YoloOptions& o = options_;
  // Letterboxed into the middle of the input, as ultralytics does.
  const cv::Point offset((o.input_width_px - window.cols) / 2, (o.input_height_px - window.rows) / 2);
  cv::Mat input(o.input_height_px, o.input_width_px, CV_8UC1, cv::Scalar(kLetterboxGrey));
  window.copyTo(input(cv::Rect(offset, window.size())));
  cv::Mat rgb;
  cv::cvtColor(input, rgb, cv::COLOR_GRAY2BGR);  // grey in all three channels: RGB = BGR
  const cv::Mat blob = cv::dnn::blobFromImage(rgb, 1.0 / 255.0);
  const cv::Mat rows = ExportOutput(net, blob, model_file_.string(), o);
  std::vector<Detection> found;
  for (int r = 0; r < rows.rows; ++r) {
    const float* p = rows.ptr<float>(r);
    if (p[4] < o.confidence_threshold) continue;  // score <= objectness
    const float* best = std::max_element(p + 5, p + 5 + o.num_classes);
    const float score = p[4] * *best;
    if (score < o.confidence_threshold) continue;
    Detection d;
    d.box_px = cv::Rect2d(p[0] - p[2] / 2 - offset.x, p[1] - p[3] / 2 - offset.y, p[2], p[3]);  // window px
    d.score = score;
    d.detection_class = best - (p + 5) == 0 ? DetectionClass::kFullyVisible : DetectionClass::kPartiallyOccluded;
    found.push_back(d);
  }
  return found;
}

std::vector<Detection> YoloCellDetector::Detect(const cv::Mat& image, double scale_mm_per_px) const {
  if (image.empty()) return {};
  if (image.type() != CV_8UC1) throw std::invalid_argument("detect_yolo: expected an 8-bit grayscale image");
  detection::WindowedDetection how;
  how.resample_factor = ResampleFactor(image.size(), scale_mm_per_px);
  how.window_px = cv::Size(options_.input_width_px, options_.input_height_px);
  how.overlap_px = options_.working_scale_mm_per_px > 0
                       ? static_cast<int>(std::ceil(options_.window_overlap_mm / options_.working_scale_mm_per_px))
                       : 0;
  how.nms_iou = options_.nms_iou;
  auto net = nets_->Borrow();
  return detection::DetectInWindows(image, how, [&](const cv::Mat& window) { return DetectWindow(*net, window); });
}

StageInfo YoloDetector::Info() {
  return {.name = "detect_yolo.onnx",
          .summary = "open cells by a YOLOv5-style ONNX model (OpenCV DNN), fully visible or partially occluded",
          .yaml_example = "id: detect\n"
                          "stage: detect_yolo.onnx\n"
                          "inputs: {tile: gantry/tile}\n"
                          "params: {model: cell_yolo.onnx, input_width_px: 768, input_height_px: 448,\n"
                          "         working_scale_mm_per_px: 0.1675, confidence_threshold: 0.1}",
          .inputs = {kTile},
          .outputs = {kDetections}};
}

YoloDetector::YoloDetector(const Options& options, const StageContext& context)
    : detector_(ResolveModelPath(context, options.model), options) {}

void YoloDetector::Process(const Inputs& in, Outputs& out) {
  const Tile& tile = *in.Get(kTile);
  Detections d;
  d.key = tile.key();
  d.scale_mm_per_px = tile.scale_mm_per_px;
  d.cells = detector_.Detect(tile.image, tile.scale_mm_per_px);
  out.Emit(kDetections, std::move(d));
}

}  // namespace combmap::detect_yolo
