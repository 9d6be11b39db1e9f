// Calibration statistics of a comb image (image_statistics.hpp): grey levels of interiors,
// walls and cappings, the open cells' radial profile, capping texture, edge width, noise,
// illumination falloff, JPEG blockiness and bee coverage, measured the same way on real marked
// images and on rendered tiles with their truth.

#include "combmap/eval/image_statistics.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "combmap/cell_truth.hpp"

namespace combmap::eval {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kProfileStepPx = 0.25;  // samples along a wall profile

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const double pos = q * (v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  std::nth_element(v.begin(), v.begin() + lo, v.end());
  const double a = v[lo];
  if (lo + 1 >= v.size()) return a;
  const double b = *std::min_element(v.begin() + lo + 1, v.end());
  return a + (pos - lo) * (b - a);
}

GreyStats StatsOf(const std::vector<double>& v) {
  GreyStats s;
  s.n = static_cast<long>(v.size());
  if (v.empty()) return s;
  s.median = Quantile(v, 0.5);
  s.iqr = Quantile(v, 0.75) - Quantile(v, 0.25);
  return s;
}

// Bilinear grey at a sub-pixel position (clamped to the image).
double Sample(const cv::Mat& g, double x, double y) {
  x = std::clamp(x, 0.0, g.cols - 1.001);
  y = std::clamp(y, 0.0, g.rows - 1.001);
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const double fx = x - x0, fy = y - y0;
  const auto* r0 = g.ptr<std::uint8_t>(y0);
  const auto* r1 = g.ptr<std::uint8_t>(y0 + 1);
  return (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) + fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]);
}

std::vector<double> NearestNeighbourDistancesPx(const std::vector<CalibrationCell>& cells) {
  std::vector<Eigen::Vector2d> centres;
  for (const auto& c : cells) centres.push_back(c.centre_px);
  return eval::NearestNeighbourDistancesPx(centres);
}

}  // namespace

double CellSpacingPx(const std::vector<CalibrationCell>& cells) {
  const std::vector<double> nn = NearestNeighbourDistancesPx(cells);
  return nn.empty() ? 0 : Quantile(nn, 0.5);
}

namespace {

// Lens distortion seen in the lattice: the median nearest-neighbour spacing of the cells far from
// the image centre (beyond 0.7 of the half diagonal) over that of the cells near it (within 0.35).
// Barrel distortion shrinks the corners' cells; a flat lattice gives 1.
std::optional<double> SpacingCornerRatio(const std::vector<CalibrationCell>& cells, int cols, int rows) {
  const Eigen::Vector2d centre(0.5 * cols, 0.5 * rows);
  const double half_diagonal = centre.norm();
  std::vector<double> inner, outer;
  const std::vector<double> nearest = NearestNeighbourDistancesPx(cells);
  for (std::size_t i = 0; i < nearest.size(); ++i) {
    const double best = nearest[i];
    const double r = (cells[i].centre_px - centre).norm() / half_diagonal;
    if (r < 0.35) inner.push_back(best);
    else if (r > 0.7) outer.push_back(best);
  }
  if (inner.size() < 5 || outer.size() < 5) return std::nullopt;
  return Quantile(outer, 0.5) / Quantile(inner, 0.5);
}

}  // namespace

namespace {

// Visits every pixel within `radius_px` of `c` inside the image.
template <class F>
void ForDisc(const cv::Mat& g, const Eigen::Vector2d& c, double radius_px, F&& f) {
  const int x0 = std::max(0, static_cast<int>(std::floor(c.x() - radius_px)));
  const int x1 = std::min(g.cols - 1, static_cast<int>(std::ceil(c.x() + radius_px)));
  const int y0 = std::max(0, static_cast<int>(std::floor(c.y() - radius_px)));
  const int y1 = std::min(g.rows - 1, static_cast<int>(std::ceil(c.y() + radius_px)));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const double r = std::hypot(x - c.x(), y - c.y());
      if (r <= radius_px) f(x, y, r);
    }
}

