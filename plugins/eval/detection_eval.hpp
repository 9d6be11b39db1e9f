#pragma once
// eval.detection — scores a detector against the simulator's ground truth over a whole run
// (docs/method.md §4.1 metrics: AP@[.50:.05:.95], AP50, P and R at IoU 0.5 and score 0.5, per class).
// Ground truth per tile: open cells that are fully visible (class fully_visible) or partially
// occluded by a bee or the image border (class partially_occluded); capped cells and cells hidden
// by a bee are not targets. Reports the figures as metrics (for `combmap compare`) and writes
// detection_metrics.txt (the thesis's Tab. 3/4 layout) and detection_metrics.json.
//
//   - id: score
//     stage: eval.detection
//     inputs: {tile: gantry/tile, detections: detect/detections}

#include <mutex>
#include <vector>

#include "combmap/eval/detection_metrics.hpp"
#include "combmap/stage.hpp"

namespace combmap::eval_stages {

// The COCO-style ground truth of one simulated tile (image_id given by the caller): every cell in
// view, or only the open ones (`open_only`, the thesis's targets).
std::vector<eval::GroundTruthBox> GroundTruthBoxes(const Tile& tile, std::int64_t image_id, bool open_only = false);
std::vector<eval::DetectedBox> DetectedBoxes(const Detections& detections, std::int64_t image_id);

class DetectionEval final : public Stage {
 public:
  struct Options {
    double score_threshold = 0.5;
    std::string file_prefix = "detection_metrics";
    std::string cells = "all";
    template <class V> void VisitParams(V&& v) {
      v("cells", cells, Param().OneOf({"all", "open"}).Doc("the cells a detector must find: all in view (open and capped) or open only"));
      v("score_threshold", score_threshold, Param().Min(0).Max(1).Doc("detections below it do not count for P and R"));
      v("file_prefix", file_prefix, Param().Doc("name of the .txt and .json files in the output directory"));
    }
  };
  static constexpr Input<Tile> kTile{"tile", "the tile, with its ground truth"};
  static constexpr Input<Detections> kDetections{"detections", "what the detector found in it"};
  static StageInfo Info();

  DetectionEval(const Options& options, const StageContext& context);
  void Process(const Inputs& in, Outputs& out) override;
  void EndOfStream(Outputs& out) override;

 private:
  Options options_;
  StageContext context_;
  std::mutex mutex_;
  std::int64_t next_image_ = 0;
  std::vector<eval::GroundTruthBox> ground_truth_;
  std::vector<eval::DetectedBox> detections_;
};

}  // namespace combmap::eval_stages
