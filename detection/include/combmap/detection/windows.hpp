#pragma once
// Running a cell detector at its own working scale on a tile of any pixel size and extent
// (docs/detectors.md): the tile is resampled so that a cell has the size in pixels the model was
// trained at, cut into windows of the model's input size that overlap by more than one cell, each
// window's cells are mapped back to tile pixels, cells cut by an inner window edge are dropped
// (the neighbouring window sees them whole) and class-agnostic NMS merges the windows.
// detect_yolo and detect_frcnn both run through here, so a tile's scale means the same to both.

#include <functional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "combmap/detection.hpp"

namespace combmap::detection {

// One window of the resampled image, and which of its sides face a neighbouring window.
struct Window {
  cv::Rect rect;
  bool left_neighbour = false, top_neighbour = false, right_neighbour = false, bottom_neighbour = false;
};

// Windows of at most `window` size covering `image`, neighbours overlapping by at least
// `overlap_px`, spread evenly with the last one flush with the far edge; an image smaller than
// the window along an axis gets one window of its own length along that axis.
std::vector<Window> PlanWindows(cv::Size image, cv::Size window, int overlap_px);

struct WindowedDetection {
  double resample_factor = 1;  // tile px -> resampled px (working scale)
  cv::Size window_px{768, 448};
  int overlap_px = 0;          // at the working scale
  double nms_iou = 0.3;
  // Area interpolation when shrinking (YOLO's training data); false: bilinear, as torchvision
  // resizes (Faster R-CNN's training data). Resample the way the model's training images were.
  bool area_when_shrinking = true;
};

// The model on one window image (a view of the resampled tile): cells in that window's pixels.
using WindowDetector = std::function<std::vector<Detection>(const cv::Mat& window_image)>;

// Resamples `image` by `resample_factor`, runs `detect` on
// every window, drops cells whose box comes within 2 px of an inner window edge, clips boxes to
// the image, maps them back to tile pixels, places a border-cut cell's centre one radius from its
// uncut edge (its larger box side is still the diameter) and merges by class-agnostic NMS.
std::vector<Detection> DetectInWindows(const cv::Mat& image, const WindowedDetection& how, const WindowDetector& detect);

// The options check both learned detectors make: an overlap of `window_overlap_mm` at the working
// scale must stay below half the smaller window side; empty when it does, else the message.
std::string CheckWindowOverlap(double window_overlap_mm, double working_scale_mm_per_px, cv::Size window_px);

// The resample factor for a tile of `scale_mm_per_px` when the model works at
// `working_scale_mm_per_px`.
inline double ResampleFactor(double scale_mm_per_px, double working_scale_mm_per_px) {
  return scale_mm_per_px / working_scale_mm_per_px;
}

}  // namespace combmap::detection