std::vector<double> InteriorPixels(const CalibrationImage& im, double radius_px, bool (*want)(CalibrationCellKind)) {
  std::vector<double> v;
  for (const auto& c : im.cells)
    if (want(c.kind)) ForDisc(im.grey, c.centre_px, radius_px, [&](int x, int y, double) { v.push_back(im.grey.at<std::uint8_t>(y, x)); });
  return v;
}

bool IsOpen(CalibrationCellKind k) { return k == CalibrationCellKind::kOpen; }
bool IsCappedAny(CalibrationCellKind k) { return IsCappedKind(k); }
bool IsBrood(CalibrationCellKind k) { return k == CalibrationCellKind::kCappedBrood; }
bool IsHoney(CalibrationCellKind k) { return k == CalibrationCellKind::kHoney; }
bool IsUnderBee(CalibrationCellKind k) { return k == CalibrationCellKind::kUnderBee; }

// A wall between two open neighbours seen from a's side: the profile from a's centre towards b.
struct HalfWall {
  bool ok = false;
  double half_at_px = 0;  // where the rise crosses half its height, from a
  double peak_at_px = 0, peak = 0;
};

HalfWall FindHalfWall(const cv::Mat& g, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  HalfWall w;
  const double d = (b - a).norm();
  const Eigen::Vector2d e = (b - a) / d;
  const int n = static_cast<int>(d / kProfileStepPx) + 1;
  std::vector<double> raw(n), p(n);
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector2d q = a + e * (k * kProfileStepPx);
    raw[k] = Sample(g, q.x(), q.y());
  }
  for (int k = 0; k < n; ++k) {  // binomial smoothing: the peak and the crossing not moved by noise
    double s = 0, ws = 0;
    for (int j = -2; j <= 2; ++j) {
      const int kk = std::clamp(k + j, 0, n - 1);
      const double wj = j == 0 ? 6 : std::abs(j) == 1 ? 4 : 1;
      s += wj * raw[kk], ws += wj;
    }
    p[k] = s / ws;
  }
  const int k_lo = static_cast<int>(0.3 * (n - 1)), k_hi = static_cast<int>(0.7 * (n - 1));
  const int k_peak = static_cast<int>(std::max_element(p.begin() + k_lo, p.begin() + k_hi + 1) - p.begin());
  std::vector<double> base_samples(p.begin() + static_cast<int>(0.1 * (n - 1)), p.begin() + static_cast<int>(0.25 * (n - 1)) + 1);
  const double base = Quantile(base_samples, 0.5), peak = p[k_peak];
  if (peak - base < 8) return w;  // no wall to speak of (a seam, a bee's leg)
  const double half = 0.5 * (base + peak);
  int k = k_peak;
  while (k > 0 && p[k] >= half) --k;
  if (k == 0) return w;
  w.ok = true;
  w.half_at_px = (k + (half - p[k]) / (p[k + 1] - p[k])) * kProfileStepPx;
  w.peak_at_px = k_peak * kProfileStepPx;
  w.peak = peak;
  return w;
}

// The blur of the mean rise: a + b erf((u - u0) / (sqrt(2) sigma)) + c u fitted by least squares
// around the half-height crossing (u = 0), from 0.08 spacing inside the cell to 0.04 spacing into
// the wall (about its middle); the linear term takes the interior's own gradual brightening, so
// that sigma is the step's blur and not the shading's. Grid search over sigma and u0.
double FitErfSigmaPx(const std::vector<double>& mean, int m, double spacing_px) {
  const int k0 = std::max(0, m - static_cast<int>(0.08 * spacing_px / kProfileStepPx));
  const int k1 = std::min(static_cast<int>(mean.size()) - 1, m + static_cast<int>(0.04 * spacing_px / kProfileStepPx));
  double best_sigma = 0, best_rss = std::numeric_limits<double>::infinity();
  Eigen::MatrixXd A(k1 - k0 + 1, 3);
  Eigen::VectorXd y(k1 - k0 + 1);
  for (int k = k0; k <= k1; ++k) y(k - k0) = mean[k];
  for (double sigma = 0.15; sigma <= 0.1 * spacing_px; sigma *= 1.03) {
    for (double u0 = -1.5; u0 <= 1.5; u0 += 0.125) {
      for (int k = k0; k <= k1; ++k) {
        const double u = (k - m) * kProfileStepPx;
        A.row(k - k0) << 1, std::erf((u - u0) / (std::sqrt(2.0) * sigma)), u;
      }
      const Eigen::Vector3d c = A.colPivHouseholderQr().solve(y);
      const double rss = (A * c - y).squaredNorm();
      if (c(1) > 0 && rss < best_rss) best_rss = rss, best_sigma = sigma;
    }
  }
  return best_sigma;
}

