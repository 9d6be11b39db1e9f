#include "crop_memory.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "combmap/imaging/cell_crop.hpp"

namespace combmap::classify {

double ThumbnailDifference(const Thumbnail& a, const Thumbnail& b, int n) {
  constexpr int kBlock = 4;
  double worst = 0;
  for (int by = 0; by < n; by += kBlock) {
    for (int bx = 0; bx < n; bx += kBlock) {
      double sum = 0;
      int count = 0;
      for (int y = by; y < std::min(by + kBlock, n); ++y) {
        for (int x = bx; x < std::min(bx + kBlock, n); ++x) {
          const std::size_t i = static_cast<std::size_t>(y) * n + x;
          sum += std::abs((a.pixels[i] - a.mean) * a.inv_std - (b.pixels[i] - b.mean) * b.inv_std);
          ++count;
        }
      }
      worst = std::max(worst, sum / count);
    }
  }
  return worst;
}

Thumbnail CropMemory::ThumbnailAt(const Tile& tile, const Eigen::Vector2d& centre_px) const {
  const cv::Mat small = imaging::CropSquare(tile.image, centre_px, options_.window_mm / tile.scale_mm_per_px, options_.thumbnail_px);
  Thumbnail t;
  t.pixels.assign(small.datastart, small.dataend);
  cv::Scalar mean, sd;
  cv::meanStdDev(small, mean, sd);
  t.mean = static_cast<float>(mean[0]);
  t.inv_std = sd[0] > 1e-3 ? static_cast<float>(1.0 / sd[0]) : 0.f;
  return t;
}

CropMemory::Recall CropMemory::Look(const Tile& tile, const std::vector<Eigen::Vector2d>& centres_px) const {
  Recall recall;
  recall.nearest.assign(centres_px.size(), nullptr);
  recall.difference.assign(centres_px.size(), std::numeric_limits<double>::infinity());
  recall.reuse.assign(centres_px.size(), false);
  {
    const std::lock_guard lock(mutex_);
    const auto it = stops_.find(KeyOf(tile));
    if (it == stops_.end() || it->second.scan_id >= tile.scan_id) return recall;  // nothing from an earlier scan
    recall.stop = it->second.crops;
  }
  const double radius_px = options_.search_mm / tile.scale_mm_per_px;
  std::map<const RememberedCrop*, double> difference;  // each remembered crop's window cut from the new tile once
  for (std::size_t k = 0; k < centres_px.size(); ++k) {
    for (const RememberedCrop& old : *recall.stop) {
      if ((old.centre_px - centres_px[k]).norm() > radius_px) continue;
      auto [it, fresh] = difference.try_emplace(&old, 0.0);
      if (fresh) it->second = ThumbnailDifference(ThumbnailAt(tile, old.centre_px), old.thumbnail, options_.thumbnail_px);
      if (it->second < recall.difference[k]) {
        recall.difference[k] = it->second;
        recall.nearest[k] = &old;
      }
    }
    const RememberedCrop* m = recall.nearest[k];
    if (m == nullptr) continue;
    const bool unchanged = recall.difference[k] <= options_.max_difference && m->thumbnail.inv_std > 0;
    const bool confident = *std::max_element(m->probabilities.begin(), m->probabilities.end()) >= options_.min_probability;
    const bool recent = tile.time_days - m->classified_days <= options_.max_age_days;
    recall.reuse[k] = unchanged && confident && recent;
  }
  return recall;
}

void CropMemory::Remember(const Tile& tile, std::vector<RememberedCrop> crops) {
  auto shared = std::make_shared<const std::vector<RememberedCrop>>(std::move(crops));
  const std::lock_guard lock(mutex_);
  Stop& stop = stops_[KeyOf(tile)];
  if (stop.crops && stop.scan_id > tile.scan_id) return;  // a later scan's tile got here first
  stop = {tile.scan_id, std::move(shared)};
  if (stops_.size() <= static_cast<std::size_t>(options_.max_stops)) return;
  const auto oldest = std::min_element(stops_.begin(), stops_.end(),
                                       [](const auto& a, const auto& b) { return a.second.scan_id < b.second.scan_id; });
  stops_.erase(oldest);
}

std::size_t CropMemory::stops() const {
  const std::lock_guard lock(mutex_);
  return stops_.size();
}

std::size_t CropMemory::bytes() const {
  const std::lock_guard lock(mutex_);
  std::size_t total = 0;
  for (const auto& [key, stop] : stops_)
    for (const RememberedCrop& c : *stop.crops) total += sizeof(RememberedCrop) + c.thumbnail.pixels.capacity();
  return total;
}

}  // namespace combmap::classify
