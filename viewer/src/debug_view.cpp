// Debug view (docs/method.md §4.8): the latest scan stitched under the map, to check by eye that the map
// sits on the comb and which cells this scan refreshed.
#include <fmt/format.h>

#include <opencv2/imgproc.hpp>

#include "combmap/viewer/class_colours.hpp"
#include "combmap/viewer/map_canvas.hpp"
#include "combmap/viewer/map_pictures.hpp"

namespace combmap::viewer {

namespace {
const cv::Scalar kBlack(0, 0, 0), kWhite(255, 255, 255);

// The mosaic resampled into the canvas (white where it has no pixels).
void DrawMosaic(MapCanvas& canvas, const ScanMosaic& mosaic) {
  cv::Mat src = mosaic.image;
  double src_px_per_mm = mosaic.px_per_mm;
  if (canvas.px_per_mm() < mosaic.px_per_mm) {  // shrink by area first; warpAffine only interpolates
    cv::resize(mosaic.image, src, cv::Size(), canvas.px_per_mm() / mosaic.px_per_mm, canvas.px_per_mm() / mosaic.px_per_mm,
               cv::INTER_AREA);
    src_px_per_mm = mosaic.px_per_mm * src.cols / mosaic.image.cols;
  }
  // Source pixel centre u lies at origin + (u + 0.5) / src_px_per_mm in the hive frame.
  const double a = canvas.px_per_mm() / src_px_per_mm;
  const Eigen::Vector2d t = (mosaic.origin_mm - canvas.origin_mm()) * canvas.px_per_mm();
  const cv::Matx23d m(a, 0, t.x() + 0.5 * a - 0.5, 0, a, t.y() + 0.5 * a - 0.5);
  cv::Mat grey(canvas.image().size(), CV_8UC1, cv::Scalar(255));
  cv::warpAffine(src, grey, m, grey.size(), cv::INTER_LINEAR, cv::BORDER_TRANSPARENT);
  cv::cvtColor(grey, canvas.image(), cv::COLOR_GRAY2BGR);
}
}  // namespace

cv::Mat RenderDebug(const CombMap& map, const ScanMosaic* mosaic, std::int64_t scan_id, const PictureOptions& options) {
  const bool have_mosaic = mosaic != nullptr && !mosaic->empty();
  HiveBox box = ExtentOf(map);
  if (have_mosaic) {
    box.Include(mosaic->origin_mm);
    box.Include(mosaic->origin_mm + Eigen::Vector2d(mosaic->image.cols, mosaic->image.rows) / mosaic->px_per_mm);
  }
  MapCanvas canvas(box, options, kWhite);
  if (have_mosaic) DrawMosaic(canvas, *mosaic);
  constexpr int s = MapCanvas::kShift;
  const double ppm = canvas.px_per_mm();
  const double font_scale = FontScaleForHeight(0.45 * MedianRadius_mm(map) * ppm);

  int seen = 0;
  for (const Cell& c : map.cells) seen += c.last_seen_scan == scan_id;
  DrawInBands(canvas, [&](MapCanvas& band) {
    cv::Mat& img = band.image();
    LabelPainter labels(font_scale);
    for (const Cell& c : map.cells) {
      if (!band.Visible(c.position_mm, c.radius_mm)) continue;
      const double r_px = c.radius_mm * ppm;
      const int thickness = c.last_seen_scan == scan_id ? std::max(2, static_cast<int>(std::lround(0.2 * r_px))) : 1;
      const int r_fixed = band.ToFixedLength(c.radius_mm) - (thickness << s) / 2;
      if (c.confirmed) {
        cv::circle(img, band.ToFixed(c.position_mm), r_fixed, ClassColourBgr(c.summary.predicted_class), thickness, cv::LINE_AA, s);
      } else {
        DrawDashedCircle(img, band.ToFixed(c.position_mm), r_fixed, kTentativeBgr, thickness, s);
      }
      if (2 * r_px >= options.label_min_cell_px) {
        labels.Draw(img, std::to_string(c.observations), band.ToPx(c.position_mm), kWhite, kBlack);
      }
    }
  });

  Legend legend;
  legend.title = MapTitle("debug view", map);
  legend.title.push_back(fmt::format("scan {}: {} of {} cells seen", scan_id, seen, map.cells.size()));
  legend.Heading("outline: predicted class");
  legend.AddClassColours();
  legend.Heading("cell marks");
  legend.Add([](cv::Mat& m, cv::Point p, int size) { cv::circle(m, p, size / 2 - 2, cv::Scalar(60, 60, 60), 4, cv::LINE_AA); },
             "thick: seen in this scan");
  legend.Add([](cv::Mat& m, cv::Point p, int size) { cv::circle(m, p, size / 2 - 1, cv::Scalar(60, 60, 60), 1, cv::LINE_AA); },
             "thin: not seen in this scan");
  legend.Add([](cv::Mat& m, cv::Point p, int) {
               cv::putText(m, "7", p + cv::Point(-6, 7), cv::FONT_HERSHEY_SIMPLEX, 0.6, kBlack, 1, cv::LINE_AA);
             },
             "number of observations");
  AddTentativeLegend(legend, map);
  legend.notes = {have_mosaic ? fmt::format("under the map: scan {}, {} tiles, linear blending", mosaic->scan_id, mosaic->tiles)
                              : std::string("no scan images (the map alone)"),
                  "hive frame: x right, y down, mm"};
  return Compose(canvas, legend);
}

}  // namespace combmap::viewer
