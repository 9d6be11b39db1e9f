#include "combmap/detection/windows.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>

#include <opencv2/imgproc.hpp>

namespace combmap::detection {
namespace {

constexpr double kEdgeMarginPx = 2;  // a box this close to an inner window edge is cut by it

// Start positions and window length along one axis.
std::pair<std::vector<int>, int> AxisWindows(int length, int window, int overlap_px) {
  if (length <= window) return {std::vector<int>{0}, length};
  const int n = static_cast<int>(std::ceil(static_cast<double>(length - overlap_px) / (window - overlap_px)));
  std::vector<int> starts;
  for (int k = 0; k < n; ++k) starts.push_back(static_cast<int>(std::lround(static_cast<double>(k) * (length - window) / (n - 1))));
  return {starts, window};
}

// Keeps the window's cells that no inner window edge cuts, in resampled pixels, clipped to the image.
void CollectWindowCells(const std::vector<Detection>& in_window, const Window& w, cv::Size resampled,
                        std::vector<Detection>& found) {
  const double x_lo = w.rect.x + (w.left_neighbour ? kEdgeMarginPx : -1e9);
  const double y_lo = w.rect.y + (w.top_neighbour ? kEdgeMarginPx : -1e9);
  const double x_hi = w.rect.br().x - (w.right_neighbour ? kEdgeMarginPx : -1e9);
  const double y_hi = w.rect.br().y - (w.bottom_neighbour ? kEdgeMarginPx : -1e9);
  const cv::Rect2d image_rect(0, 0, resampled.width, resampled.height);
  for (Detection d : in_window) {
    const cv::Rect2d box = cv::Rect2d(d.box_px.x + w.rect.x, d.box_px.y + w.rect.y, d.box_px.width, d.box_px.height) & image_rect;
    if (box.width <= 0 || box.height <= 0) continue;
    if (box.x < x_lo || box.y < y_lo || box.br().x > x_hi || box.br().y > y_hi) continue;
    d.box_px = box;
    found.push_back(d);
  }
}

// Resampled px -> tile px; a cell the image border cuts keeps its diameter as the larger box side
// and its centre one radius from the uncut edge.
Detection ToTilePixels(Detection d, double factor, cv::Size resampled) {
  const cv::Rect2d box = d.box_px;
  d.box_px = cv::Rect2d(box.x / factor, box.y / factor, box.width / factor, box.height / factor);
  d.radius_px = std::max(d.box_px.width, d.box_px.height) / 2;
  double ux = d.box_px.x + d.box_px.width / 2, uy = d.box_px.y + d.box_px.height / 2;
  if (d.box_px.width < d.box_px.height) {
    if (box.x <= 1) ux = d.box_px.br().x - d.radius_px;
    else if (box.br().x >= resampled.width - 1) ux = d.box_px.x + d.radius_px;
  }
  if (d.box_px.height < d.box_px.width) {
    if (box.y <= 1) uy = d.box_px.br().y - d.radius_px;
    else if (box.br().y >= resampled.height - 1) uy = d.box_px.y + d.radius_px;
  }
  d.centre_px = Eigen::Vector2d(ux, uy);
  return d;
}

// Two detections whose centres lie within half a cell radius are one cell (what NMS leaves of a
// cell the image border cuts: its clipped box barely overlaps the whole one, yet both centres land
// on the same cell once the cut centre is placed): the higher score stays. `cells` is in
// descending score order (NMS's output).
std::vector<Detection> DropCoincidentCells(std::vector<Detection> cells) {
  std::vector<Detection> kept;
  for (Detection& d : cells) {
    const bool coincident = std::any_of(kept.begin(), kept.end(), [&](const Detection& k) {
      return (k.centre_px - d.centre_px).norm() <= 0.5 * std::max(k.radius_px, d.radius_px);
    });
    if (!coincident) kept.push_back(std::move(d));
  }
  return kept;
}

}  // namespace

std::string CheckWindowOverlap(double window_overlap_mm, double working_scale_mm_per_px, cv::Size window_px) {
  const int half = std::min(window_px.width, window_px.height) / 2;
  if (working_scale_mm_per_px <= 0 || window_overlap_mm / working_scale_mm_per_px < half) return {};
  return fmt::format("window_overlap_mm = {} is {:.0f} px at working_scale_mm_per_px = {}: must be below half the smaller window side ({} px)",
                     window_overlap_mm, window_overlap_mm / working_scale_mm_per_px, working_scale_mm_per_px, half);
}

std::vector<Window> PlanWindows(cv::Size image, cv::Size window, int overlap_px) {
  const auto [xs, w] = AxisWindows(image.width, window.width, overlap_px);
  const auto [ys, h] = AxisWindows(image.height, window.height, overlap_px);
  std::vector<Window> windows;
  for (std::size_t j = 0; j < ys.size(); ++j) {
    for (std::size_t i = 0; i < xs.size(); ++i) {
      Window win;
      win.rect = cv::Rect(xs[i], ys[j], w, h);
      win.left_neighbour = i > 0;
      win.right_neighbour = i + 1 < xs.size();
      win.top_neighbour = j > 0;
      win.bottom_neighbour = j + 1 < ys.size();
      windows.push_back(win);
    }
  }
  return windows;
}

std::vector<Detection> DetectInWindows(const cv::Mat& image, const WindowedDetection& how, const WindowDetector& detect) {
  if (image.empty()) return {};
  if (!(how.resample_factor > 0)) throw std::invalid_argument("DetectInWindows: resample_factor must be > 0");
  if (how.overlap_px * 2 >= std::min(how.window_px.width, how.window_px.height))
    throw std::invalid_argument("DetectInWindows: overlap_px must be below half the smaller window side");
  cv::Mat resampled;
  const double f = how.resample_factor;
  if (std::abs(f - 1.0) > 1e-6)
    cv::resize(image, resampled, cv::Size(), f, f, f < 1 && how.area_when_shrinking ? cv::INTER_AREA : cv::INTER_LINEAR);
  else resampled = image;
  std::vector<Detection> found;
  for (const Window& w : PlanWindows(resampled.size(), how.window_px, how.overlap_px))
    CollectWindowCells(detect(resampled(w.rect)), w, resampled.size(), found);
  std::vector<Detection> kept;
  for (int i : NonMaximumSuppression(found, how.nms_iou)) kept.push_back(ToTilePixels(found[i], f, resampled.size()));
  return DropCoincidentCells(std::move(kept));
}

}  // namespace combmap::detection
