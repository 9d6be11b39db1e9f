// NonMaximumSuppression compares a box only with the boxes near it (a grid as coarse as the
// largest box); it must keep exactly what comparing every pair keeps, in the same order.
#include <doctest/doctest.h>

#include <limits>
#include <numeric>
#include <random>

#include "combmap/detection.hpp"

using combmap::Detection;

namespace {

// The definition: greedy, in decreasing score (stable), each kept box against every later one.
std::vector<int> AllPairsNms(const std::vector<Detection>& d, double iou_threshold) {
  std::vector<int> order(d.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return d[a].score > d[b].score; });
  std::vector<int> kept;
  std::vector<char> gone(d.size(), 0);
  for (std::size_t i = 0; i < order.size(); ++i) {
    if (gone[order[i]]) continue;
    kept.push_back(order[i]);
    for (std::size_t j = i + 1; j < order.size(); ++j)
      if (combmap::IoU(d[order[i]].box_px, d[order[j]].box_px) > iou_threshold) gone[order[j]] = 1;
  }
  return kept;
}

// A tile's window detections: cells of ~30 px on a 1920 x 1080 image, most found two or three
// times with jitter (overlapping windows), scores often tied, a few large and a few empty boxes.
std::vector<Detection> WindowDetections(std::uint32_t seed, int cells) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> x(0, 1920), y(0, 1080), jitter(-6, 6), size(24, 36);
  std::uniform_int_distribution<int> copies(1, 3), score(0, 9);
  std::vector<Detection> out;
  for (int c = 0; c < cells; ++c) {
    const double cx = x(rng), cy = y(rng), s = size(rng);
    for (int k = copies(rng); k > 0; --k) {
      Detection d;
      d.box_px = cv::Rect2d(cx + jitter(rng) - s / 2, cy + jitter(rng) - s / 2, s + jitter(rng), s + jitter(rng));
      d.score = static_cast<float>(score(rng)) / 10;  // ties: the stable order decides
      out.push_back(d);
    }
  }
  for (int k = 0; k < 3; ++k) {
    Detection big;
    big.box_px = cv::Rect2d(x(rng), y(rng), 300, 200);
    big.score = 0.35f;
    out.push_back(big);
  }
  Detection empty;
  empty.box_px = cv::Rect2d(100, 100, 0, 0);
  out.push_back(empty);
  return out;
}

}  // namespace

TEST_CASE("NMS by grid neighbours keeps exactly what comparing every pair keeps, in the same order") {
  for (std::uint32_t seed = 1; seed <= 20; ++seed)
    for (double threshold : {0.0, 0.1, 0.3, 0.5, 0.9}) {
      const auto d = WindowDetections(seed, 250);
      INFO("seed " << seed << " threshold " << threshold);
      CHECK(combmap::NonMaximumSuppression(d, threshold) == AllPairsNms(d, threshold));
    }
}

TEST_CASE("NMS where the grid does not apply still gives the all-pairs result") {
  auto d = WindowDetections(7, 60);
  SUBCASE("a negative threshold: every box suppresses every later one") {
    CHECK(combmap::NonMaximumSuppression(d, -0.1) == AllPairsNms(d, -0.1));
    CHECK(combmap::NonMaximumSuppression(d, -0.1).size() == 1);
  }
  SUBCASE("a box that is not finite") {
    d[3].box_px.x = std::numeric_limits<double>::quiet_NaN();
    CHECK(combmap::NonMaximumSuppression(d, 0.3) == AllPairsNms(d, 0.3));
  }
  SUBCASE("coordinates far beyond any image") {
    d[5].box_px.x = 1e300;
    CHECK(combmap::NonMaximumSuppression(d, 0.3) == AllPairsNms(d, 0.3));
  }
  SUBCASE("only empty boxes") {
    std::vector<Detection> empty(4);
    CHECK(combmap::NonMaximumSuppression(empty, 0.3) == std::vector<int>{0, 1, 2, 3});
  }
}
