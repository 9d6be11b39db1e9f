#include "combmap/viewer/map_canvas.hpp"

#include "combmap/viewer/class_colours.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace combmap::viewer {

namespace {
constexpr int kPanelWidth_px = 460;
constexpr double kItemFont = 0.55, kTitleFont = 0.75, kNoteFont = 0.45;
constexpr int kRow_px = 28, kPad_px = 14, kScaleBarMax_px = 300;
const cv::Scalar kInk(30, 30, 30);

// A bar of a round length (at most kScaleBarMax_px long) with its length in mm, its top-left at `at`.
int DrawScaleBar(cv::Mat& image, cv::Point at, double px_per_mm) {
  static constexpr double kNice_mm[] = {0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50, 100, 200, 500, 1000};
  double length_mm = kNice_mm[0];
  for (double l : kNice_mm) {
    if (l * px_per_mm <= kScaleBarMax_px) length_mm = l;
  }
  const int length_px = std::max(1, static_cast<int>(std::lround(length_mm * px_per_mm)));
  const int y = at.y + 12;
  cv::rectangle(image, cv::Rect(at.x, y - 4, length_px, 5), kInk, cv::FILLED);
  cv::line(image, {at.x, y - 10}, {at.x, y}, kInk, 1);
  cv::line(image, {at.x + length_px - 1, y - 10}, {at.x + length_px - 1, y}, kInk, 1);
  cv::putText(image, fmt::format("{:g} mm", length_mm), {at.x + length_px + 10, y + 1}, cv::FONT_HERSHEY_SIMPLEX, kItemFont,
              kInk, 1, cv::LINE_AA);
  return y + 6;
}
}  // namespace

void HiveBox::Include(const Eigen::Vector2d& p_mm, double pad_mm) {
  if (!std::isfinite(p_mm.x()) || !std::isfinite(p_mm.y())) return;
  min_mm = min_mm.cwiseMin(p_mm - Eigen::Vector2d::Constant(pad_mm));
  max_mm = max_mm.cwiseMax(p_mm + Eigen::Vector2d::Constant(pad_mm));
}

void HiveBox::Include(const HiveBox& other) {
  if (other.empty()) return;
  Include(other.min_mm);
  Include(other.max_mm);
}

HiveBox ExtentOf(const CombMap& map) {
  HiveBox box;
  for (const Cell& c : map.cells) {
    box.Include(c.position_mm, c.radius_mm);
    for (const auto& m : c.measured_positions_mm) box.Include(m.cast<double>());
  }
  return box;
}

MapCanvas::MapCanvas(const HiveBox& box_in, const PictureOptions& options, const cv::Scalar& background) {
  HiveBox box = box_in;
  if (box.empty()) {
    // Nothing to show: a small blank area at the hive origin, so the picture still has its legend.
    box.Include(Eigen::Vector2d(0, 0));
    box.Include(Eigen::Vector2d(40, 25));
  }
  origin_mm_ = box.min_mm - Eigen::Vector2d::Constant(options.margin_mm);
  const Eigen::Vector2d size_mm = box.max_mm - box.min_mm + Eigen::Vector2d::Constant(2 * options.margin_mm);
  px_per_mm_ = std::min(options.px_per_mm, options.max_image_px / std::max({size_mm.x(), size_mm.y(), 1e-9}));
  const int w = std::max(1, static_cast<int>(std::ceil(size_mm.x() * px_per_mm_)));
  const int h = std::max(1, static_cast<int>(std::ceil(size_mm.y() * px_per_mm_)));
  image_ = cv::Mat(h, w, CV_8UC3, background);
}

cv::Point MapCanvas::ToFixed(const Eigen::Vector2d& p_mm) const {
  const cv::Point2d px = ToPx(p_mm);
  constexpr double k = 1 << kShift;
  // Far-away points are clamped so the fixed-point values cannot overflow.
  auto clamp = [](double v) { return static_cast<int>(std::lround(std::clamp(v, -1e7, 1e7))); };
  return {clamp(px.x * k), clamp(px.y * k)};
}

bool MapCanvas::Visible(const Eigen::Vector2d& p_mm, double radius_mm) const {
  const cv::Point2d px = ToPx(p_mm);
  const double r = radius_mm * px_per_mm_ + 2;
  return px.x + r >= 0 && px.y + r >= 0 && px.x - r < image_.cols && px.y - r < image_.rows;
}

