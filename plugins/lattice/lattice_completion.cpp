#include "lattice_completion.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <opencv2/imgproc.hpp>

#include "combmap/registration/cell_index.hpp"

namespace combmap::lattice {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kEvidenceSpacingPx = 16;  // the wall check runs where a cell is this far from the next
constexpr double kMaxEnclosingGapRad = 170.0 * kPi / 180.0;  // surrounding cells must not all lie in one half-plane
// Near the tile's border, the gaps that the out-of-view directions leave must each be under a right
// angle: bees along the border leave two narrow pieces beside the border's sector, a comb edge
// (frame, wax without cells) that meets the border leaves one piece as wide as its empty side in view.
constexpr double kMaxGapInViewRad = 90.0 * kPi / 180.0;
constexpr double kFlatPatch = 1e-3;         // a gradient patch with less spread shows nothing
constexpr double kMinWallFit = 0.1;         // flat wax and noise fit the outline nowhere, a cell's walls at least this
constexpr double kWorkerSpacingMm = 5.3;    // centre distance of worker cells: the scale the checks are sized by
constexpr double kEdgeSpacingPx = 32;       // the per-edge check runs where a cell is this far from the next
constexpr double kMinEdgeSpacingPx = 20;    // walls (~0.1 spacing) under 2 px wide are not resolved: no per-edge check
constexpr double kEdgeContrastFloor = 1;    // grey levels: a perfectly steady edge is not infinitely sure

// A cell of the completed tile: detected, or proposed in an earlier ring.
struct LatticeCell {
  Eigen::Vector2d centre_px{0, 0};
  double radius_px = 0;
  bool detected = true;              // a confident detection (score >= min_score), else proposed
  std::optional<LocalLattice> lattice;
  bool shown = true;                 // detected or grown by image evidence; false: located by geometry alone
};

// One predicted site, from one cell's lattice.
struct Prediction {
  Eigen::Vector2d site_px;
  int predictor = 0;                 // index into the cells
  Eigen::Vector2d a_px, b_px;        // the predictor's first two lattice vectors
};

// Predictions that agree on one site.
struct Site {
  Eigen::Vector2d sum_px{0, 0};
  int n = 0;
  std::vector<int> predictors;       // distinct cells
  Eigen::Vector2d a_px, b_px;
  double radius_px = 0;
  Eigen::Vector2d centre() const { return sum_px / n; }
};

registration::CellIndex IndexOf(const std::vector<LatticeCell>& cells) {
  std::vector<registration::CellPoint> points(cells.size());
  for (std::size_t i = 0; i < cells.size(); ++i) points[i].position_mm = cells[i].centre_px;  // px here
  return registration::CellIndex(std::move(points));
}

// The local lattice at cells[i] from its detected neighbours; nullopt with fewer than two.
std::optional<LocalLattice> FitLocalLattice(const std::vector<LatticeCell>& cells, const registration::CellIndex& index, int i,
                                            double min_px, double max_px, double tolerance) {
  const Eigen::Vector2d c = cells[i].centre_px;
  std::vector<Eigen::Vector2d> near;
  for (int j : index.WithinRadius(c, max_px)) {
    if (j == i || !cells[j].detected) continue;
    const Eigen::Vector2d v = cells[j].centre_px - c;
    if (v.norm() >= min_px) near.push_back(v);
  }
  if (near.size() < 2) return std::nullopt;
  const double nearest = near.front().norm();  // WithinRadius sorts by distance
  std::erase_if(near, [&](const Eigen::Vector2d& v) { return v.norm() > 1.25 * nearest; });
  if (near.size() < 2) return std::nullopt;
  // Orientation: the hexagonal lattice repeats every 60 degrees, so average exp(6i theta).
  double sx = 0, sy = 0;
  std::vector<double> lengths;
  for (const auto& v : near) {
    const double t = 6 * std::atan2(v.y(), v.x());
    sx += std::cos(t);
    sy += std::sin(t);
    lengths.push_back(v.norm());
  }
  std::nth_element(lengths.begin(), lengths.begin() + static_cast<std::ptrdiff_t>(lengths.size() / 2), lengths.end());
  LocalLattice l;
  l.centre_px = c;
  l.spacing_px = lengths[lengths.size() / 2];
  l.radius_px = cells[i].radius_px;
  const double theta0 = std::atan2(sy, sx) / 6;
  std::array<Eigen::Vector2d, 6> ideal;
  for (int k = 0; k < 6; ++k) ideal[k] = l.spacing_px * Eigen::Vector2d(std::cos(theta0 + k * kPi / 3), std::sin(theta0 + k * kPi / 3));
  for (const auto& v : near) {
    int best = 0;
    for (int k = 1; k < 6; ++k)
      if ((v - ideal[k]).norm() < (v - ideal[best]).norm()) best = k;
    if ((v - ideal[best]).norm() > 1.5 * tolerance * l.spacing_px) continue;  // not on this lattice (a dislocation)
    if (l.neighbour_present[best] && (v - ideal[best]).norm() >= (l.neighbour_px[best] - ideal[best]).norm()) continue;
    l.neighbour_px[best] = v;
    l.neighbour_present[best] = true;
  }
  // Missing neighbours: mirrored from the opposite one (keeps the local distortion), else the sum
  // of the two beside it (u_k = u_{k-1} + u_{k+1} on a hexagonal lattice), else ideal.
  for (int k = 0; k < 6; ++k) {
    if (l.neighbour_present[k]) continue;
    const int opposite = (k + 3) % 6, before = (k + 5) % 6, after = (k + 1) % 6;
    if (l.neighbour_present[opposite]) l.neighbour_px[k] = -l.neighbour_px[opposite];
    else if (l.neighbour_present[before] && l.neighbour_present[after]) l.neighbour_px[k] = l.neighbour_px[before] + l.neighbour_px[after];
    else l.neighbour_px[k] = ideal[k];
  }
  if (std::count(l.neighbour_present.begin(), l.neighbour_present.end(), true) < 2) return std::nullopt;
  return l;
}

double Ncc(const cv::Mat& a, const cv::Mat& b) {
  cv::Scalar ma, sa, mb, sb;
  cv::meanStdDev(a, ma, sa);
  cv::meanStdDev(b, mb, sb);
  if (sa[0] < kFlatPatch || sb[0] < kFlatPatch) return 0;
  return cv::mean((a - ma[0]).mul(b - mb[0]))[0] / (sa[0] * sb[0]);
}

// The outline of one cell's walls: a hexagon whose edges lie half a spacing from the centre,
// across each of the six neighbour directions, drawn 2 px wide on a patch 1.6 spacings wide.
cv::Mat WallOutline(const Eigen::Vector2d& a, int side) {
  cv::Mat outline = cv::Mat::zeros(side, side, CV_32F);
  const double corner_px = 0.5 * a.norm() / std::cos(kPi / 6);
  const double first_corner = std::atan2(a.y(), a.x()) + kPi / 6;  // corners lie between neighbour directions
  std::vector<cv::Point> corners;
  for (int k = 0; k < 6; ++k) {
    const double t = first_corner + k * kPi / 3;
    corners.emplace_back(cvRound(side / 2.0 + corner_px * std::cos(t)), cvRound(side / 2.0 + corner_px * std::sin(t)));
  }
  cv::polylines(outline, corners, true, cv::Scalar(1), 2, cv::LINE_AA);
  return outline;
}

// Sites predicted by `cells` (those the image shows, or with `hidden_too` every located cell) that
// no cell occupies yet, grouped where the predictions agree.
std::vector<Site> PredictSites(const std::vector<LatticeCell>& cells, const registration::CellIndex& index, double tolerance,
                               bool hidden_too) {
  std::vector<Prediction> predictions;
  for (std::size_t i = 0; i < cells.size(); ++i) {
    const auto& l = cells[i].lattice;
    if (!l || !(cells[i].shown || hidden_too)) continue;
    for (int k = 0; k < 6; ++k) {
      if (l->neighbour_present[k]) continue;
      const Eigen::Vector2d site = l->centre_px + l->neighbour_px[k];
      if (index.Nearest(site, tolerance * l->spacing_px) >= 0) continue;  // some cell is there
      predictions.push_back({site, static_cast<int>(i), l->neighbour_px[0], l->neighbour_px[1]});
    }
  }
  std::vector<Site> sites;
  for (const auto& p : predictions) {
    const double radius = tolerance * cells[p.predictor].lattice->spacing_px;
    Site* into = nullptr;
    for (auto& s : sites)
      if ((s.centre() - p.site_px).norm() < radius) {
        into = &s;
        break;
      }
    if (!into) {
      into = &sites.emplace_back();
      into->a_px = p.a_px;
      into->b_px = p.b_px;
      into->radius_px = cells[p.predictor].radius_px;
    }
    into->sum_px += p.site_px;
    ++into->n;
    if (std::find(into->predictors.begin(), into->predictors.end(), p.predictor) == into->predictors.end())
      into->predictors.push_back(p.predictor);
  }
  return sites;
}

// True when no angular gap between the directions `angles` (rad) reaches max_gap_rad.
bool WidestGapBelow(std::vector<double> angles, double max_gap_rad) {
  if (angles.size() < 2) return false;
  std::sort(angles.begin(), angles.end());
  double widest = 2 * kPi - (angles.back() - angles.front());
  for (std::size_t k = 1; k < angles.size(); ++k) widest = std::max(widest, angles[k] - angles[k - 1]);
  return widest < max_gap_rad;
}

// True when the detected predictors surround the site: no half-plane through it holds them all.
bool Surrounded(const Site& s, const std::vector<LatticeCell>& cells) {
  std::vector<double> angles;
  for (int p : s.predictors) {
    if (!cells[p].detected) continue;
    const Eigen::Vector2d d = cells[p].centre_px - s.centre();
    angles.push_back(std::atan2(d.y(), d.x()));
  }
  return WidestGapBelow(std::move(angles), kMaxEnclosingGapRad);
}

int DetectedPredictors(const Site& s, const std::vector<LatticeCell>& cells) {
  return static_cast<int>(std::count_if(s.predictors.begin(), s.predictors.end(), [&](int p) { return cells[p].detected; }));
}

Detection ProposedCell(const Eigen::Vector2d& centre, double radius, bool seen, float score) {
  Detection d;
  d.centre_px = centre;
  d.radius_px = radius;
  d.box_px = cv::Rect2d(centre.x() - radius, centre.y() - radius, 2 * radius, 2 * radius);
  d.detection_class = seen ? DetectionClass::kFullyVisible : DetectionClass::kPartiallyOccluded;
  d.score = score;
  d.source = DetectionSource::kLattice;
  return d;
}

}  // namespace

