#include <algorithm>
#include <numeric>

#include "combmap/cell_observation.hpp"
#include "combmap/detection.hpp"
#include "combmap/ground_truth.hpp"
#include "combmap/message_key.hpp"
#include "combmap/observation_class.hpp"

namespace combmap {

std::optional<ObservationClass> ParseObservationClass(std::string_view name) {
  for (int i = 0; i < kNumObservationClasses; ++i) {
    if (kObservationClassNames[i] == name) return static_cast<ObservationClass>(i);
  }
  return std::nullopt;
}

ObservationClass ObservationOf(TrueCellContent c) {
  switch (c) {
    case TrueCellContent::kEgg: return ObservationClass::kEgg;
    case TrueCellContent::kWorkerLarva:
    case TrueCellContent::kDroneLarva: return ObservationClass::kLarva;
    case TrueCellContent::kWorkerCapped:
    case TrueCellContent::kDroneCapped: return ObservationClass::kCappedBrood;
    case TrueCellContent::kPollen: return ObservationClass::kPollen;
    case TrueCellContent::kNectar: return ObservationClass::kNectar;
    case TrueCellContent::kHoney: return ObservationClass::kHoney;
    case TrueCellContent::kEmpty: break;
  }
  return ObservationClass::kOther;
}

std::string MessageKey::ToString() const {
  if (IsWholeScan()) return "scan " + std::to_string(scan) + " (whole scan)";
  return "scan " + std::to_string(scan) + " tile " + std::to_string(tile);
}

double IoU(const cv::Rect2d& a, const cv::Rect2d& b) {
  const double inter = (a & b).area();
  const double uni = a.area() + b.area() - inter;
  return uni > 0 ? inter / uni : 0.0;
}

std::vector<int> NonMaximumSuppression(const std::vector<Detection>& detections, double iou_threshold) {
  std::vector<int> order(detections.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return detections[a].score > detections[b].score; });
  std::vector<int> kept;
  std::vector<char> suppressed(detections.size(), 0);
  for (std::size_t i = 0; i < order.size(); ++i) {
    const int a = order[i];
    if (suppressed[a]) continue;
    kept.push_back(a);
    for (std::size_t j = i + 1; j < order.size(); ++j) {
      const int b = order[j];
      if (!suppressed[b] && IoU(detections[a].box_px, detections[b].box_px) > iou_threshold) suppressed[b] = 1;
    }
  }
  return kept;
}

float CosineDistance(const Descriptor& a, const Descriptor& b) {
  float dot = 0;
  for (int i = 0; i < kDescriptorSize; ++i) dot += a[i] * b[i];
  return 1.0f - dot;
}

}  // namespace combmap
