#include "combmap/imaging/burst_fusion.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <stdexcept>
#include <string>

namespace combmap::imaging {

namespace {

// Every frame CV_8UC1 and of the first frame's size.
void CheckFrames(const std::vector<cv::Mat>& frames, const char* what) {
  if (frames.empty()) throw std::invalid_argument(std::string(what) + ": no frames");
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const cv::Mat& f = frames[k];
    if (f.type() != CV_8UC1 || f.size() != frames[0].size()) {
      throw std::invalid_argument(std::string(what) + ": frame " + std::to_string(k) + " is " + std::to_string(f.cols) +
                                  " x " + std::to_string(f.rows) + " px of type " + std::to_string(f.type()) +
                                  ", frame 0 is " + std::to_string(frames[0].cols) + " x " +
                                  std::to_string(frames[0].rows) + " px 8-bit grey; a burst's frames must agree");
    }
  }
}

int SharpestFrame(const std::vector<cv::Mat>& frames) {
  int best = 0;
  double best_sharpness = -1;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const double s = Sharpness(frames[k]);
    if (s > best_sharpness) {
      best_sharpness = s;
      best = static_cast<int>(k);
    }
  }
  return best;
}

}  // namespace

std::optional<BurstFusion> ParseBurstFusion(std::string_view name) {
  if (name == "first") return BurstFusion::kFirst;
  if (name == "sharpest") return BurstFusion::kSharpest;
  if (name == "median") return BurstFusion::kMedian;
  return std::nullopt;
}

const char* ToString(BurstFusion fusion) {
  switch (fusion) {
    case BurstFusion::kFirst: return "first";
    case BurstFusion::kSharpest: return "sharpest";
    case BurstFusion::kMedian: return "median";
  }
  return "?";
}

double Sharpness(const cv::Mat& gray) {
  cv::Mat laplacian;
  cv::Laplacian(gray, laplacian, CV_32F, 1, 1, 0, cv::BORDER_REPLICATE);
  cv::Scalar mean, sd;
  cv::meanStdDev(laplacian, mean, sd);
  return sd[0] * sd[0];
}

cv::Mat MedianOfFrames(const std::vector<cv::Mat>& frames) {
  CheckFrames(frames, "MedianOfFrames");
  const int n = static_cast<int>(frames.size());
  const int rows = frames[0].rows, cols = frames[0].cols;
  cv::Mat out(rows, cols, CV_8UC1);
  std::vector<const std::uint8_t*> in(static_cast<std::size_t>(n));
  std::vector<std::uint8_t> values(static_cast<std::size_t>(n));
  const auto lo = values.begin() + (n - 1) / 2, hi = values.begin() + n / 2;
  for (int y = 0; y < rows; ++y) {
    for (int k = 0; k < n; ++k) in[static_cast<std::size_t>(k)] = frames[static_cast<std::size_t>(k)].ptr<std::uint8_t>(y);
    std::uint8_t* o = out.ptr<std::uint8_t>(y);
    for (int x = 0; x < cols; ++x) {
      for (int k = 0; k < n; ++k) values[static_cast<std::size_t>(k)] = in[static_cast<std::size_t>(k)][x];
      std::nth_element(values.begin(), hi, values.end());
      int v = *hi;
      if (lo != hi) v = (*std::max_element(values.begin(), hi) + v + 1) / 2;  // the lower middle is the largest below
      o[x] = static_cast<std::uint8_t>(v);
    }
  }
  return out;
}

FusedBurst FuseBurst(const std::vector<cv::Mat>& frames, BurstFusion fusion) {
  CheckFrames(frames, "FuseBurst");
  if (frames.size() == 1) return {frames[0], 0};
  switch (fusion) {
    case BurstFusion::kFirst: return {frames[0], 0};
    case BurstFusion::kSharpest: {
      const int k = SharpestFrame(frames);
      return {frames[static_cast<std::size_t>(k)], k};
    }
    case BurstFusion::kMedian: return {MedianOfFrames(frames), -1};
  }
  throw std::invalid_argument("FuseBurst: unknown fusion");
}

cv::Mat FusedOcclusion(const std::vector<cv::Mat>& masks, const FusedBurst& fused) {
  CheckFrames(masks, "FusedOcclusion");
  if (fused.frame >= static_cast<int>(masks.size())) {
    throw std::invalid_argument("FusedOcclusion: frame " + std::to_string(fused.frame) + " of a burst of " +
                                std::to_string(masks.size()));
  }
  if (fused.frame >= 0) return masks[static_cast<std::size_t>(fused.frame)].clone();
  cv::Mat count = cv::Mat::zeros(masks[0].size(), CV_8UC1);
  for (const cv::Mat& m : masks) cv::add(count, cv::Scalar(1), count, m != 0);
  const int majority_hidden = static_cast<int>(masks.size() - 1) / 2;
  return count > majority_hidden;
}

}  // namespace combmap::imaging
