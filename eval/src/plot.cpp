#include "combmap/eval/plot.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace combmap::eval {

namespace {

// Colour-blind-safe palette (Okabe-Ito), BGR.
const std::vector<cv::Scalar> kPalette = {{178, 114, 0},  {0, 94, 213},   {115, 158, 0}, {167, 121, 204},
                                          {233, 180, 86}, {66, 228, 240}, {0, 159, 230}, {0, 0, 0}};
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

std::string TickText(double v, double step) {
  const int decimals = std::max(0, static_cast<int>(std::ceil(-std::log10(step) - 1e-9)));
  if (std::abs(v) < step * 1e-6) v = 0;  // no "-0"
  return fmt::format("{:.{}f}", v, decimals);
}

cv::Size TextSize(const std::string& s, double scale, int thickness = 1) {
  int base = 0;
  return cv::getTextSize(s, kFont, scale, thickness, &base);
}

void DashedLine(cv::Mat& img, cv::Point a, cv::Point b, const cv::Scalar& c, int thickness) {
  const double len = std::hypot(b.x - a.x, b.y - a.y);
  const int dashes = std::max(1, static_cast<int>(len / 8));
  for (int i = 0; i < dashes; i += 2) {
    const double t0 = static_cast<double>(i) / dashes, t1 = std::min(1.0, static_cast<double>(i + 1) / dashes);
    cv::line(img, a + (b - a) * t0, a + (b - a) * t1, c, thickness, cv::LINE_AA);
  }
}

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void Add(double v) {
    if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  }
};

}  // namespace

std::vector<double> NiceTicks(double lo, double hi, int target) {
  if (!std::isfinite(lo) || !std::isfinite(hi)) return {};
  if (hi < lo) std::swap(lo, hi);
  if (hi - lo < 1e-12) {
    const double pad = std::max(std::abs(lo) * 0.1, 1.0);
    lo -= pad, hi += pad;
  }
  const double raw = (hi - lo) / std::max(1, target - 1);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * mag;
    if (step >= raw * (1 - 1e-9)) break;
  }
  std::vector<double> ticks;
  for (double t = std::floor(lo / step + 1e-9) * step; t <= hi + step * 1e-6; t += step) {
    ticks.push_back(std::round(t / step) * step);
    if (ticks.size() > 1000) break;
  }
  if (!ticks.empty() && ticks.back() < hi - step * 1e-6) ticks.push_back(ticks.back() + step);
  return ticks;
}