struct EdgeFigures {
  std::optional<double> width_mm, sigma_mm;
  int edges = 0;
};

// The walls between open neighbours: their levels (for the wall statistics and the illumination
// fit) and the mean rise from interior to wall, each aligned at its own half height.
EdgeFigures MeasureWalls(const CalibrationImage& im, double spacing_px, const ImageStatisticsOptions& o,
                         std::vector<WallSample>* walls) {
  const double W = 0.2 * spacing_px;  // profile window each side of the half-height crossing
  const int m = static_cast<int>(W / kProfileStepPx);
  std::vector<double> mean(2 * m + 1, 0.0);
  EdgeFigures out;
  for (std::size_t i = 0; i < im.cells.size(); ++i) {
    if (!IsOpen(im.cells[i].kind)) continue;
    for (std::size_t j = 0; j < im.cells.size(); ++j) {
      if (i == j || !IsOpen(im.cells[j].kind)) continue;
      const Eigen::Vector2d a = im.cells[i].centre_px, b = im.cells[j].centre_px;
      const double d = (b - a).norm();
      if (d < o.min_neighbour_spacing * spacing_px || d > o.max_neighbour_spacing * spacing_px) continue;
      const HalfWall hw = FindHalfWall(im.grey, a, b);
      if (!hw.ok) continue;
      const Eigen::Vector2d e = (b - a) / d;
      if (i < j) walls->push_back({a + e * hw.peak_at_px, hw.peak});
      if (hw.half_at_px - W < 0 || hw.half_at_px + W > d) continue;
      for (int k = -m; k <= m; ++k) {
        const Eigen::Vector2d q = a + e * (hw.half_at_px + k * kProfileStepPx);
        mean[k + m] += Sample(im.grey, q.x(), q.y());
      }
      ++out.edges;
    }
  }
  if (out.edges < 10) return out;
  for (double& v : mean) v /= out.edges;
  // Interior level just inside the wall, the wall's top just past the crossing.
  const int k_in = static_cast<int>(0.4 * m);
  const double base = std::accumulate(mean.begin(), mean.begin() + k_in + 1, 0.0) / (k_in + 1);
  const int top_end = std::min(2 * m, m + static_cast<int>(0.1 * spacing_px / kProfileStepPx));
  const int k_top = static_cast<int>(std::max_element(mean.begin() + m, mean.begin() + top_end + 1) - mean.begin());
  const double h = mean[k_top] - base;
  if (h <= 0) return out;
  out.sigma_mm = FitErfSigmaPx(mean, m, spacing_px) * im.scale_mm_per_px;
  const auto crossing = [&](double level, int from, int step) -> std::optional<double> {
    for (int k = from; k >= 0 && k + step >= 0 && k + step <= 2 * m; k += step) {
      const double a = mean[k], b = mean[k + step];
      if ((a - level) * (b - level) <= 0 && a != b) return (k + step * (level - a) / (b - a)) * kProfileStepPx;
    }
    return std::nullopt;
  };
  const auto x10 = crossing(base + 0.1 * h, m, -1), x90 = crossing(base + 0.9 * h, m, +1);
  if (x10 && x90) out.width_mm = (*x90 - *x10) * im.scale_mm_per_px;
  return out;
}

