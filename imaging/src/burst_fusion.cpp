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

constexpr int kNeighbourhoodRadiusPx = 3;  // 7 x 7: a few wall widths, well below a bee
constexpr double kBaseToleranceGrey = 4;
constexpr int kStripRows = 64;

// Mean absolute difference of two frames' 7 x 7 neighbourhoods, rows [ys, ye) (8-bit, rounded).
cv::Mat NeighbourhoodDifference(const cv::Mat& a, const cv::Mat& b, int ys, int ye) {
  cv::Mat diff, mean;
  cv::absdiff(a.rowRange(ys, ye), b.rowRange(ys, ye), diff);
  const int side = 2 * kNeighbourhoodRadiusPx + 1;
  cv::blur(diff, mean, cv::Size(side, side), cv::Point(-1, -1), cv::BORDER_REPLICATE);
  return mean;
}

// The grey-level difference two frames of the comb show from sensor noise alone: the median
// neighbourhood difference of frames 0 and 1 (most pixels show the comb in both).
double NoiseFloorGrey(const std::vector<cv::Mat>& frames) {
  const cv::Mat d = NeighbourhoodDifference(frames[0], frames[1], 0, frames[0].rows);
  std::array<int, 256> histogram{};
  for (int y = 0; y < d.rows; ++y)
    for (const std::uint8_t* p = d.ptr<std::uint8_t>(y); p != d.ptr<std::uint8_t>(y) + d.cols; ++p) ++histogram[*p];
  const long half = static_cast<long>(d.total()) / 2;
  long seen = 0;
  for (int v = 0; v < 256; ++v)
    if ((seen += histogram[static_cast<std::size_t>(v)]) > half) return v;
  return 255;
}

// The consensus of one strip of rows [y0, y1): every pair's neighbourhood difference, then per
// pixel the frame with the most frames within `tolerance` of it and the mean of that group.
void ConsensusStrip(const std::vector<cv::Mat>& frames, int y0, int y1, int tolerance, cv::Mat& out, cv::Mat& source) {
  const int n = static_cast<int>(frames.size()), rows = frames[0].rows, cols = frames[0].cols;
  const int ys = std::max(0, y0 - kNeighbourhoodRadiusPx), ye = std::min(rows, y1 + kNeighbourhoodRadiusPx);
  std::vector<cv::Mat> pair_difference(static_cast<std::size_t>(n * n));  // [i * n + j], i < j
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      pair_difference[static_cast<std::size_t>(i * n + j)] =
          NeighbourhoodDifference(frames[static_cast<std::size_t>(i)], frames[static_cast<std::size_t>(j)], ys, ye);
  std::vector<int> difference(static_cast<std::size_t>(n * n));
  for (int y = y0; y < y1; ++y) {
    for (int x = 0; x < cols; ++x) {
      for (int i = 0; i < n; ++i)
        for (int j = i + 1; j < n; ++j) {
          const int d = pair_difference[static_cast<std::size_t>(i * n + j)].at<std::uint8_t>(y - ys, x);
          difference[static_cast<std::size_t>(i * n + j)] = difference[static_cast<std::size_t>(j * n + i)] = d;
        }
      int best = 0, best_group = -1, best_cost = 0;
      for (int i = 0; i < n; ++i) {
        int group = 0, cost = 0;
        for (int j = 0; j < n; ++j) {
          if (j == i) continue;
          const int d = difference[static_cast<std::size_t>(i * n + j)];
          group += d <= tolerance;
          cost += d;
        }
        if (group > best_group || (group == best_group && cost < best_cost)) best = i, best_group = group, best_cost = cost;
      }
      int sum = frames[static_cast<std::size_t>(best)].at<std::uint8_t>(y, x), members = 1;
      for (int j = 0; j < n; ++j)
        if (j != best && difference[static_cast<std::size_t>(best * n + j)] <= tolerance)
          sum += frames[static_cast<std::size_t>(j)].at<std::uint8_t>(y, x), ++members;
      out.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>((sum + members / 2) / members);
      source.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(best);
    }
  }
}

cv::Mat MaskOfSourceFrames(const std::vector<cv::Mat>& masks, const cv::Mat& source_frame) {
  if (source_frame.size() != masks[0].size() || source_frame.type() != CV_8UC1)
    throw std::invalid_argument("FusedOcclusion: the consensus's source frames do not match the masks' size");
  cv::Mat out(masks[0].size(), CV_8UC1);
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x) {
      const std::size_t k = source_frame.at<std::uint8_t>(y, x);
      if (k >= masks.size()) throw std::invalid_argument("FusedOcclusion: a source frame beyond the burst's masks");
      out.at<std::uint8_t>(y, x) = masks[k].at<std::uint8_t>(y, x) ? 255 : 0;
    }
  return out;
}

}  // namespace

std::optional<BurstFusion> ParseBurstFusion(std::string_view name) {
  if (name == "first") return BurstFusion::kFirst;
  if (name == "sharpest") return BurstFusion::kSharpest;
  if (name == "median") return BurstFusion::kMedian;
  if (name == "consensus") return BurstFusion::kConsensus;
  return std::nullopt;
}

const char* ToString(BurstFusion fusion) {
  switch (fusion) {
    case BurstFusion::kFirst: return "first";
    case BurstFusion::kSharpest: return "sharpest";
    case BurstFusion::kMedian: return "median";
    case BurstFusion::kConsensus: return "consensus";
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

cv::Mat ConsensusOfFrames(const std::vector<cv::Mat>& frames, cv::Mat* source_frame) {
  CheckFrames(frames, "ConsensusOfFrames");
  if (frames.size() > 255) throw std::invalid_argument("ConsensusOfFrames: more than 255 frames in a burst");
  cv::Mat out(frames[0].size(), CV_8UC1), source(frames[0].size(), CV_8UC1, cv::Scalar(0));
  if (frames.size() == 1) {
    frames[0].copyTo(out);
  } else {
    const int tolerance = static_cast<int>(kBaseToleranceGrey + 2 * NoiseFloorGrey(frames));
    for (int y0 = 0; y0 < out.rows; y0 += kStripRows) ConsensusStrip(frames, y0, std::min(out.rows, y0 + kStripRows), tolerance, out, source);
  }
  if (source_frame) *source_frame = source;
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
    case BurstFusion::kMedian: return {MedianOfFrames(frames), -1, {}};
    case BurstFusion::kConsensus: {
      FusedBurst fused{{}, -1, {}};
      fused.image = ConsensusOfFrames(frames, &fused.source_frame);
      return fused;
    }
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
  if (!fused.source_frame.empty()) return MaskOfSourceFrames(masks, fused.source_frame);
  cv::Mat count = cv::Mat::zeros(masks[0].size(), CV_8UC1);
  for (const cv::Mat& m : masks) cv::add(count, cv::Scalar(1), count, m != 0);
  const int majority_hidden = static_cast<int>(masks.size() - 1) / 2;
  return count > majority_hidden;
}

}  // namespace combmap::imaging
