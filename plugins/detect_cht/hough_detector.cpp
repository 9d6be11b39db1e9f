#include "hough_detector.hpp"

#include <fmt/format.h>

#include <opencv2/imgproc.hpp>

namespace combmap::detect_cht {

bool HoughOptions::IsValid(std::string* error) const {
  if (max_radius_mm <= min_radius_mm) {
    *error = fmt::format("max_radius_mm = {} must be greater than min_radius_mm = {}", max_radius_mm, min_radius_mm);
    return false;
  }
  return true;
}

std::vector<Detection> DetectCells(const cv::Mat& image, double scale_mm_per_px, const HoughOptions& o) {
  if (image.empty()) return {};
  if (image.type() != CV_8UC1) throw std::invalid_argument("detect_cht: expected an 8-bit grayscale image");
  const double factor = scale_mm_per_px / o.working_scale_mm_per_px;  // tile px -> working px
  cv::Mat work;
  if (std::abs(factor - 1.0) > 1e-6) {
    cv::resize(image, work, cv::Size(), factor, factor, factor < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  } else {
    work = image;
  }
  const auto px = [&](double mm) { return mm / o.working_scale_mm_per_px; };
  cv::Mat contrast;
  if (o.contrast == "clahe") {
    const int tiles = std::max(1, static_cast<int>(std::round(work.cols / px(o.clahe_tile_mm))));
    cv::createCLAHE(o.clahe_clip_limit, cv::Size(tiles, std::max(1, tiles * work.rows / work.cols)))->apply(work, contrast);
  } else if (o.contrast == "equalize") {
    cv::equalizeHist(work, contrast);
  } else {
    contrast = work;
  }
  cv::Mat smooth;
  if (o.denoise == "bilateral") {
    cv::bilateralFilter(contrast, smooth, std::max(1, static_cast<int>(std::round(px(o.bilateral_diameter_mm)))),
                        o.bilateral_sigma_color, px(o.bilateral_diameter_mm) / 2);
  } else if (o.denoise == "gaussian") {
    cv::GaussianBlur(contrast, smooth, cv::Size(), px(o.gaussian_sigma_mm));
  } else {
    smooth = contrast;
  }
  std::vector<cv::Vec4f> circles;
  cv::HoughCircles(smooth, circles, cv::HOUGH_GRADIENT, 1, px(o.min_distance_mm), o.canny_threshold,
                   o.accumulator_threshold, static_cast<int>(std::floor(px(o.min_radius_mm))),
                   static_cast<int>(std::ceil(px(o.max_radius_mm))));
  std::vector<Detection> found;
  found.reserve(circles.size());
  for (const auto& c : circles) {
    Detection d;
    d.centre_px = Eigen::Vector2d(c[0], c[1]) / factor;
    d.radius_px = c[2] / factor;
    d.box_px = cv::Rect2d(d.centre_px.x() - d.radius_px, d.centre_px.y() - d.radius_px, 2 * d.radius_px, 2 * d.radius_px);
    d.detection_class = DetectionClass::kFullyVisible;
    // The transform has no confidence: like the thesis, every circle counts as a detection at the
    // usual 0.5 threshold (score >= 0.5); the share of the circumference whose edge points voted
    // for it orders them for AP.
    d.score = static_cast<float>(0.5 + 0.5 * std::clamp(c[3] / (2 * CV_PI * c[2]), 0.0, 1.0));
    found.push_back(d);
  }
  std::vector<Detection> kept;
  for (int i : NonMaximumSuppression(found, o.nms_iou)) kept.push_back(found[i]);
  return kept;
}

StageInfo HoughDetector::Info() {
  return {.name = "detect_cht.hough",
          .summary = "open cells by the circular Hough transform (parameters in mm)",
          .yaml_example = "id: detect\n"
                          "stage: detect_cht.hough\n"
                          "inputs: {tile: gantry/tile}\n"
                          "concurrency: 2\n"
                          "params: {contrast: clahe, denoise: bilateral, min_radius_mm: 2.0, max_radius_mm: 3.0}",
          .inputs = {kTile},
          .outputs = {kDetections}};
}

HoughDetector::HoughDetector(const Options& options, const StageContext&) : options_(options) {}

void HoughDetector::Process(const Inputs& in, Outputs& out) {
  const Tile& tile = *in.Get(kTile);
  Detections d;
  d.key = tile.key();
  d.scale_mm_per_px = tile.scale_mm_per_px;
  d.cells = DetectCells(tile.image, tile.scale_mm_per_px, options_);
  out.Emit(kDetections, std::move(d));
}

}  // namespace combmap::detect_cht