// Mean power spectrum of Hann-windowed square patches centred on the capped cells, radially
// binned; its log-log slope over the band.
std::optional<double> CappingSpectrumSlope(const CalibrationImage& im, double spacing_px, const ImageStatisticsOptions& o) {
  const int n = std::max(8, 2 * static_cast<int>(std::lround(0.28 * spacing_px)));
  cv::Mat hann;
  cv::createHanningWindow(hann, cv::Size(n, n), CV_32F);
  cv::Mat power = cv::Mat::zeros(n, n, CV_32F);
  int patches = 0;
  for (const auto& c : im.cells) {
    if (!IsCappedKind(c.kind)) continue;
    const int x0 = static_cast<int>(std::lround(c.centre_px.x())) - n / 2, y0 = static_cast<int>(std::lround(c.centre_px.y())) - n / 2;
    if (x0 < 0 || y0 < 0 || x0 + n > im.grey.cols || y0 + n > im.grey.rows) continue;
    cv::Mat patch;
    im.grey(cv::Rect(x0, y0, n, n)).convertTo(patch, CV_32F);
    patch -= cv::mean(patch)[0];
    patch = patch.mul(hann);
    cv::Mat spectrum, planes[2];
    cv::dft(patch, spectrum, cv::DFT_COMPLEX_OUTPUT);
    cv::split(spectrum, planes);
    power += planes[0].mul(planes[0]) + planes[1].mul(planes[1]);
    ++patches;
  }
  if (patches < 3) return std::nullopt;
  std::vector<double> sum(n, 0.0);
  std::vector<int> count(n, 0);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const int ky = y <= n / 2 ? y : y - n, kx = x <= n / 2 ? x : x - n;
      const int k = static_cast<int>(std::lround(std::hypot(kx, ky)));
      if (k < n) sum[k] += power.at<float>(y, x), ++count[k];
    }
  std::vector<double> lf, lp;
  const double df = 1.0 / (n * im.scale_mm_per_px);  // cycles/mm per bin
  for (int k = 1; k <= n / 2; ++k) {
    const double f = k * df;
    if (f < o.band_min_cycles_per_mm || f > o.band_max_cycles_per_mm || count[k] == 0 || sum[k] <= 0) continue;
    lf.push_back(std::log10(f));
    lp.push_back(std::log10(sum[k] / count[k]));
  }
  if (lf.size() < 3) return std::nullopt;
  const double mf = std::accumulate(lf.begin(), lf.end(), 0.0) / lf.size(), mp = std::accumulate(lp.begin(), lp.end(), 0.0) / lp.size();
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < lf.size(); ++i) sxy += (lf[i] - mf) * (lp[i] - mp), sxx += (lf[i] - mf) * (lf[i] - mf);
  return sxy / sxx;
}

// Immerkaer's mask [1 -2 1; -2 4 -2; 1 -2 1]: a high-pass that cancels every quadratic but
// x^2 y^2 (smooth shading), with gain 6 on white noise.
cv::Mat ImmerkaerResponse(const cv::Mat& grey) {
  cv::Mat f, r;
  grey.convertTo(f, CV_32F);
  const cv::Mat mask = (cv::Mat_<float>(3, 3) << 1, -2, 1, -2, 4, -2, 1, -2, 1);
  cv::filter2D(f, r, CV_32F, mask, {-1, -1}, 0, cv::BORDER_REPLICATE);
  return r;
}

