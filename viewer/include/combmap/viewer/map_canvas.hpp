#pragma once
// What the three map pictures share: the mapping from the hive frame (mm, x right, y down) to
// picture pixels, cached text labels, the legend panel and the millimetre scale bar.

#include <Eigen/Core>
#include <functional>
#include <opencv2/core.hpp>
#include <string>
#include <unordered_map>
#include <vector>

#include "combmap/map.hpp"
#include "combmap/viewer/picture_options.hpp"

namespace combmap::viewer {

// An axis-aligned box in the hive frame; empty until something is included.
struct HiveBox {
  Eigen::Vector2d min_mm{1e300, 1e300};
  Eigen::Vector2d max_mm{-1e300, -1e300};
  void Include(const Eigen::Vector2d& p_mm, double pad_mm = 0);
  void Include(const HiveBox& other);
  bool empty() const { return min_mm.x() > max_mm.x(); }
};

// The cells (with their radius) and every position measurement of a map.
HiveBox ExtentOf(const CombMap& map);

// The map area of a picture: `box` plus the margin, at options.px_per_mm, or coarser where the
// longest side would exceed options.max_image_px. An empty box gives a small blank area.
class MapCanvas {
 public:
  // Fractional bits of the fixed-point coordinates handed to OpenCV's drawing functions.
  static constexpr int kShift = 4;

  MapCanvas(const HiveBox& box, const PictureOptions& options, const cv::Scalar& background);

  cv::Mat& image() { return image_; }
  const cv::Mat& image() const { return image_; }
  double px_per_mm() const { return px_per_mm_; }
  const Eigen::Vector2d& origin_mm() const { return origin_mm_; }  // top-left corner of pixel (0, 0)

  // Continuous pixel coordinates, pixel centres at integers (OpenCV's convention).
  cv::Point2d ToPx(const Eigen::Vector2d& p_mm) const {
    return {(p_mm.x() - origin_mm_.x()) * px_per_mm_ - 0.5, (p_mm.y() - origin_mm_.y()) * px_per_mm_ - 0.5};
  }
  cv::Point ToFixed(const Eigen::Vector2d& p_mm) const;
  cv::Point ToFixed(const Eigen::Vector2f& p_mm) const { return ToFixed(Eigen::Vector2d(p_mm.cast<double>())); }
  int ToFixedLength(double mm) const { return static_cast<int>(std::lround(mm * px_per_mm_ * (1 << kShift))); }
  // False when a disc of radius_mm at p_mm lies wholly outside the picture.
  bool Visible(const Eigen::Vector2d& p_mm, double radius_mm) const;

  // The same mapping restricted to image rows [y0, y1); shares the pixels.
  MapCanvas Band(int y0, int y1) const;

 private:
  MapCanvas() = default;
  double px_per_mm_ = 1;
  Eigen::Vector2d origin_mm_{0, 0};
  cv::Mat image_;
};

// Calls draw(band) for horizontal bands of the canvas in parallel (a map's cells are independent;
// 20,000 of them are the benchmark). `draw` draws every cell that is Visible() in its band, with
// its own LabelPainter: a band is drawn by one thread.
void DrawInBands(MapCanvas& canvas, const std::function<void(MapCanvas& band)>& draw);

// Text drawn centred on a point with a contrasting halo. Each distinct string is rasterised once
// (a map has thousands of cells but few distinct labels: "LS 3", "E 1.2", "7").
class LabelPainter {
 public:
  explicit LabelPainter(double font_scale, int thickness = 1);
  void Draw(cv::Mat& image, const std::string& text, cv::Point2d centre_px, const cv::Scalar& ink,
            const cv::Scalar& halo);
  // Height of a label in pixels (for laying out two lines in a cell).
  int line_height() const { return line_height_; }

 private:
  struct Glyphs {
    cv::Mat ink, halo;  // CV_8UC1 coverage, same size
  };
  const Glyphs& Rasterise(const std::string& text);
  double font_scale_;
  int thickness_;
  int line_height_;
  std::unordered_map<std::string, Glyphs> cache_;
};

// The font scale that makes a label `height_px` tall.
double FontScaleForHeight(double height_px);
// The median cell radius of a map, in mm (0 for an empty map): sizes the per-cell labels.
double MedianRadius_mm(const CombMap& map);

// What the legend panel beside the map shows.
struct Legend {
  using Symbol = std::function<void(cv::Mat& image, cv::Point centre, int size_px)>;
  struct Item {
    Symbol symbol;  // null: a heading
    std::string text;
  };
  std::vector<std::string> title;  // first line larger
  std::vector<Item> items;
  std::vector<std::string> notes;  // small print at the bottom

  void Heading(std::string text) { items.push_back({nullptr, std::move(text)}); }
  void Add(Symbol symbol, std::string text) { items.push_back({std::move(symbol), std::move(text)}); }
  // A filled disc per class, in the shared class colours.
  void AddClassColours();
};

// The picture: the map area with a millimetre scale bar in its lower-left corner, and the legend
// panel to its right.
cv::Mat Compose(const MapCanvas& canvas, const Legend& legend);

// Header lines every view's legend starts with: side, map time, cells (and how many of them are
// tentative), scans.
std::vector<std::string> MapTitle(const std::string& view_name, const CombMap& map);

// Tentative cells (Cell::confirmed false: map.update has not yet seen them in enough views to keep
// or drop them) are drawn in every view as a dashed circle, so nobody reads a ghost detection as a
// cell. `centre` and `radius` are fixed-point with `shift` fractional bits, as for cv::circle.
inline const cv::Scalar kTentativeBgr(110, 110, 110);
void DrawDashedCircle(cv::Mat& image, cv::Point centre, int radius, const cv::Scalar& colour, int thickness, int shift);
int CountTentative(const CombMap& map);
// The legend row for tentative cells, only when the map has any.
void AddTentativeLegend(Legend& legend, const CombMap& map);

}  // namespace combmap::viewer
