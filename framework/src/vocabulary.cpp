#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <numeric>
#include <optional>
#include <utility>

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

namespace {

// Greedy NMS over `order` (decreasing score): each box not yet suppressed is kept and suppresses
// the boxes `later(i, visit)` visits — boxes after position i that it may overlap — above the
// threshold.
template <class Later>
std::vector<int> Greedy(const std::vector<Detection>& detections, const std::vector<int>& order, double iou_threshold,
                        Later&& later) {
  std::vector<int> kept;
  std::vector<char> suppressed(detections.size(), 0);
  for (std::size_t i = 0; i < order.size(); ++i) {
    const int a = order[i];
    if (suppressed[a]) continue;
    kept.push_back(a);
    later(i, [&](int b) {
      if (!suppressed[b] && IoU(detections[a].box_px, detections[b].box_px) > iou_threshold) suppressed[b] = 1;
    });
  }
  return kept;
}

// Each kept box against every later one.
std::vector<int> SuppressAllPairs(const std::vector<Detection>& detections, const std::vector<int>& order,
                                  double iou_threshold) {
  return Greedy(detections, order, iou_threshold, [&](std::size_t i, auto&& visit) {
    for (std::size_t j = i + 1; j < order.size(); ++j) visit(order[j]);
  });
}

// The same, each kept box compared only with the boxes whose centres lie in its own or a
// neighbouring cell of a grid as coarse as the largest box: the only boxes it can overlap. Boxes
// that do not overlap have IoU 0 and never suppress each other at a threshold >= 0, so the result
// is SuppressAllPairs' (a tile's detector windows give hundreds of boxes: all pairs cost ~1 % of a
// scan's CPU, docs/performance.md). Empty when the grid does not apply (a box not finite or of
// negative size, a negative threshold, coordinates beyond the grid's range).
std::optional<std::vector<int>> SuppressNeighbours(const std::vector<Detection>& detections, const std::vector<int>& order,
                                                   double iou_threshold) {
  if (!(iou_threshold >= 0)) return std::nullopt;
  double cell_w = 0, cell_h = 0;
  for (const Detection& d : detections) {
    const cv::Rect2d& r = d.box_px;
    if (!std::isfinite(r.x) || !std::isfinite(r.y) || !std::isfinite(r.width) || !std::isfinite(r.height) ||
        r.width < 0 || r.height < 0)
      return std::nullopt;
    cell_w = std::max(cell_w, r.width);
    cell_h = std::max(cell_h, r.height);
  }
  if (!(cell_w > 0) || !(cell_h > 0)) return std::nullopt;
  constexpr double kMaxCell = 1e9;  // cell indices stay far inside std::int64_t
  using CellKey = std::pair<std::int64_t, std::int64_t>;
  std::vector<CellKey> cell_of(detections.size());
  std::map<CellKey, std::vector<int>> boxes_in;
  std::vector<std::size_t> rank(detections.size());
  for (std::size_t i = 0; i < order.size(); ++i) {
    const int a = order[i];
    const cv::Rect2d& r = detections[a].box_px;
    const double cx = std::floor((r.x + r.width / 2) / cell_w), cy = std::floor((r.y + r.height / 2) / cell_h);
    if (std::abs(cx) > kMaxCell || std::abs(cy) > kMaxCell) return std::nullopt;
    cell_of[a] = {static_cast<std::int64_t>(cx), static_cast<std::int64_t>(cy)};
    boxes_in[cell_of[a]].push_back(a);
    rank[a] = i;
  }
  return Greedy(detections, order, iou_threshold, [&](std::size_t i, auto&& visit) {
    const CellKey& home = cell_of[order[i]];
    for (std::int64_t dx = -1; dx <= 1; ++dx)
      for (std::int64_t dy = -1; dy <= 1; ++dy) {
        const auto cell = boxes_in.find({home.first + dx, home.second + dy});
        if (cell == boxes_in.end()) continue;
        for (int b : cell->second)
          if (rank[b] > i) visit(b);
      }
  });
}

}  // namespace

std::vector<int> NonMaximumSuppression(const std::vector<Detection>& detections, double iou_threshold) {
  std::vector<int> order(detections.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return detections[a].score > detections[b].score; });
  if (auto kept = SuppressNeighbours(detections, order, iou_threshold)) return *std::move(kept);
  return SuppressAllPairs(detections, order, iou_threshold);
}

float CosineDistance(const Descriptor& a, const Descriptor& b) {
  float dot = 0;
  for (int i = 0; i < kDescriptorSize; ++i) dot += a[i] * b[i];
  return 1.0f - dot;
}

}  // namespace combmap