// The response's median absolute value over the interiors of the cells `want` picks, as the sd
// of white noise. The response to an 8-bit image is an integer and the mask sums to 0: |R| in
// integer bins, the median interpolated within its bin (a grouped median), else low noise would
// come in steps of 0.25 grey levels.
std::optional<double> HighPassSd(const cv::Mat& r, const CalibrationImage& im, double radius_px, bool (*want)(CalibrationCellKind)) {
  std::vector<long> count;
  long n = 0;
  for (const auto& c : im.cells)
    if (want(c.kind))
      ForDisc(im.grey, c.centre_px, radius_px, [&](int x, int y, double) {
        if (x == 0 || y == 0 || x + 1 == im.grey.cols || y + 1 == im.grey.rows) return;
        const auto k = static_cast<std::size_t>(std::lround(std::abs(r.at<float>(y, x))));
        if (k >= count.size()) count.resize(k + 1, 0);
        ++count[k], ++n;
      });
  if (n < 100) return std::nullopt;
  const double half = 0.5 * n;
  long below = 0;
  std::size_t k = 0;
  while (below + count[k] < half) below += count[k++];
  const double lower = k == 0 ? 0 : k - 0.5;  // bin 0 holds |R| in [0, 0.5)
  const double width = k == 0 ? 0.5 : 1;
  return 1.4826 * (lower + width * (half - below) / count[k]) / 6;
}

struct Illumination {
  std::optional<double> corner_ratio, range;
};

// A quadratic in (u, v) = image coordinates scaled to [-1, 1], fitted to the wall levels.
Illumination FitIllumination(const std::vector<WallSample>& walls, int cols, int rows) {
  Illumination out;
  if (walls.size() < 12) return out;
  const auto basis = [](double u, double v) {
    Eigen::Matrix<double, 6, 1> b;
    b << 1, u, v, u * u, u * v, v * v;
    return b;
  };
  const auto uv = [&](const Eigen::Vector2d& p) {
    return Eigen::Vector2d(2 * p.x() / (cols - 1) - 1, 2 * p.y() / (rows - 1) - 1);
  };
  Eigen::MatrixXd A(walls.size(), 6);
  Eigen::VectorXd y(walls.size());
  for (std::size_t i = 0; i < walls.size(); ++i) {
    const Eigen::Vector2d q = uv(walls[i].at_px);
    A.row(i) = basis(q.x(), q.y()).transpose();
    y(i) = walls[i].level;
  }
  const Eigen::VectorXd c = A.colPivHouseholderQr().solve(y);
  const auto fit = [&](double u, double v) { return basis(u, v).dot(c); };
  const double centre = fit(0, 0);
  if (centre <= 0) return out;
  out.corner_ratio = 0.25 * (fit(-1, -1) + fit(1, -1) + fit(-1, 1) + fit(1, 1)) / centre;
  const Eigen::VectorXd at = A * c;
  out.range = (at.maxCoeff() - at.minCoeff()) / at.mean();
  return out;
}

double JpegBlockiness(const cv::Mat& g) {
  double on = 0, off = 0;
  long n_on = 0, n_off = 0;
  for (int y = 0; y + 1 < g.rows; ++y) {
    const auto* r = g.ptr<std::uint8_t>(y);
    const auto* r1 = g.ptr<std::uint8_t>(y + 1);
    const bool row_border = y % 8 == 7;
    for (int x = 0; x + 1 < g.cols; ++x) {
      const double dx = std::abs(r[x + 1] - r[x]), dy = std::abs(r1[x] - r[x]);
      (x % 8 == 7 ? on : off) += dx;
      ++(x % 8 == 7 ? n_on : n_off);
      (row_border ? on : off) += dy;
      ++(row_border ? n_on : n_off);
    }
  }
  return (n_on && off > 0) ? (on / n_on) / (off / n_off) : 1;
}

void RadialProfile(const CalibrationImage& im, double spacing_px, ImageStatistics* s) {
  std::array<double, kRadialBins> sum{};
  std::array<long, kRadialBins> count{};
  const double bin_px = 0.05 * spacing_px;
  for (const auto& c : im.cells)
    if (IsOpen(c.kind))
      ForDisc(im.grey, c.centre_px, kRadialBins * bin_px, [&](int x, int y, double r) {
        const int b = std::min(kRadialBins - 1, static_cast<int>(r / bin_px));
        sum[b] += im.grey.at<std::uint8_t>(y, x);
        ++count[b];
      });
  const double lo = s->open_interior.median, hi = s->wall.median;
  if (s->open_interior.n == 0 || s->wall.n == 0 || hi <= lo) return;
  for (int b = 0; b < kRadialBins; ++b)
    if (count[b]) s->radial_profile[b] = (sum[b] / count[b] - lo) / (hi - lo);
}

}  // namespace