MapCanvas MapCanvas::Band(int y0, int y1) const {
  MapCanvas band;
  band.px_per_mm_ = px_per_mm_;
  band.origin_mm_ = origin_mm_ + Eigen::Vector2d(0, y0 / px_per_mm_);
  band.image_ = image_.rowRange(y0, y1);
  return band;
}

void DrawInBands(MapCanvas& canvas, const std::function<void(MapCanvas& band)>& draw) {
  const int rows = canvas.image().rows;
  const int bands = std::clamp(rows / 64, 1, 4 * std::max(1, cv::getNumThreads()));
  cv::parallel_for_(cv::Range(0, bands), [&](const cv::Range& r) {
    for (int b = r.start; b < r.end; ++b) {
      MapCanvas band = canvas.Band(rows * b / bands, rows * (b + 1) / bands);
      draw(band);
    }
  });
}

LabelPainter::LabelPainter(double font_scale, int thickness) : font_scale_(font_scale), thickness_(thickness) {
  int baseline = 0;
  line_height_ = cv::getTextSize("0", cv::FONT_HERSHEY_SIMPLEX, font_scale_, thickness_, &baseline).height;
}

const LabelPainter::Glyphs& LabelPainter::Rasterise(const std::string& text) {
  auto it = cache_.find(text);
  if (it != cache_.end()) return it->second;
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, font_scale_, thickness_, &baseline);
  Glyphs g;
  g.ink = cv::Mat::zeros(size.height + baseline + 4, size.width + 4, CV_8UC1);
  cv::putText(g.ink, text, {2, size.height + 2}, cv::FONT_HERSHEY_SIMPLEX, font_scale_, cv::Scalar(255), thickness_,
              cv::LINE_AA);
  // The glyphs sit on the baseline; crop to the rows that have ink so centring is by the ink.
  const cv::Rect ink_rows = cv::boundingRect(g.ink);
  if (ink_rows.area() > 0) {
    const cv::Rect crop(0, std::max(0, ink_rows.y - 2), g.ink.cols,
                        std::min(g.ink.rows, ink_rows.y + ink_rows.height + 2) - std::max(0, ink_rows.y - 2));
    g.ink = g.ink(crop).clone();
  }
  cv::dilate(g.ink, g.halo, cv::getStructuringElement(cv::MORPH_ELLIPSE, {3, 3}));
  return cache_.emplace(text, std::move(g)).first->second;
}

void LabelPainter::Draw(cv::Mat& image, const std::string& text, cv::Point2d centre_px, const cv::Scalar& ink,
                        const cv::Scalar& halo) {
  const Glyphs& g = Rasterise(text);
  const int x0 = static_cast<int>(std::lround(centre_px.x - g.ink.cols * 0.5));
  const int y0 = static_cast<int>(std::lround(centre_px.y - g.ink.rows * 0.5));
  const cv::Rect target = cv::Rect(x0, y0, g.ink.cols, g.ink.rows) & cv::Rect(0, 0, image.cols, image.rows);
  if (target.empty()) return;
  auto blend = [&](const cv::Mat& alpha, const cv::Scalar& colour) {
    for (int y = target.y; y < target.y + target.height; ++y) {
      const std::uint8_t* a = alpha.ptr<std::uint8_t>(y - y0);
      cv::Vec3b* px = image.ptr<cv::Vec3b>(y);
      for (int x = target.x; x < target.x + target.width; ++x) {
        const int w = a[x - x0];
        if (w == 0) continue;
        for (int c = 0; c < 3; ++c) {
          px[x][c] = static_cast<std::uint8_t>((px[x][c] * (255 - w) + static_cast<int>(colour[c]) * w + 127) / 255);
        }
      }
    }
  };
  blend(g.halo, halo);
  blend(g.ink, ink);
}

double FontScaleForHeight(double height_px) {
  // FONT_HERSHEY_SIMPLEX digits are about 22 px tall at scale 1.
  return std::max(0.2, height_px / 22.0);
}

double MedianRadius_mm(const CombMap& map) {
  if (map.cells.empty()) return 0;
  std::vector<double> r;
  r.reserve(map.cells.size());
  for (const Cell& c : map.cells) r.push_back(c.radius_mm);
  std::nth_element(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(r.size() / 2), r.end());
  return r[r.size() / 2];
}

