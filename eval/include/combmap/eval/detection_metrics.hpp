#pragma once
// Detection metrics as the thesis reports them (docs/method.md §4.1): per class, AP averaged over IoU
// thresholds 0.50:0.05:0.95 with COCO's 101-point interpolated precision, AP50, and precision /
// recall at IoU 0.5 for detections scoring at least 0.5. docs/metrics.md says how each is computed.
// Unlike COCO's default, there is no cap of 100 detections per image: a comb tile has hundreds.

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/types.hpp>

namespace combmap::eval {

struct GroundTruthBox {
  std::int64_t image_id = 0;
  int category_id = 0;
  cv::Rect2d box;
  double area_px2 = -1;   // the annotation's `area` (COCO mode's area ranges); -1: box width x height
  bool is_crowd = false;  // `iscrowd`: COCO mode ignores detections on it; the thesis's metrics do not
};

struct DetectedBox {
  std::int64_t image_id = 0;
  int category_id = 0;
  cv::Rect2d box;
  double score = 0;
};

struct ClassDetectionMetrics {
  int category_id = 0;
  std::string name;
  std::int64_t ground_truth = 0;  // boxes of this class
  std::int64_t detections = 0;
  std::optional<double> ap;    // mean over IoU 0.50:0.05:0.95, in [0, 1]; empty without ground truth
  std::optional<double> ap50;  // at IoU 0.5
  std::optional<double> ap75;
  double precision = 0;  // at IoU 0.5, score >= score_threshold
  double recall = 0;
  std::int64_t true_positives = 0, false_positives = 0, false_negatives = 0;
};

struct DetectionEvalOptions {
  double score_threshold = 0.5;  // for precision / recall
  double pr_iou = 0.5;
  bool class_agnostic = false;   // match regardless of category (every box becomes category 0)
};

// Average precision at one IoU threshold, COCO style (101 recall points, precision envelope).
double AveragePrecision(const std::vector<GroundTruthBox>& gt, const std::vector<DetectedBox>& dets, double iou);

std::vector<ClassDetectionMetrics> EvaluateDetections(const std::vector<GroundTruthBox>& gt,
                                                      const std::vector<DetectedBox>& detections,
                                                      const std::map<int, std::string>& categories,
                                                      const DetectionEvalOptions& options = {});

// COCO JSON: a ground-truth file (images, annotations, categories) and a results file (a list
// of {image_id or file_name, category_id, bbox, score}). Errors name the file and the entry.
struct CocoGroundTruth {
  std::map<std::int64_t, std::string> image_files;  // id -> file_name
  std::map<int, std::string> categories;
  std::vector<GroundTruthBox> boxes;
};
CocoGroundTruth ReadCocoGroundTruth(const std::string& path);
// The ground truth's id of an image file: its file_name exactly, else the one image whose
// file_name has the same last component. Throws naming the file when none or several match.
std::int64_t ImageIdOfFile(const CocoGroundTruth& gt, const std::string& file);
std::vector<DetectedBox> ReadCocoResults(const std::string& path, const CocoGroundTruth& gt);

// The thesis's Tab. 3/4 layout: one row per class, AP / AP50 / P / R in percent.
std::string FormatDetectionTable(const std::vector<ClassDetectionMetrics>& metrics, const std::string& title);

}  // namespace combmap::eval