bool ImageStatisticsOptions::IsValid(std::string* error) const {
  const auto fail = [&](const std::string& m) { if (error) *error = m; return false; };
  if (!(band_min_cycles_per_mm > 0)) return fail(fmt::format("band_min_cycles_per_mm {} must be > 0", band_min_cycles_per_mm));
  if (!(band_max_cycles_per_mm > band_min_cycles_per_mm))
    return fail(fmt::format("band_max_cycles_per_mm {} must exceed band_min_cycles_per_mm {}", band_max_cycles_per_mm, band_min_cycles_per_mm));
  if (!(interior_spacing > 0 && interior_spacing <= 0.4)) return fail(fmt::format("interior_spacing {} must be in (0, 0.4]", interior_spacing));
  if (!(min_neighbour_spacing > 0 && max_neighbour_spacing > min_neighbour_spacing))
    return fail(fmt::format("min_neighbour_spacing {} / max_neighbour_spacing {}: need 0 < min < max", min_neighbour_spacing, max_neighbour_spacing));
  return true;
}

CalibrationImage CalibrationImageOf(MarkedImage marks) {
  CalibrationImage im;
  im.grey = LoadMarkedImageGrey(&marks);
  im.name = marks.image_file.stem().string();
  im.source = "real: " + marks.format;
  im.scale_mm_per_px = ScaleMmPerPx(marks);
  im.open_cells_marked = marks.every_cell_marked;
  // The biorobotics images are bee-free by construction (bees removed), the COCO-like marks say
  // which cells are under bees; the brood-counter marks do not say.
  im.bees_marked = marks.every_cell_marked;
  for (const auto& c : marks.cells) {
    if (c.unclear) continue;  // neither open nor capped told: its statistics would blur both kinds
    const auto kind = c.hidden ? CalibrationCellKind::kUnderBee : c.capped ? CalibrationCellKind::kCapped : CalibrationCellKind::kOpen;
    im.cells.push_back({c.centre_px, kind});
  }
  return im;
}

CalibrationImage CalibrationImageOf(const Tile& tile, const cv::Mat& bee_mask, const std::string& name) {
  if (!tile.ground_truth) throw std::invalid_argument("tile " + name + ": no ground truth (only rendered tiles have one)");
  CalibrationImage im;
  im.name = name;
  im.source = fmt::format("sim: scan {} tile {}", tile.scan_id, tile.tile_index);
  im.grey = tile.image;
  im.scale_mm_per_px = tile.scale_mm_per_px;
  im.bees_marked = true;
  im.bee_mask = bee_mask;
  for (const auto& c : tile.ground_truth->cells) {
    auto kind = CalibrationCellKind::kOpen;
    if (c.visibility == CellVisibility::kHiddenByBee) kind = CalibrationCellKind::kUnderBee;
    else if (c.content == TrueCellContent::kHoney) kind = CalibrationCellKind::kHoney;
    else if (IsCapped(c.content)) kind = CalibrationCellKind::kCappedBrood;
    im.cells.push_back({c.centre_px, kind});
  }
  return im;
}

