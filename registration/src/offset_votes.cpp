#include "combmap/registration/offset_votes.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace combmap::registration {

namespace {
constexpr int kMaxBinsPerSide = 2001;  // a 4 M-bin histogram at most
}

bool OffsetVoteOptions::IsValid(std::string* error) const {
  if (2 * search_radius_mm / bin_mm + 1 > kMaxBinsPerSide) {
    if (error)
      *error = fmt::format("search_radius_mm = {} over bin_mm = {} gives more than {} bins a side: use a larger bin",
                           search_radius_mm, bin_mm, kMaxBinsPerSide);
    return false;
  }
  return true;
}

OffsetVotes::OffsetVotes(const OffsetVoteOptions& options) : options_(options) {
  std::string error;
  if (!ValidateOptions(options_, &error)) throw std::invalid_argument("OffsetVotes: " + error);
  bins_per_side_ = 2 * static_cast<int>(std::ceil(options_.search_radius_mm / options_.bin_mm)) + 1;
  histogram_.assign(static_cast<std::size_t>(bins_per_side_) * bins_per_side_, 0.0);
}

void OffsetVotes::Add(const CellIndex& fixed, const std::vector<CellPoint>& moving) {
  const double r = options_.search_radius_mm;
  std::vector<double> weights;
  for (const CellPoint& m : moving) {
    const std::vector<int> near = fixed.WithinRadius(m.position_mm, r);
    if (near.empty()) continue;
    weights.assign(near.size(), 1.0);
    double best = 1e300;
    if (m.descriptor) {
      for (std::size_t k = 0; k < near.size(); ++k) {
        const CellPoint& f = fixed.points()[near[k]];
        weights[k] = f.descriptor ? CosineDistance(*m.descriptor, *f.descriptor) : 1.0;
        best = std::min(best, weights[k]);
      }
      // Softmax of -distance / T, shifted by the best distance for range.
      for (double& w : weights) w = std::exp(-(w - best) / options_.descriptor_temperature);
    }
    double sum = 0;
    for (double w : weights) sum += w;
    for (std::size_t k = 0; k < near.size(); ++k)
      Splat(fixed.points()[near[k]].position_mm - m.position_mm, weights[k] / sum);
    total_ += 1;
  }
}

void OffsetVotes::AddShift(const Eigen::Vector2d& shift_mm, double weight) {
  if (!(weight > 0) || !shift_mm.allFinite() || shift_mm.norm() > options_.search_radius_mm) return;
  Splat(shift_mm, weight);
  total_ += 1;
}

// Bilinear split over the four nearest bins keeps the centroid unbiased by the binning.
void OffsetVotes::Splat(const Eigen::Vector2d& t, double weight) {
  const int half = bins_per_side_ / 2;
  const double fx = half + t.x() / options_.bin_mm, fy = half + t.y() / options_.bin_mm;
  const int x0 = static_cast<int>(std::floor(fx)), y0 = static_cast<int>(std::floor(fy));
  const double ax = fx - x0, ay = fy - y0;
  for (int dy = 0; dy < 2; ++dy)
    for (int dx = 0; dx < 2; ++dx) {
      const int x = x0 + dx, y = y0 + dy;
      if (x < 0 || y < 0 || x >= bins_per_side_ || y >= bins_per_side_) continue;
      histogram_[static_cast<std::size_t>(y) * bins_per_side_ + x] += weight * (dx ? ax : 1 - ax) * (dy ? ay : 1 - ay);
    }
}

std::optional<OffsetPeak> OffsetVotes::Peak() const {
  if (total_ <= 0) return std::nullopt;
  const int n = bins_per_side_, half = n / 2;
  const cv::Mat raw(n, n, CV_64F, const_cast<double*>(histogram_.data()));
  cv::Mat smooth;
  const double sigma_bins = options_.smoothing_mm / options_.bin_mm;
  if (sigma_bins > 0)
    cv::GaussianBlur(raw, smooth, cv::Size(), sigma_bins, sigma_bins, cv::BORDER_CONSTANT);
  else
    smooth = raw.clone();
  cv::Point best_at;
  double best = 0;
  cv::minMaxLoc(smooth, nullptr, &best, nullptr, &best_at);
  OffsetPeak peak;
  peak.votes = best;
  peak.total_votes = total_;
  // Runner-up: the best value far enough away to be another hypothesis (an alias).
  const double exclusion_bins = options_.alias_exclusion_mm / options_.bin_mm;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const double dx = x - best_at.x, dy = y - best_at.y;
      if (dx * dx + dy * dy >= exclusion_bins * exclusion_bins)
        peak.runner_up_votes = std::max(peak.runner_up_votes, smooth.at<double>(y, x));
    }
  // Refine: the centroid of the raw votes within two smoothing sigmas (one bin at least).
  const int reach = std::max(1, static_cast<int>(std::ceil(2 * sigma_bins)));
  double sw = 0, sx = 0, sy = 0;
  for (int y = std::max(0, best_at.y - reach); y <= std::min(n - 1, best_at.y + reach); ++y)
    for (int x = std::max(0, best_at.x - reach); x <= std::min(n - 1, best_at.x + reach); ++x) {
      const double dx = x - best_at.x, dy = y - best_at.y;
      if (dx * dx + dy * dy > reach * reach) continue;
      const double w = raw.at<double>(y, x);
      sw += w;
      sx += w * (x - half);
      sy += w * (y - half);
    }
  peak.offset_mm = sw > 0 ? Eigen::Vector2d(sx / sw, sy / sw) * options_.bin_mm
                          : Eigen::Vector2d(best_at.x - half, best_at.y - half) * options_.bin_mm;
  return peak;
}

}  // namespace combmap::registration