void Legend::AddClassColours() {
  for (int i = 0; i < kNumObservationClasses; ++i) {
    const auto c = static_cast<ObservationClass>(i);
    Add([c](cv::Mat& img, cv::Point centre, int size) {
          cv::circle(img, centre, size / 2, ClassColourBgr(c), cv::FILLED, cv::LINE_AA);
        },
        std::string(ToString(c)));
  }
}

cv::Mat Compose(const MapCanvas& canvas, const Legend& legend) {
  const cv::Mat& map = canvas.image();
  int headings = 0;
  for (const auto& item : legend.items) headings += item.symbol == nullptr;
  const int rows_needed = static_cast<int>(legend.title.size() + legend.items.size() + legend.notes.size()) + 2;
  const int legend_h = kPad_px * 2 + (rows_needed + 2) * kRow_px + headings * kRow_px / 3;
  const int h = std::max(map.rows, legend_h);
  cv::Mat out(h, map.cols + kPanelWidth_px, CV_8UC3, cv::Scalar(255, 255, 255));
  map.copyTo(out(cv::Rect(0, 0, map.cols, map.rows)));
  cv::line(out, {map.cols, 0}, {map.cols, h - 1}, cv::Scalar(160, 160, 160), 1);

  const int x = map.cols + kPad_px;
  int y = kPad_px;
  for (std::size_t i = 0; i < legend.title.size(); ++i) {
    y += kRow_px;
    cv::putText(out, legend.title[i], {x, y}, cv::FONT_HERSHEY_SIMPLEX, i == 0 ? kTitleFont : kItemFont, kInk,
                i == 0 ? 2 : 1, cv::LINE_AA);
  }
  y += kRow_px / 2;
  for (const auto& item : legend.items) {
    y += kRow_px;
    if (!item.symbol) {
      y += kRow_px / 3;
      cv::putText(out, item.text, {x, y}, cv::FONT_HERSHEY_SIMPLEX, kItemFont, kInk, 2, cv::LINE_AA);
      continue;
    }
    item.symbol(out, {x + 12, y - 7}, 20);
    cv::putText(out, item.text, {x + 34, y}, cv::FONT_HERSHEY_SIMPLEX, kItemFont, kInk, 1, cv::LINE_AA);
  }
  // The scale bar lives in the panel, where it never hides a cell.
  y += kRow_px / 2;
  y = DrawScaleBar(out, {x, y}, canvas.px_per_mm());
  y += kRow_px / 2;
  for (const auto& note : legend.notes) {
    y += kRow_px * 3 / 4;
    cv::putText(out, note, {x, y}, cv::FONT_HERSHEY_SIMPLEX, kNoteFont, cv::Scalar(90, 90, 90), 1, cv::LINE_AA);
  }
  return out;
}

std::vector<std::string> MapTitle(const std::string& view_name, const CombMap& map) {
  const int tentative = CountTentative(map);
  return {view_name, fmt::format("side {}, day {:.2f}", map.side, map.time_days),
          tentative > 0 ? fmt::format("{} cells ({} tentative), {} scans merged", map.cells.size(), tentative, map.scans)
                        : fmt::format("{} cells, {} scans merged", map.cells.size(), map.scans)};
}

void DrawDashedCircle(cv::Mat& image, cv::Point centre, int radius, const cv::Scalar& colour, int thickness, int shift) {
  constexpr int kDashes = 10;  // dash and gap of equal length
  for (int k = 0; k < kDashes; ++k) {
    const double start = 360.0 * k / kDashes;
    cv::ellipse(image, centre, cv::Size(radius, radius), 0, start, start + 180.0 / kDashes, colour, thickness, cv::LINE_AA,
                shift);
  }
}

int CountTentative(const CombMap& map) {
  return static_cast<int>(std::count_if(map.cells.begin(), map.cells.end(), [](const Cell& c) { return !c.confirmed; }));
}

void AddTentativeLegend(Legend& legend, const CombMap& map) {
  if (CountTentative(map) == 0) return;
  legend.Add([](cv::Mat& m, cv::Point p, int size) { DrawDashedCircle(m, p, size / 2 - 1, kTentativeBgr, 2, 0); },
             "dashed: tentative, not yet confirmed");
}

}  // namespace combmap::viewer
