#pragma once
// An open cell found in a tile by a detector (docs/method.md §4.1). All detectors emit this after
// class-agnostic NMS at IoU 0.3.

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core/types.hpp>
#include <vector>

#include "combmap/message_key.hpp"
#include "combmap/observation_class.hpp"

namespace combmap {

// Which stage found a cell. map.update counts the detector's own finds apart from
// lattice.complete's proposals (Cell::detector_observations): a site the lattice predicts on
// unbuilt wax passes its image evidence on noise now and then, a real cell is found by the
// detector in most views (docs/map.md, "Confirming cells").
enum class DetectionSource : std::uint8_t {
  kDetector = 0,  // the detector fired there (also when lattice.complete lifted a weak score)
  kLattice = 1,   // proposed by lattice.complete's image evidence, nothing detected there
};

struct Detection {
  cv::Rect2d box_px;                // axis-aligned box in tile pixels
  Eigen::Vector2d centre_px{0, 0};  // cell centre in tile pixels
  double radius_px = 0;
  DetectionClass detection_class = DetectionClass::kFullyVisible;
  float score = 1.0f;
  DetectionSource source = DetectionSource::kDetector;
};

struct Detections {
  MessageKey key;
  double scale_mm_per_px = 0;  // of the tile the detections come from
  std::vector<Detection> cells;
};

// Intersection over union of two boxes.
double IoU(const cv::Rect2d& a, const cv::Rect2d& b);
// Greedy class-agnostic NMS: keeps the highest-scoring detections, returns kept indices in
// decreasing score order.
std::vector<int> NonMaximumSuppression(const std::vector<Detection>& detections, double iou_threshold);

}  // namespace combmap