cv::Mat RenderPlot(const LinePlot& plot) {
  for (const auto& s : plot.series) {
    if (s.x.size() != s.y.size())
      throw std::invalid_argument(fmt::format("plot series '{}': {} x values but {} y values", s.label, s.x.size(), s.y.size()));
    if (!s.y_std.empty() && s.y_std.size() != s.y.size())
      throw std::invalid_argument(
          fmt::format("plot series '{}': {} y_std values for {} points", s.label, s.y_std.size(), s.y.size()));
  }
  if (plot.width_px < 200 || plot.height_px < 150)
    throw std::invalid_argument(fmt::format("plot: {} x {} px is too small (at least 200 x 150)", plot.width_px, plot.height_px));

  Range xr, yr;
  for (const auto& s : plot.series)
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      xr.Add(s.x[i]);
      yr.Add(s.y[i]);
      if (!s.y_std.empty()) yr.Add(s.y[i] - s.y_std[i]), yr.Add(s.y[i] + s.y_std[i]);
    }
  if (!std::isfinite(xr.lo)) xr = {0, 1};
  if (!std::isfinite(yr.lo)) yr = {0, 1};
  const auto xt = NiceTicks(plot.x_min.value_or(xr.lo), plot.x_max.value_or(xr.hi));
  const auto yt = NiceTicks(plot.y_min.value_or(yr.lo), plot.y_max.value_or(yr.hi));
  const double x0 = plot.x_min.value_or(xt.front()), x1 = plot.x_max.value_or(xt.back());
  const double y0 = plot.y_min.value_or(yt.front()), y1 = plot.y_max.value_or(yt.back());

  cv::Mat img(plot.height_px, plot.width_px, CV_8UC3, cv::Scalar(255, 255, 255));
  const double fs = 0.45;
  int label_w = 0;
  for (double t : yt) label_w = std::max(label_w, TextSize(TickText(t, yt.size() > 1 ? yt[1] - yt[0] : 1), fs).width);
  const int left = 30 + label_w + 12, right = 20, top = plot.title.empty() ? 20 : 44, bottom = 62;
  const cv::Rect area(left, top, plot.width_px - left - right, plot.height_px - top - bottom);
  if (area.width < 50 || area.height < 50) throw std::invalid_argument("plot: no room left for the axes");
  const auto px = [&](double x, double y) {
    return cv::Point2d(area.x + (x - x0) / (x1 - x0) * area.width, area.y + area.height - (y - y0) / (y1 - y0) * area.height);
  };
  const cv::Scalar grid(225, 225, 225), ink(40, 40, 40);

  // Grid and ticks.
  const double xstep = xt.size() > 1 ? xt[1] - xt[0] : 1, ystep = yt.size() > 1 ? yt[1] - yt[0] : 1;
  for (double t : xt) {
    if (t < x0 - 1e-9 * xstep || t > x1 + 1e-9 * xstep) continue;
    const int u = static_cast<int>(std::lround(px(t, y0).x));
    cv::line(img, {u, area.y}, {u, area.y + area.height}, grid, 1);
    const auto s = TickText(t, xstep);
    const auto sz = TextSize(s, fs);
    cv::putText(img, s, {u - sz.width / 2, area.y + area.height + 8 + sz.height}, kFont, fs, ink, 1, cv::LINE_AA);
  }
  for (double t : yt) {
    if (t < y0 - 1e-9 * ystep || t > y1 + 1e-9 * ystep) continue;
    const int v = static_cast<int>(std::lround(px(x0, t).y));
    cv::line(img, {area.x, v}, {area.x + area.width, v}, grid, 1);
    const auto s = TickText(t, ystep);
    const auto sz = TextSize(s, fs);
    cv::putText(img, s, {area.x - 8 - sz.width, v + sz.height / 2}, kFont, fs, ink, 1, cv::LINE_AA);
  }
  cv::rectangle(img, area, ink, 1);

  // Labels and title.
  if (!plot.x_label.empty()) {
    const auto sz = TextSize(plot.x_label, 0.55);
    cv::putText(img, plot.x_label, {area.x + (area.width - sz.width) / 2, plot.height_px - 14}, kFont, 0.55, ink, 1, cv::LINE_AA);
  }
  if (!plot.y_label.empty()) {  // drawn horizontally, then turned by 90 degrees
    const auto sz = TextSize(plot.y_label, 0.55);
    cv::Mat label(sz.height + 10, sz.width + 4, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::putText(label, plot.y_label, {2, sz.height + 3}, kFont, 0.55, ink, 1, cv::LINE_AA);
    cv::rotate(label, label, cv::ROTATE_90_COUNTERCLOCKWISE);
    const int v = std::max(0, area.y + (area.height - label.rows) / 2);
    const cv::Rect dst(4, v, label.cols, std::min(label.rows, plot.height_px - v));
    label(cv::Rect(0, 0, dst.width, dst.height)).copyTo(img(dst));
  }
  if (!plot.title.empty()) {
    const auto sz = TextSize(plot.title, 0.6, 1);
    cv::putText(img, plot.title, {(plot.width_px - sz.width) / 2, 28}, kFont, 0.6, ink, 1, cv::LINE_AA);
  }

  // Series: bands first (blended), then lines and markers, clipped to the axes.
  cv::Mat canvas = img(area);
  const cv::Point2d offset(area.x, area.y);
  std::size_t next_colour = 0;
  std::vector<cv::Scalar> colours;
  for (const auto& s : plot.series) colours.push_back(s.colour.value_or(kPalette[next_colour++ % kPalette.size()]));
  for (std::size_t k = 0; k < plot.series.size(); ++k) {
    const auto& s = plot.series[k];
    if (s.y_std.empty() || s.x.size() < 2) continue;
    std::vector<cv::Point> poly;
    for (std::size_t i = 0; i < s.x.size(); ++i) poly.push_back(px(s.x[i], s.y[i] + s.y_std[i]) - offset);
    for (std::size_t i = s.x.size(); i-- > 0;) poly.push_back(px(s.x[i], s.y[i] - s.y_std[i]) - offset);
    cv::Mat layer = canvas.clone();
    cv::fillPoly(layer, std::vector<std::vector<cv::Point>>{poly}, colours[k], cv::LINE_AA);
    cv::addWeighted(layer, 0.25, canvas, 0.75, 0, canvas);
  }
  for (std::size_t k = 0; k < plot.series.size(); ++k) {
    const auto& s = plot.series[k];
    for (std::size_t i = 0; i + 1 < s.x.size(); ++i) {
      const cv::Point a = px(s.x[i], s.y[i]) - offset, b = px(s.x[i + 1], s.y[i + 1]) - offset;
      if (s.dashed) DashedLine(canvas, a, b, colours[k], 2);
      else cv::line(canvas, a, b, colours[k], 2, cv::LINE_AA);
    }
    if (s.markers)
      for (std::size_t i = 0; i < s.x.size(); ++i) cv::circle(canvas, px(s.x[i], s.y[i]) - offset, 4, colours[k], cv::FILLED, cv::LINE_AA);
  }
  cv::rectangle(img, area, ink, 1);

  // Legend, top right inside the axes.
  int legend_w = 0, rows = 0;
  for (const auto& s : plot.series)
    if (!s.label.empty()) legend_w = std::max(legend_w, TextSize(s.label, fs).width), ++rows;
  if (rows > 0) {
    const int lh = 20, w = legend_w + 50, h = rows * lh + 10;
    const cv::Rect box(area.x + area.width - w - 10, area.y + 10, w, h);
    cv::rectangle(img, box, cv::Scalar(255, 255, 255), cv::FILLED);
    cv::rectangle(img, box, cv::Scalar(160, 160, 160), 1);
    int row = 0;
    for (std::size_t k = 0; k < plot.series.size(); ++k) {
      const auto& s = plot.series[k];
      if (s.label.empty()) continue;
      const int v = box.y + 5 + row * lh + lh / 2;
      if (s.dashed) DashedLine(img, {box.x + 8, v}, {box.x + 36, v}, colours[k], 2);
      else cv::line(img, {box.x + 8, v}, {box.x + 36, v}, colours[k], 2, cv::LINE_AA);
      if (s.markers) cv::circle(img, {box.x + 22, v}, 4, colours[k], cv::FILLED, cv::LINE_AA);
      cv::putText(img, s.label, {box.x + 44, v + 5}, kFont, fs, ink, 1, cv::LINE_AA);
      ++row;
    }
  }
  return img;
}

void WritePlotPng(const std::filesystem::path& path, const LinePlot& plot) {
  const cv::Mat img = RenderPlot(plot);
  bool ok = false;
  try {
    ok = cv::imwrite(path.string(), img);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) throw std::runtime_error(fmt::format("cannot write plot {}", path.string()));
}

}  // namespace combmap::eval