ImageStatistics MeasureImageStatistics(const CalibrationImage& im, const ImageStatisticsOptions& o) {
  std::string error;
  if (!o.IsValid(&error)) throw std::invalid_argument("calibration statistics: " + error);
  if (im.grey.empty() || im.grey.type() != CV_8UC1) throw std::invalid_argument("image " + im.name + ": no 8-bit grey image");
  if (!(im.scale_mm_per_px > 0)) throw std::invalid_argument("image " + im.name + ": no scale (mm per px)");
  if (im.cells.size() < 2) throw std::invalid_argument(fmt::format("image {}: {} marked cells, need at least 2", im.name, im.cells.size()));
  ImageStatistics s;
  s.name = im.name, s.source = im.source, s.scale_mm_per_px = im.scale_mm_per_px;
  s.spacing_px = CellSpacingPx(im.cells);
  s.spacing_mm = s.spacing_px * im.scale_mm_per_px;
  for (const auto& c : im.cells) {
    if (IsOpen(c.kind)) ++s.cells_open;
    else if (IsCappedKind(c.kind)) ++s.cells_capped;
    else ++s.cells_under_bee;
  }
  const double r_in = o.interior_spacing * s.spacing_px;
  const auto open_px = InteriorPixels(im, r_in, IsOpen);
  s.open_interior = StatsOf(open_px);
  s.capping = StatsOf(InteriorPixels(im, r_in, IsCappedAny));
  s.capping_brood = StatsOf(InteriorPixels(im, r_in, IsBrood));
  s.capping_honey = StatsOf(InteriorPixels(im, r_in, IsHoney));
  const EdgeFigures edge = MeasureWalls(im, s.spacing_px, o, &s.walls);
  s.edge_width_mm = edge.width_mm, s.blur_sigma_mm = edge.sigma_mm, s.edges = edge.edges;
  std::vector<double> wall_levels;
  for (const auto& w : s.walls) wall_levels.push_back(w.level);
  s.wall = StatsOf(wall_levels);
  const bool have_open = s.open_interior.n > 0 && s.wall.n > 0 && s.wall.median > s.open_interior.median;
  if (have_open) s.wall_open_ratio = s.wall.median / std::max(1.0, s.open_interior.median);
  if (have_open && s.capping.n) s.capping_normalised = (s.capping.median - s.open_interior.median) / (s.wall.median - s.open_interior.median);
  if (s.wall.n && s.capping.n) s.capping_wall_ratio = s.capping.median / s.wall.median;
  RadialProfile(im, s.spacing_px, &s);
  if (have_open) {
    const auto bright = std::count_if(open_px.begin(), open_px.end(), [&](double g) { return g > s.wall.median; });
    s.sheen_share = double(bright) / open_px.size();
  }
  s.capping_spectrum_slope = CappingSpectrumSlope(im, s.spacing_px, o);
  // Noise where the image should be flat: the open interiors, else (brood-counter) the cappings.
  const cv::Mat high_pass = ImmerkaerResponse(im.grey);
  s.noise_sigma = HighPassSd(high_pass, im, r_in, s.cells_open ? IsOpen : IsCappedAny);
  const double contrast = have_open ? s.wall.median - s.open_interior.median : 0;
  if (s.noise_sigma && have_open) s.noise_normalised = *s.noise_sigma / contrast;
  s.bee = StatsOf(InteriorPixels(im, r_in, IsUnderBee));
  if (s.bee.n && have_open) s.bee_normalised = (s.bee.median - s.open_interior.median) / contrast;
  const auto bee_fine = HighPassSd(high_pass, im, r_in, IsUnderBee);
  if (bee_fine && have_open) s.bee_fine_texture = *bee_fine / contrast;
  const Illumination ill = FitIllumination(s.walls, im.grey.cols, im.grey.rows);
  s.illumination_corner_ratio = ill.corner_ratio, s.illumination_range = ill.range;
  s.jpeg_blockiness = JpegBlockiness(im.grey);
  s.spacing_corner_ratio = SpacingCornerRatio(im.cells, im.grey.cols, im.grey.rows);
  if (im.bees_marked) s.bee_cell_share = double(s.cells_under_bee) / im.cells.size();
  if (!im.bee_mask.empty()) s.bee_pixel_share = double(cv::countNonZero(im.bee_mask)) / im.bee_mask.total();
  return s;
}

}  // namespace combmap::eval