bool LatticeOptions::IsValid(std::string* error) const {
  if (max_spacing_mm <= min_spacing_mm) {
    *error = fmt::format("max_spacing_mm = {} must be greater than min_spacing_mm = {}", max_spacing_mm, min_spacing_mm);
    return false;
  }
  return true;
}

namespace {

// The gradient magnitude divided by its RMS over one cell: a capping's faint walls then weigh like
// the dark rim of an open cell beside it, which would otherwise win every outline fit nearby.
cv::Mat LocallyNormalised(const cv::Mat& magnitude) {
  const int window = static_cast<int>(kEvidenceSpacingPx) | 1;
  cv::Mat mean_square, rms;
  cv::boxFilter(magnitude.mul(magnitude), mean_square, CV_32F, cv::Size(window, window));
  cv::sqrt(mean_square, rms);
  return magnitude / (rms + kFlatPatch);
}

}  // namespace

cv::Mat WallEvidenceImage(const cv::Mat& image, double scale_mm_per_px, double* factor) {
  // Resampled both ways: a low-resolution image (cells under 16 px apart) is enlarged, so the
  // outline is drawn at the size the check was designed for.
  *factor = kEvidenceSpacingPx * scale_mm_per_px / kWorkerSpacingMm;
  cv::Mat small, gx, gy, magnitude;
  image.convertTo(small, CV_32F);
  if (*factor != 1) cv::resize(small, small, cv::Size(), *factor, *factor, *factor < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  cv::GaussianBlur(small, small, cv::Size(), 0.8);
  cv::Sobel(small, gx, CV_32F, 1, 0);
  cv::Sobel(small, gy, CV_32F, 0, 1);
  cv::magnitude(gx, gy, magnitude);
  return LocallyNormalised(magnitude);
}

double WallEvidence(const cv::Mat& gradient, const Eigen::Vector2d& site_px, const Eigen::Vector2d& a_px, const Eigen::Vector2d& b_px) {
  const int side = static_cast<int>(std::lround(1.6 * a_px.norm())) | 1;
  const cv::Mat outline = WallOutline(a_px, side);
  const auto fit = [&](const Eigen::Vector2d& at) {
    cv::Mat patch;
    cv::getRectSubPix(gradient, cv::Size(side, side), cv::Point2f(static_cast<float>(at.x()), static_cast<float>(at.y())), patch, CV_32F);
    return Ncc(outline, patch);
  };
  // Walls fit anywhere on textured wax a little; a cell's walls fit at its centre better than
  // half a cell away in any lattice direction (where the outline would cross the cell).
  double best_shifted = -1;
  for (const Eigen::Vector2d& v : {a_px, b_px, Eigen::Vector2d(b_px - a_px), Eigen::Vector2d(-a_px), Eigen::Vector2d(-b_px),
                                   Eigen::Vector2d(a_px - b_px)})
    best_shifted = std::max(best_shifted, fit(site_px + 0.5 * v));
  const double centred = fit(site_px);
  // Flat wax and noise fit nowhere: the outline must also fit at the centre by itself.
  return std::min(centred - kMinWallFit, centred - best_shifted);
}

namespace {

// The grey level at p (bilinear); the nearest border pixel's beyond the image.
double Bilinear(const cv::Mat& grey, const Eigen::Vector2d& p) {
  const double px = std::clamp(p.x(), 0.0, grey.cols - 1.001), py = std::clamp(p.y(), 0.0, grey.rows - 1.001);
  const int x = static_cast<int>(px), y = static_cast<int>(py);
  const double fx = px - x, fy = py - y;
  const float* r0 = grey.ptr<float>(y);
  const float* r1 = grey.ptr<float>(y + 1);
  return (1 - fy) * ((1 - fx) * r0[x] + fx * r0[x + 1]) + fy * ((1 - fx) * r1[x] + fx * r1[x + 1]);
}

}  // namespace

cv::Mat EdgeEvidenceImage(const cv::Mat& image, double scale_mm_per_px, double* factor) {
  *factor = kEdgeSpacingPx * scale_mm_per_px / kWorkerSpacingMm;
  cv::Mat grey;
  image.convertTo(grey, CV_32F);
  if (*factor != 1) cv::resize(grey, grey, cv::Size(), *factor, *factor, *factor < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  cv::GaussianBlur(grey, grey, cv::Size(), 0.7);
  return grey;
}

std::array<double, 6> EdgeWallContrast(const cv::Mat& grey, const Eigen::Vector2d& site_px, const Eigen::Vector2d& a_px,
                                       const Eigen::Vector2d& b_px) {
  const std::array<Eigen::Vector2d, 6> u{a_px, b_px, Eigen::Vector2d(b_px - a_px), Eigen::Vector2d(-a_px), Eigen::Vector2d(-b_px),
                                         Eigen::Vector2d(a_px - b_px)};
  std::array<double, 6> t{};
  for (int k = 0; k < 6; ++k) {
    const double spacing = u[k].norm();
    const Eigen::Vector2d n = u[k] / spacing, along(-n.y(), n.x());
    const Eigen::Vector2d mid = site_px + 0.5 * u[k];
    // The wall line against the cell's inside next to it, at points along the edge's middle
    // (the corners, where three walls meet, are left out).
    std::array<double, 5> contrast{};
    int k_along = 0;
    for (double x : {-0.2, -0.1, 0.0, 0.1, 0.2}) {
      const Eigen::Vector2d p = mid + x * spacing * along;
      double wall = 0, inside = 0;
      for (double d : {-0.04, 0.0, 0.04}) wall += Bilinear(grey, p + d * spacing * n) / 3;
      for (double d : {-0.28, -0.22, -0.16}) inside += Bilinear(grey, p + d * spacing * n) / 3;
      contrast[k_along++] = wall - inside;
    }
    double mean = 0, var = 0;
    for (double c : contrast) mean += c / contrast.size();
    for (double c : contrast) var += (c - mean) * (c - mean) / (contrast.size() - 1);
    // A wall is one line along the whole edge: its contrast is steady there; wax mottle, a bee's
    // stripes and hair vary along it.
    t[k] = mean / ((std::sqrt(var) + kEdgeContrastFloor) / std::sqrt(static_cast<double>(contrast.size())));
  }
  return t;
}

int WallEdges(const std::array<double, 6>& contrast_t, double min_t) {
  std::array<double, 6> sorted = contrast_t;
  std::sort(sorted.begin(), sorted.end());
  // A cell's walls are all lighter than its inside (open) or all darker (capped, honey): the
  // edges count with the sign most of them share.
  const double sign = sorted[2] + sorted[3] >= 0 ? 1 : -1;
  return static_cast<int>(std::count_if(contrast_t.begin(), contrast_t.end(), [&](double t) { return sign * t > min_t; }));
}

namespace {

// How far a ray from `site` in direction `theta` runs before it leaves `tile` (px).
double DistanceToBorder(const Eigen::Vector2d& site, double theta, const cv::Rect2d& tile) {
  const double dx = std::cos(theta), dy = std::sin(theta);
  double t = std::numeric_limits<double>::infinity();
  if (dx > 1e-9) t = std::min(t, (tile.x + tile.width - site.x()) / dx);
  if (dx < -1e-9) t = std::min(t, (tile.x - site.x()) / dx);
  if (dy > 1e-9) t = std::min(t, (tile.y + tile.height - site.y()) / dy);
  if (dy < -1e-9) t = std::min(t, (tile.y - site.y()) / dy);
  return std::max(0.0, t);
}

// The widest angular gap between `angles` (rad) that runs through directions in view: a
// direction whose ray leaves the tile within out_of_view_px looks at what the tile does not show
// (the comb may go on there), so it splits a gap instead of widening it. On a 1-degree grid.
double WidestGapInView(const std::vector<double>& angles, const Eigen::Vector2d& site, const cv::Rect2d& tile, double out_of_view_px) {
  constexpr int kBins = 360;
  std::array<bool, kBins> open{};
  for (int b = 0; b < kBins; ++b) open[b] = DistanceToBorder(site, (b + 0.5) * 2 * kPi / kBins, tile) >= out_of_view_px;
  for (double a : angles) open[static_cast<int>(std::floor((a + 2 * kPi) / (2 * kPi) * kBins)) % kBins] = false;
  int widest = 0, run = 0;
  for (int b = 0; b < 2 * kBins; ++b) {  // twice round: a run may wrap past 0
    run = open[b % kBins] ? std::min(run + 1, kBins) : 0;
    widest = std::max(widest, run);
  }
  return (widest + 1) * 2 * kPi / kBins;  // a run of free bins between two cells' bins spans one bin more
}

// True when the detected cells within radius_px of the site surround it: no half-plane through
// it holds them all (a site beyond the comb's last row has them all on one side). With
// out_of_view_px > 0 a site that near the tile's border is judged on the directions in view only:
// the tile is a window on a comb that goes on, but a frame or wood in view still leaves a gap.
bool EnclosedByDetections(const Eigen::Vector2d& site, const registration::CellIndex& detected, double radius_px, const cv::Rect2d& tile,
                          double out_of_view_px) {
  std::vector<double> angles;
  for (int j : detected.WithinRadius(site, radius_px)) {
    const Eigen::Vector2d d = detected.points()[j].position_mm - site;  // px here
    angles.push_back(std::atan2(d.y(), d.x()));
  }
  const double to_border = std::min({site.x() - tile.x, site.y() - tile.y, tile.x + tile.width - site.x(), tile.y + tile.height - site.y()});
  if (out_of_view_px <= 0 || to_border >= out_of_view_px) return WidestGapBelow(std::move(angles), kMaxEnclosingGapRad);
  return angles.size() >= 2 && WidestGapInView(angles, site, tile, out_of_view_px) < kMaxGapInViewRad;
}

// The confident detections (score >= min_score) as lattice cells, each with its local lattice.
// Weaker ones neither anchor nor occupy a site: the lattice may confirm them (LiftWeakDetections).
std::vector<LatticeCell> AnchoredCells(const std::vector<Detection>& detections, double min_px, double max_px, const LatticeOptions& o) {
  std::vector<LatticeCell> cells;
  for (const auto& d : detections)
    if (d.score >= o.min_score) cells.push_back({d.centre_px, d.radius_px, true, std::nullopt, true});
  const auto index = IndexOf(cells);
  for (std::size_t i = 0; i < cells.size(); ++i)
    cells[i].lattice = FitLocalLattice(cells, index, static_cast<int>(i), min_px, max_px, o.site_tolerance);
  return cells;
}

// After a ring: which of their six sites a cell now occupies, for the new cells and the detected ones.
void MarkOccupiedNeighbours(std::vector<LatticeCell>& cells, const std::vector<int>& added, double tolerance) {
  const auto grown = IndexOf(cells);
  const auto mark = [&](LocalLattice& l, bool keep) {
    for (int n = 0; n < 6; ++n)
      l.neighbour_present[n] = (keep && l.neighbour_present[n]) || grown.Nearest(l.centre_px + l.neighbour_px[n], tolerance * l.spacing_px) >= 0;
  };
  for (int k : added)
    if (cells[k].lattice) mark(*cells[k].lattice, false);
  for (auto& cell : cells)
    if (cell.lattice && cell.detected) mark(*cell.lattice, true);
}

// A proposed cell on a weak detection (score < min_score) is that detection, confirmed: its score
// is lifted to proposal_score instead of a second cell being added, and the proposal takes the
// detection's centre, so that whoever reads both outputs sees one cell (before, `combmap eval
// real` counted the two, 0.1 spacing apart, as two located cells). The other proposed cells the
// image shows are appended to `out.cells`.
void LiftWeakDetections(Completion& out, double site_px, const LatticeOptions& o) {
  const std::size_t detections = out.cells.size();
  for (Detection& p : out.proposed) {
    int weak = -1;
    double nearest = site_px;
    for (std::size_t i = 0; i < detections; ++i) {
      const double d = (out.cells[i].centre_px - p.centre_px).norm();
      if (out.cells[i].score < o.min_score && d < nearest) {
        nearest = d;
        weak = static_cast<int>(i);
      }
    }
    if (weak >= 0) {
      out.cells[weak].score = std::max(out.cells[weak].score, static_cast<float>(o.proposal_score));
      p.centre_px = out.cells[weak].centre_px;
      p.box_px = cv::Rect2d(p.centre_px.x() - p.radius_px, p.centre_px.y() - p.radius_px, 2 * p.radius_px, 2 * p.radius_px);
    } else if (p.detection_class == DetectionClass::kFullyVisible) {
      out.cells.push_back(p);
    }
  }
}

// True when a cell may stand at c: inside the tile, and not too close to a cell to be another
// one, nor to a site accepted in this ring.
bool Vacant(const Eigen::Vector2d& c, double spacing, const std::vector<LatticeCell>& cells, const registration::CellIndex& index,
            const std::vector<int>& added, const cv::Rect2d& inside, double tolerance) {
  if (!inside.contains(cv::Point2d(c.x(), c.y()))) return false;
  if (index.Nearest(c, (1 - tolerance) * spacing) >= 0) return false;
  for (int k : added)
    if ((cells[k].centre_px - c).norm() < (1 - tolerance) * spacing) return false;
  return true;
}

// Adds the cell at site s, with the lattice of the cell that first predicted it, to the cells and
// to the proposals: seen (the image shows its walls) or located by geometry alone.
void Propose(const Site& s, bool seen, std::vector<LatticeCell>& cells, std::vector<int>& added, Completion& out, const LatticeOptions& o) {
  LatticeCell proposed{s.centre(), s.radius_px, false, cells[s.predictors.front()].lattice, seen};
  proposed.lattice->centre_px = proposed.centre_px;
  proposed.lattice->neighbour_present.fill(false);
  cells.push_back(proposed);
  added.push_back(static_cast<int>(cells.size()) - 1);
  out.proposed.push_back(ProposedCell(proposed.centre_px, s.radius_px, seen, static_cast<float>(o.proposal_score)));
}

// Rings located by geometry alone (max_geometry_rings): a patch under bees is filled from its
// rim. Every located cell predicts; a site needs geometry_growth_support of them to agree and
// the detected cells within max_patch_radius_mm to surround it (inside the comb: never beyond
// its last detected row). These cells are not seen: they go to `proposed` only.
void GrowHidden(std::vector<LatticeCell>& cells, const registration::CellIndex& detected, double enclosure_px, const cv::Rect2d& inside,
                double out_of_view_px, Completion& out, const LatticeOptions& o) {
  for (int ring = 0; ring < o.max_geometry_rings; ++ring) {
    const auto index = IndexOf(cells);
    std::vector<int> added;
    for (const Site& s : PredictSites(cells, index, o.site_tolerance, true)) {
      const Eigen::Vector2d c = s.centre();
      if (static_cast<int>(s.predictors.size()) < o.geometry_growth_support) continue;
      if (!Vacant(c, s.a_px.norm(), cells, index, added, inside, o.site_tolerance)) continue;
      if (!EnclosedByDetections(c, detected, enclosure_px, inside, out_of_view_px)) continue;
      Propose(s, false, cells, added, out, o);
    }
    if (added.empty()) break;
    MarkOccupiedNeighbours(cells, added, o.site_tolerance);
  }
}

}  // namespace

Completion CompleteLattice(const cv::Mat& image, double scale_mm_per_px, const std::vector<Detection>& detections,
                           const LatticeOptions& o) {
  Completion out;
  out.cells = detections;
  if (!o.enabled || image.empty() || detections.empty() || !(scale_mm_per_px > 0)) return out;
  std::vector<LatticeCell> cells =
      AnchoredCells(detections, o.min_spacing_mm / scale_mm_per_px, o.max_spacing_mm / scale_mm_per_px, o);
  const auto detected = IndexOf(cells);
  double factor = 1;
  const cv::Mat gradient = WallEvidenceImage(image, scale_mm_per_px, &factor);
  double edge_factor = 1;  // the per-edge check's image only where it is on (off by default)
  const cv::Mat grey = o.min_wall_edges > 0 ? EdgeEvidenceImage(image, scale_mm_per_px, &edge_factor) : cv::Mat();
  const double enclosure_px = o.max_patch_radius_mm / scale_mm_per_px;
  const double out_of_view_px = o.out_of_view_mm / scale_mm_per_px;
  const cv::Rect2d inside(0, 0, image.cols, image.rows);
  for (int ring = 0; ring <= o.max_rings; ++ring) {
    const auto index = IndexOf(cells);
    std::vector<int> added;
    for (const Site& s : PredictSites(cells, index, o.site_tolerance, false)) {
      const Eigen::Vector2d c = s.centre();
      const double spacing = s.a_px.norm();
      if (!Vacant(c, spacing, cells, index, added, inside, o.site_tolerance)) continue;
      // Walls in view: the cell is seen (open, capped or honey); wood, flat wax and bees show none.
      const bool room = c.x() >= spacing && c.y() >= spacing && c.x() < image.cols - spacing && c.y() < image.rows - spacing;
      const bool by_image = room && static_cast<int>(s.predictors.size()) >= o.min_growth_support &&
                            WallEvidence(gradient, c * factor, s.a_px * factor, s.b_px * factor) >= o.evidence_threshold &&
                            EnclosedByDetections(c, detected, enclosure_px, inside, 0) &&
                            (o.min_wall_edges == 0 || spacing < kMinEdgeSpacingPx ||
                             WallEdges(EdgeWallContrast(grey, c * edge_factor, s.a_px * edge_factor, s.b_px * edge_factor), o.wall_edge_t) >=
                                 o.min_wall_edges);
      const bool by_geometry = DetectedPredictors(s, cells) >= o.min_support && Surrounded(s, cells);
      if (!by_image && !by_geometry) continue;
      // A cell nothing shows grows nothing in these rings (only in GrowHidden's).
      Propose(s, by_image, cells, added, out, o);
    }
    if (added.empty()) break;
    MarkOccupiedNeighbours(cells, added, o.site_tolerance);
  }
  LiftWeakDetections(out, o.site_tolerance * kWorkerSpacingMm / scale_mm_per_px, o);
  // After the lift: a weak detection under a bee is not made a seen cell by geometry that far from detections.
  GrowHidden(cells, detected, enclosure_px, inside, out_of_view_px, out, o);
  return out;
}

StageInfo LatticeCompletion::Info() {
  return {.name = "lattice.complete",
          .summary = "fits the comb's local hexagonal lattice to a tile's cells and proposes the cells no detector found",
          .yaml_example = "id: lattice\n"
                          "stage: lattice.complete\n"
                          "inputs: {tile: gantry/tile, detections: detect/detections}\n"
                          "params: {min_score: 0.4, min_support: 3, evidence_threshold: 0, max_patch_radius_mm: 30, max_rings: 6}",
          .inputs = {kTile, kDetections},
          .outputs = {kCompleted, kProposed}};
}

LatticeCompletion::LatticeCompletion(const Options& options, const StageContext& context)
    : options_(options), context_(context) {}

void LatticeCompletion::Process(const Inputs& in, Outputs& out) {
  const Tile& tile = *in.Get(kTile);
  const Detections& found = *in.Get(kDetections);
  auto completion = CompleteLattice(tile.image, tile.scale_mm_per_px, found.cells, options_);
  Detections cells, proposed;
  cells.key = proposed.key = found.key;
  cells.scale_mm_per_px = proposed.scale_mm_per_px = found.scale_mm_per_px;
  cells.cells = std::move(completion.cells);
  proposed.cells = std::move(completion.proposed);
  // What the stages after it pay for: every detection out is described (and may be classified).
  if (context_.metrics) {
    const auto added = std::count_if(cells.cells.begin(), cells.cells.end(),
                                     [](const Detection& d) { return d.source == DetectionSource::kLattice; });
    context_.metrics->Add("detections_in", static_cast<double>(found.cells.size()));
    context_.metrics->Add("detections_added", static_cast<double>(added));
  }
  out.Emit(kCompleted, std::move(cells));
  out.Emit(kProposed, std::move(proposed));
}

}  // namespace combmap::lattice
