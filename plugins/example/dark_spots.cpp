#include "dark_spots.hpp"

#include <fmt/format.h>

#include <opencv2/imgproc.hpp>

namespace combmap::example {

bool DarkSpots::Options::IsValid(std::string* error) const {
  if (max_radius_mm <= min_radius_mm) {
    *error = fmt::format("max_radius_mm = {} must be greater than min_radius_mm = {}", max_radius_mm, min_radius_mm);
    return false;
  }
  return true;
}

StageInfo DarkSpots::Info() {
  return {.name = "example.dark_spots",
          .summary = "detects dark round spots by threshold and contours",
          .yaml_example = "id: spots\n"
                          "stage: example.dark_spots\n"
                          "inputs: {tile: source/tile}\n"
                          "params: {threshold: 100, min_radius_mm: 1.0, max_radius_mm: 4.0}",
          .inputs = {kTile},
          .outputs = {kDetections}};
}

DarkSpots::DarkSpots(const Options& options, const StageContext&) : options_(options) {}

void DarkSpots::Process(const Inputs& in, Outputs& out) {
  const Tile& tile = *in.Get(kTile);
  Detections detections;
  detections.key = tile.key();
  detections.scale_mm_per_px = tile.scale_mm_per_px;
  if (!tile.image.empty()) {
    cv::Mat dark;
    cv::threshold(tile.image, dark, options_.threshold, 255, cv::THRESH_BINARY_INV);
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(dark, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    for (const auto& c : contours) {
      const cv::Moments m = cv::moments(c);
      if (m.m00 <= 0) continue;
      const double radius_px = std::sqrt(m.m00 / CV_PI);
      const double radius_mm = radius_px * tile.scale_mm_per_px;
      if (radius_mm < options_.min_radius_mm || radius_mm > options_.max_radius_mm) continue;
      Detection d;
      d.centre_px = {m.m10 / m.m00, m.m01 / m.m00};
      d.radius_px = radius_px;
      d.box_px = cv::Rect2d(d.centre_px.x() - radius_px, d.centre_px.y() - radius_px, 2 * radius_px, 2 * radius_px);
      // A spot cut by the image border is a partially visible cell.
      const cv::Rect bounds = cv::boundingRect(c);
      const bool at_border = bounds.x <= 0 || bounds.y <= 0 || bounds.br().x >= tile.image.cols ||
                             bounds.br().y >= tile.image.rows;
      d.detection_class = at_border ? DetectionClass::kPartiallyOccluded : DetectionClass::kFullyVisible;
      d.score = 1.0f;
      detections.cells.push_back(d);
    }
    // Contour order depends on the image only; sort for a stable, readable order.
    std::sort(detections.cells.begin(), detections.cells.end(), [](const Detection& a, const Detection& b) {
      return std::pair(a.centre_px.y(), a.centre_px.x()) < std::pair(b.centre_px.y(), b.centre_px.x());
    });
  }
  out.Emit(kDetections, std::move(detections));
}

}  // namespace combmap::example
