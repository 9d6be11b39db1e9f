// Spatial map (docs/method.md §4.8): where each cell is and how sure we are of it.
#include <Eigen/Eigenvalues>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <unordered_map>

#include "combmap/viewer/map_canvas.hpp"
#include "combmap/viewer/map_pictures.hpp"

namespace combmap::viewer {

namespace {
const cv::Scalar kMeasurement(190, 120, 40);  // BGR: steel blue
const cv::Scalar kEllipse(40, 40, 220);       // red
const cv::Scalar kEstimate(20, 20, 20);
const cv::Scalar kOutline(200, 200, 200);
const cv::Scalar kEdge(225, 225, 225);

void DrawCross(cv::Mat& img, cv::Point c, int half, const cv::Scalar& colour, int shift) {
  cv::line(img, c - cv::Point(half, 0), c + cv::Point(half, 0), colour, 1, cv::LINE_AA, shift);
  cv::line(img, c - cv::Point(0, half), c + cv::Point(0, half), colour, 1, cv::LINE_AA, shift);
}
}  // namespace

cv::Mat RenderSpatial(const CombMap& map, const PictureOptions& options) {
  MapCanvas canvas(ExtentOf(map), options, cv::Scalar(255, 255, 255));
  constexpr int s = MapCanvas::kShift;

  std::unordered_map<std::int64_t, std::size_t> index;
  index.reserve(map.cells.size());
  for (std::size_t i = 0; i < map.cells.size(); ++i) index[map.cells[i].id] = i;
  const int dot = std::max(1 << s, canvas.ToFixedLength(0.15));
  const int cross = std::max(2 << s, canvas.ToFixedLength(0.45));

  DrawInBands(canvas, [&](MapCanvas& band) {
    cv::Mat& img = band.image();
    for (const auto& [a, b] : map.edges) {
      auto ia = index.find(a), ib = index.find(b);
      if (ia == index.end() || ib == index.end()) continue;
      const Cell& ca = map.cells[ia->second];
      const Cell& cb = map.cells[ib->second];
      if (!band.Visible(ca.position_mm, ca.radius_mm) && !band.Visible(cb.position_mm, cb.radius_mm)) continue;
      cv::line(img, band.ToFixed(ca.position_mm), band.ToFixed(cb.position_mm), kEdge, 1, cv::LINE_AA, s);
    }
    for (const Cell& c : map.cells) {
      if (!band.Visible(c.position_mm, c.radius_mm)) continue;
      if (c.confirmed) {
        cv::circle(img, band.ToFixed(c.position_mm), band.ToFixedLength(c.radius_mm), kOutline, 1, cv::LINE_AA, s);
      } else {
        DrawDashedCircle(img, band.ToFixed(c.position_mm), band.ToFixedLength(c.radius_mm), kTentativeBgr, 1, s);
      }
    }
    for (const Cell& c : map.cells) {
      if (!band.Visible(c.position_mm, c.radius_mm)) continue;
      const cv::Point centre = band.ToFixed(c.position_mm);
      // 3 sigma along the covariance's principal axes; a cell measured once has none.
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(c.position_covariance_mm2);
      const Eigen::Vector2d lambda = eig.eigenvalues().cwiseMax(0);
      if (eig.info() == Eigen::Success && lambda.maxCoeff() > 0 && std::isfinite(lambda.maxCoeff())) {
        const Eigen::Vector2d major = eig.eigenvectors().col(1);
        const double angle_deg = std::atan2(major.y(), major.x()) * 180.0 / M_PI;
        const cv::Size axes(std::max(1, band.ToFixedLength(3 * std::sqrt(lambda(1)))),
                            std::max(1, band.ToFixedLength(3 * std::sqrt(lambda(0)))));
        cv::ellipse(img, centre, axes, angle_deg, 0, 360, kEllipse, 1, cv::LINE_AA, s);
      }
      DrawCross(img, centre, cross, kEstimate, s);
    }
    // The raw measurements last, on top: they are the data everything else is estimated from.
    for (const Cell& c : map.cells) {
      if (!band.Visible(c.position_mm, c.radius_mm + 1)) continue;
      for (const auto& m : c.measured_positions_mm) cv::circle(img, band.ToFixed(m), dot, kMeasurement, cv::FILLED, cv::LINE_AA, s);
    }
  });

  Legend legend;
  legend.title = MapTitle("spatial map", map);
  legend.Add([](cv::Mat& m, cv::Point p, int) { cv::circle(m, p, 2, kMeasurement, cv::FILLED, cv::LINE_AA); },
             "position measurement");
  legend.Add([](cv::Mat& m, cv::Point p, int size) { DrawCross(m, p, size / 3, kEstimate, 0); }, "estimated position");
  legend.Add([](cv::Mat& m, cv::Point p, int size) {
               cv::ellipse(m, p, cv::Size(size / 2, size / 4), 30, 0, 360, kEllipse, 1, cv::LINE_AA);
             },
             "3-sigma covariance ellipse");
  legend.Add([](cv::Mat& m, cv::Point p, int size) { cv::circle(m, p, size / 2, kOutline, 1, cv::LINE_AA); },
             "cell radius");
  legend.Add([](cv::Mat& m, cv::Point p, int size) {
               cv::line(m, p - cv::Point(size / 2, 0), p + cv::Point(size / 2, 0), cv::Scalar(180, 180, 180), 1, cv::LINE_AA);
             },
             "neighbours (map edges)");
  AddTentativeLegend(legend, map);
  legend.notes = {"hive frame: x right, y down, mm"};
  return Compose(canvas, legend);
}

}  // namespace combmap::viewer
