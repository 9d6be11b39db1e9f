#pragma once
// Bounding-box evaluation as pycocotools' COCOeval (iouType "bbox") computes it, so that numbers
// compare with any COCO tool: detections capped per image (maxDets), area ranges (all, small,
// medium, large, on the annotations' `area`), crowd annotations (`iscrowd`: a detection on one is
// neither a hit nor a false positive), and its exact thresholds — IoU numpy.linspace(.5, .95, 10),
// recall numpy.linspace(0, 1, 101). docs/coco.md says how each figure is computed.

#include <cstdint>
#include <string>
#include <vector>

#include "combmap/eval/detection_metrics.hpp"

namespace combmap::eval {

// numpy.linspace(start, stop, num) element by element: i * step + start, the last one = stop.
std::vector<double> NumpyLinspace(double start, double stop, int num);
const std::vector<double>& CocoIouThresholds();     // 0.50, 0.55, ..., 0.95 (10)
const std::vector<double>& CocoRecallThresholds();  // 0.00, 0.01, ..., 1.00 (101)

struct CocoAreaRange {
  std::string name;
  double min_area_px2 = 0, max_area_px2 = 0;  // inclusive: outside means ignored
};
const std::vector<CocoAreaRange>& CocoAreaRanges();  // all, small (< 32²), medium (32²..96²), large

struct CocoEvalOptions {
  std::vector<int> max_dets = {1, 10, 100};  // ascending; the last one caps every AP figure
  // Throws std::invalid_argument naming the field and the bound.
  void Validate() const;
};

struct CocoCategoryStats {
  int category_id = 0;
  std::string name;
  std::int64_t ground_truth = 0, detections = 0;
  double ap = -1, ap50 = -1, ap75 = -1, ar = -1;  // -1: no non-crowd ground truth (as COCOeval)
};

struct CocoEvalResult {
  // COCOeval.summarize()'s twelve figures, in its order: AP, AP50, AP75, AP_small, AP_medium,
  // AP_large, AR@maxDets[0..2], AR_small, AR_medium, AR_large (AP and AR by area at maxDets[2]).
  std::vector<std::pair<std::string, double>> stats;
  std::vector<CocoCategoryStats> categories;
  // COCOeval.accumulate()'s arrays, row major: precision [T][R][K][A][M], recall [T][K][A][M],
  // -1 where a category has no non-crowd ground truth in that area range.
  std::vector<double> precision, recall;
  int T = 0, R = 0, K = 0, A = 0, M = 0;
};

CocoEvalResult EvaluateCoco(const CocoGroundTruth& gt, const std::vector<DetectedBox>& detections,
                            const CocoEvalOptions& options = {});

// The summary as pycocotools prints it (one line per figure), then AP per category.
std::string FormatCocoSummary(const CocoEvalResult& result, const CocoEvalOptions& options);

}  // namespace combmap::eval
