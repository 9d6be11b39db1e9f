// Semantic map (docs/method.md §4.8): what each cell holds, what it was last seen holding, and how sure
// the filter is.
#include <fmt/format.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "combmap/viewer/class_colours.hpp"
#include "combmap/viewer/map_canvas.hpp"
#include "combmap/viewer/map_pictures.hpp"

namespace combmap::viewer {

namespace {
constexpr double kFill = 0.76;  // fill radius / cell radius; the rest is the edge ring
const cv::Scalar kBlack(0, 0, 0), kWhite(255, 255, 255);

// Two or three parallel chords of the fill disc.
void Hatch(cv::Mat& img, cv::Point2d c, double r, const cv::Scalar& colour) {
  constexpr int s = MapCanvas::kShift;
  constexpr double k = 1 << s;
  const double d = std::sqrt(0.5);
  for (double off : {-0.5, 0.0, 0.5}) {
    const double half = r * std::sqrt(1 - off * off);
    const cv::Point2d mid = c + cv::Point2d(off * r * d, off * r * d);
    const cv::Point2d dir(d * half, -d * half);
    cv::line(img, cv::Point(cvRound((mid.x - dir.x) * k), cvRound((mid.y - dir.y) * k)),
             cv::Point(cvRound((mid.x + dir.x) * k), cvRound((mid.y + dir.y) * k)), colour, 1, cv::LINE_AA, s);
  }
}
}  // namespace

cv::Mat RenderSemantic(const CombMap& map, const PictureOptions& options) {
  MapCanvas canvas(ExtentOf(map), options, cv::Scalar(255, 255, 255));
  constexpr int s = MapCanvas::kShift;
  const double ppm = canvas.px_per_mm();
  const double font_scale = FontScaleForHeight(0.26 * MedianRadius_mm(map) * ppm);

  DrawInBands(canvas, [&](MapCanvas& band) {
    cv::Mat& img = band.image();
    LabelPainter labels(font_scale);
    for (const Cell& c : map.cells) {
      if (!band.Visible(c.position_mm, c.radius_mm)) continue;
      const cv::Point centre = band.ToFixed(c.position_mm);
      const double r_px = c.radius_mm * ppm;
      if (!c.confirmed) {  // no class, confidence or labels until the map keeps the cell
        DrawDashedCircle(img, centre, band.ToFixedLength(c.radius_mm), kTentativeBgr, std::max(1, static_cast<int>(0.08 * r_px)), s);
        continue;
      }
      const Rgb fill = ClassColour(c.summary.predicted_class);
      cv::circle(img, centre, band.ToFixedLength(kFill * c.radius_mm), ClassColourBgr(c.summary.predicted_class),
                 cv::FILLED, cv::LINE_AA, s);
      // Edge ring: from the fill out to the cell radius.
      const double ring_mm = (1 - kFill) * c.radius_mm;
      cv::circle(img, centre, band.ToFixedLength(kFill * c.radius_mm + 0.5 * ring_mm), ClassColourBgr(c.last_observed_class),
                 std::max(1, static_cast<int>(std::lround(ring_mm * ppm))), cv::LINE_AA, s);
      const double ls_days = std::max(0.0, map.time_days - c.last_observed_days);
      const cv::Scalar ink = IsLight(fill) ? kBlack : kWhite;
      if (ls_days >= options.forecast_after_days) Hatch(img, band.ToPx(c.position_mm), kFill * r_px, ink);
      // Confidence: a black arc clockwise from the top, on the border between fill and edge.
      const double confidence = std::clamp(static_cast<double>(c.summary.confidence), 0.0, 1.0);
      if (confidence > 0) {
        const int r_arc = band.ToFixedLength(kFill * c.radius_mm);
        cv::ellipse(img, centre, cv::Size(r_arc, r_arc), -90, 0, 360 * confidence, kBlack,
                    std::max(1, static_cast<int>(std::lround(0.1 * r_px))), cv::LINE_AA, s);
      }
      if (2 * r_px >= options.label_min_cell_px && r_px > 0) {
        const cv::Point2d p = band.ToPx(c.position_mm);
        const double dy = 0.62 * labels.line_height() + 1;
        const cv::Scalar halo = IsLight(fill) ? kWhite : kBlack;
        labels.Draw(img, fmt::format("LS {}", static_cast<long long>(std::floor(ls_days))), p - cv::Point2d(0, dy), ink, halo);
        labels.Draw(img, fmt::format("E {:.1f}", c.summary.entropy_nats), p + cv::Point2d(0, dy), ink, halo);
      }
    }
  });

  Legend legend;
  legend.title = MapTitle("semantic map", map);
  legend.Heading("fill: predicted class");
  legend.AddClassColours();
  legend.Heading("cell marks");
  legend.Add([](cv::Mat& m, cv::Point p, int size) {
               cv::circle(m, p, size / 2 - 2, ClassColourBgr(ObservationClass::kLarva), 4, cv::LINE_AA);
             },
             "edge: last observed class");
  legend.Add([](cv::Mat& m, cv::Point p, int size) {
               cv::ellipse(m, p, cv::Size(size / 2, size / 2), -90, 0, 270, kBlack, 2, cv::LINE_AA);
             },
             "black arc: confidence (full = 1)");
  legend.Add([&](cv::Mat& m, cv::Point p, int size) {
               cv::circle(m, p, size / 2, cv::Scalar(200, 200, 200), cv::FILLED, cv::LINE_AA);
               Hatch(m, p, size / 2.0, kBlack);
             },
             fmt::format("hatched: forecast, unseen >= {:g} d", options.forecast_after_days));
  AddTentativeLegend(legend, map);
  legend.notes = {"LS: days since last observed (to map time)", "E: entropy of the belief over states (nats)",
                  "hive frame: x right, y down, mm"};
  return Compose(canvas, legend);
}

}  // namespace combmap::viewer
