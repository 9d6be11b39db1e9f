// The calibration statistics as a table, a CSV and a picture of crops (image_statistics.hpp).

#include <fmt/format.h>

#include <algorithm>
#include <functional>

#include <opencv2/imgproc.hpp>

#include "combmap/eval/image_statistics.hpp"

namespace combmap::eval {

namespace {

std::string Opt(const std::optional<double>& v, const char* format = "{:.2f}") {
  return v ? fmt::format(fmt::runtime(format), *v) : std::string("-");
}

std::string Grey(const GreyStats& g) { return g.n ? fmt::format("{:.0f} ({:.0f})", g.median, g.iqr) : std::string("-"); }

struct Row {
  std::string label;
  std::function<std::string(const ImageStatistics&)> value;
};

std::vector<Row> Rows() {
  const auto radial = [](int b) {
    return [b](const ImageStatistics& s) { return Opt(s.radial_profile[b]); };
  };
  return {
      {"scale, um/px", [](const ImageStatistics& s) { return fmt::format("{:.1f}", 1000 * s.scale_mm_per_px); }},
      {"lattice spacing, mm (px)", [](const ImageStatistics& s) { return fmt::format("{:.2f} ({:.0f})", s.spacing_mm, s.spacing_px); }},
      {"cells open / capped / under bee", [](const ImageStatistics& s) { return fmt::format("{} / {} / {}", s.cells_open, s.cells_capped, s.cells_under_bee); }},
      {"open interior grey, median (IQR)", [](const ImageStatistics& s) { return Grey(s.open_interior); }},
      {"wall grey (top between open cells)", [](const ImageStatistics& s) { return Grey(s.wall); }},
      {"capping grey", [](const ImageStatistics& s) { return Grey(s.capping); }},
      {"  of it capped brood / honey", [](const ImageStatistics& s) {
         return s.capping_brood.n || s.capping_honey.n ? Grey(s.capping_brood) + " / " + Grey(s.capping_honey) : std::string("-");
       }},
      {"wall / open interior", [](const ImageStatistics& s) { return Opt(s.wall_open_ratio); }},
      {"capping, normalised (0 open, 1 wall)", [](const ImageStatistics& s) { return Opt(s.capping_normalised); }},
      {"capping / wall", [](const ImageStatistics& s) { return Opt(s.capping_wall_ratio); }},
      {"open cell profile at 0-0.05 s, normalised", radial(0)},
      {"  at 0.20-0.25 s", radial(4)},
      {"  at 0.35-0.40 s", radial(7)},
      {"  at 0.45-0.50 s (the wall)", radial(9)},
      {"sheen: open interior above wall median", [](const ImageStatistics& s) { return Opt(s.sheen_share, "{:.3f}"); }},
      {"capping spectrum slope, 0.7-2 cycles/mm", [](const ImageStatistics& s) { return Opt(s.capping_spectrum_slope); }},
      {"edge width 10-90 %, mm", [](const ImageStatistics& s) { return Opt(s.edge_width_mm, "{:.3f}"); }},
      {"edge as Gaussian sigma, mm (px)", [](const ImageStatistics& s) {
         return s.blur_sigma_mm ? fmt::format("{:.3f} ({:.2f})", *s.blur_sigma_mm, *s.blur_sigma_mm / s.scale_mm_per_px) : std::string("-");
       }},
      {"walls measured", [](const ImageStatistics& s) { return fmt::format("{}", s.edges); }},
      {"noise sigma, grey levels", [](const ImageStatistics& s) { return Opt(s.noise_sigma); }},
      {"noise / (wall - open)", [](const ImageStatistics& s) { return Opt(s.noise_normalised, "{:.3f}"); }},
      {"illumination, corners / centre", [](const ImageStatistics& s) { return Opt(s.illumination_corner_ratio); }},
      {"illumination range over the walls", [](const ImageStatistics& s) { return Opt(s.illumination_range); }},
      {"distortion: spacing at the corners / centre", [](const ImageStatistics& s) { return Opt(s.spacing_corner_ratio, "{:.3f}"); }},
      {"JPEG blockiness (1 = none)", [](const ImageStatistics& s) { return fmt::format("{:.3f}", s.jpeg_blockiness); }},
      {"bee grey at cells under bees", [](const ImageStatistics& s) { return Grey(s.bee); }},
      {"  normalised", [](const ImageStatistics& s) { return Opt(s.bee_normalised); }},
      {"  fine texture / (wall - open)", [](const ImageStatistics& s) { return Opt(s.bee_fine_texture, "{:.3f}"); }},
      {"cells under bees", [](const ImageStatistics& s) { return Opt(s.bee_cell_share); }},
      {"image under bee bodies", [](const ImageStatistics& s) { return Opt(s.bee_pixel_share); }},
  };
}

// The cell of `kind` with most neighbours of the same kind whose crop fits in the image.
const CalibrationCell* BestCell(const CalibrationImage& im, bool (*want)(CalibrationCellKind), double half_px) {
  const CalibrationCell* best = nullptr;
  int best_n = -1;
  const double spacing = CellSpacingPx(im.cells);
  for (const auto& c : im.cells) {
    if (!want(c.kind)) continue;
    if (c.centre_px.x() < half_px || c.centre_px.y() < half_px || c.centre_px.x() + half_px > im.grey.cols ||
        c.centre_px.y() + half_px > im.grey.rows)
      continue;
    int n = 0;
    for (const auto& o : im.cells)
      if (want(o.kind) && (o.centre_px - c.centre_px).norm() < 2.2 * spacing) ++n;
    if (n > best_n) best_n = n, best = &c;
  }
  return best;
}

bool WantOpen(CalibrationCellKind k) { return k == CalibrationCellKind::kOpen; }
bool WantCapped(CalibrationCellKind k) { return IsCappedKind(k); }
bool WantBee(CalibrationCellKind k) { return k == CalibrationCellKind::kUnderBee; }

}  // namespace

std::string FormatCalibrationTable(const std::vector<ImageStatistics>& stats) {
  std::string out = "| figure |";
  for (const auto& s : stats) out += " " + s.name + " |";
  out += "\n|---|";
  for (std::size_t i = 0; i < stats.size(); ++i) out += "---|";
  out += "\n";
  for (const auto& row : Rows()) {
    out += "| " + row.label + " |";
    for (const auto& s : stats) out += " " + row.value(s) + " |";
    out += "\n";
  }
  return out;
}

std::string CalibrationCsv(const std::vector<ImageStatistics>& stats) {
  const auto v = [](const std::optional<double>& x) { return x ? fmt::format("{:.5g}", *x) : std::string(); };
  std::string out =
      "image,source,scale_um_per_px,spacing_mm,cells_open,cells_capped,cells_under_bee,open_median,open_iqr,wall_median,wall_iqr,"
      "capping_median,capping_iqr,brood_median,honey_median,wall_open_ratio,capping_normalised,capping_wall_ratio,sheen_share,"
      "capping_spectrum_slope,edge_width_mm,blur_sigma_mm,edges,noise_sigma,noise_normalised,illumination_corner_ratio,"
      "illumination_range,spacing_corner_ratio,jpeg_blockiness,bee_median,bee_normalised,bee_fine_texture,bee_cell_share,bee_pixel_share";
  for (int b = 0; b < kRadialBins; ++b) out += fmt::format(",radial_{:.2f}", 0.05 * b);
  out += "\n";
  for (const auto& s : stats) {
    const auto g = [](const GreyStats& x, double field) { return x.n ? fmt::format("{:.4g}", field) : std::string(); };
    out += fmt::format("{},{},{:.2f},{:.3f},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:.4f},{},{},{},{},{}", s.name,
                       s.source, 1000 * s.scale_mm_per_px, s.spacing_mm, s.cells_open, s.cells_capped, s.cells_under_bee,
                       g(s.open_interior, s.open_interior.median), g(s.open_interior, s.open_interior.iqr), g(s.wall, s.wall.median),
                       g(s.wall, s.wall.iqr), g(s.capping, s.capping.median), g(s.capping, s.capping.iqr),
                       g(s.capping_brood, s.capping_brood.median), g(s.capping_honey, s.capping_honey.median), v(s.wall_open_ratio),
                       v(s.capping_normalised), v(s.capping_wall_ratio), v(s.sheen_share), v(s.capping_spectrum_slope),
                       v(s.edge_width_mm), v(s.blur_sigma_mm), s.edges, v(s.noise_sigma), v(s.noise_normalised),
                       v(s.illumination_corner_ratio), v(s.illumination_range), v(s.spacing_corner_ratio), s.jpeg_blockiness, g(s.bee, s.bee.median),
                       v(s.bee_normalised), v(s.bee_fine_texture), v(s.bee_cell_share), v(s.bee_pixel_share));
    for (int b = 0; b < kRadialBins; ++b) out += "," + v(s.radial_profile[b]);
    out += "\n";
  }
  return out;
}

cv::Mat DrawCalibrationCrops(const std::vector<std::vector<CalibrationImage>>& blocks, double px_per_mm, double crop_mm) {
  constexpr int kCrops = 3, kLabelH = 22, kGap = 6;
  const int side = static_cast<int>(std::lround(px_per_mm * crop_mm));
  const int block_w = kCrops * (side + kGap) + 2 * kGap, row_h = side + kLabelH + kGap;
  // Images coarser than the picture are left out: a crop is never upsampled.
  std::vector<std::vector<const CalibrationImage*>> shown(blocks.size());
  for (std::size_t bi = 0; bi < blocks.size(); ++bi)
    for (const auto& im : blocks[bi])
      if (1 / im.scale_mm_per_px >= px_per_mm) shown[bi].push_back(&im);
  std::size_t rows = 0;
  for (const auto& b : shown) rows = std::max(rows, b.size());
  cv::Mat fig(static_cast<int>(rows) * row_h + kLabelH, std::max<int>(1, blocks.size()) * block_w, CV_8U, cv::Scalar(255));
  const char* heads[kCrops] = {"open cells", "capped cells", "bees"};
  bool (*wants[kCrops])(CalibrationCellKind) = {WantOpen, WantCapped, WantBee};
  for (std::size_t bi = 0; bi < shown.size(); ++bi) {
    const int x0 = static_cast<int>(bi) * block_w;
    for (int k = 0; k < kCrops; ++k)
      cv::putText(fig, heads[k], {x0 + k * (side + kGap) + 4, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0), 1, cv::LINE_AA);
    for (std::size_t i = 0; i < shown[bi].size(); ++i) {
      const auto& im = *shown[bi][i];
      const int y0 = kLabelH + static_cast<int>(i) * row_h;
      cv::putText(fig, fmt::format("{} ({:.0f} um/px)", im.name, 1000 * im.scale_mm_per_px),
                  {x0 + 4, y0 + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0), 1, cv::LINE_AA);
      const double half_px = 0.5 * crop_mm / im.scale_mm_per_px;
      for (int k = 0; k < kCrops; ++k) {
        cv::Mat dst = fig(cv::Rect(x0 + k * (side + kGap), y0 + kLabelH, side, side));
        const CalibrationCell* c = BestCell(im, wants[k], half_px);
        if (!c) { dst.setTo(200); continue; }
        const cv::Rect r(static_cast<int>(c->centre_px.x() - half_px), static_cast<int>(c->centre_px.y() - half_px),
                         static_cast<int>(2 * half_px), static_cast<int>(2 * half_px));
        cv::resize(im.grey(r & cv::Rect(0, 0, im.grey.cols, im.grey.rows)), dst, dst.size(), 0, 0, cv::INTER_AREA);
      }
    }
  }
  return fig;
}

}  // namespace combmap::eval
