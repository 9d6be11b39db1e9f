#pragma once
// A small PNG line plot over OpenCV for the eval tools (noise sweeps, colony counts over time):
// axes with "nice" ticks, axis labels, a title, a legend, and series drawn as lines with
// markers and an optional +-std band.
//
//   combmap::eval::LinePlot plot;
//   plot.title = "macro recall vs prediction noise";
//   plot.x_label = "p_noise"; plot.y_label = "macro recall (%)";
//   plot.y_min = 0; plot.y_max = 100;
//   plot.series.push_back({.label = "net", .x = ps, .y = recall_net});
//   plot.series.push_back({.label = "net + filter", .x = ps, .y = recall_filter, .y_std = sd});
//   combmap::eval::WritePlotPng("sweep.png", plot);

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace combmap::eval {

struct PlotSeries {
  std::string label;
  std::vector<double> x;
  std::vector<double> y;
  std::vector<double> y_std;       // empty, or one per point: a shaded band y +- y_std
  std::optional<cv::Scalar> colour;  // BGR; unset: the next colour of a fixed palette
  bool markers = true;
  bool dashed = false;
};

struct LinePlot {
  std::string title;
  std::string x_label;
  std::string y_label;
  int width_px = 900;
  int height_px = 560;
  // Axis ranges; unset: from the data (and bands), widened to the nearest ticks.
  std::optional<double> x_min, x_max, y_min, y_max;
  std::vector<PlotSeries> series;
};

// About `target` round tick values (1, 2 or 5 times a power of ten apart) covering [lo, hi].
std::vector<double> NiceTicks(double lo, double hi, int target = 6);

// Draws the plot (CV_8UC3, white background). Throws std::invalid_argument naming the series
// whose x, y and y_std lengths differ, or when the image is too small for axes.
cv::Mat RenderPlot(const LinePlot& plot);
// RenderPlot, written as PNG; std::runtime_error naming the file if it cannot be written.
void WritePlotPng(const std::filesystem::path& path, const LinePlot& plot);

}  // namespace combmap::eval
