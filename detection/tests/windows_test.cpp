// Windowed detection: window planning, and the merge of the windows' cells back into one tile.
#include <doctest/doctest.h>

#include <opencv2/imgproc.hpp>

#include "combmap/detection/windows.hpp"

using combmap::Detection;
using combmap::detection::DetectInWindows;
using combmap::detection::PlanWindows;
using combmap::detection::WindowedDetection;

TEST_CASE("PlanWindows covers the image with windows overlapping by at least the overlap, flush with the edges") {
  const cv::Size image(1536, 800), input(768, 448);
  const auto windows = PlanWindows(image, input, 48);
  REQUIRE(windows.size() == 6);  // 3 across (2 would overlap by 0), 2 down (overlapping by 96)
  cv::Mat covered(image, CV_8UC1, cv::Scalar(0));
  for (const auto& w : windows) {
    CHECK(w.rect.size() == input);
    covered(w.rect) = 255;
  }
  CHECK(cv::countNonZero(covered) == image.area());
  CHECK(windows[0].rect.tl() == cv::Point(0, 0));
  CHECK(windows.back().rect.br() == cv::Point(image.width, image.height));
  CHECK(windows[1].rect.x - windows[0].rect.br().x <= -48);
  CHECK(windows[3].rect.y - windows[0].rect.br().y <= -48);
  CHECK(!windows[0].left_neighbour);
  CHECK(windows[0].right_neighbour);
  CHECK(windows[0].bottom_neighbour);
  CHECK(windows[4].left_neighbour);
  CHECK(windows[4].top_neighbour);
  CHECK(!windows[4].bottom_neighbour);
}

TEST_CASE("PlanWindows gives an image smaller than the window one window of its own size") {
  const auto windows = PlanWindows(cv::Size(700, 400), cv::Size(768, 448), 48);
  REQUIRE(windows.size() == 1);
  CHECK(windows[0].rect == cv::Rect(0, 0, 700, 400));
  CHECK(!windows[0].left_neighbour);
  CHECK(!windows[0].right_neighbour);
}

namespace {
// Dark discs of radius 12 px on grey, 30 px apart, all inside the image; a window "detector" that
// reports each dark blob of the window it is given (a disc the window cuts comes back with a
// clipped box, as from any detector), found in the pixels, not from a list.
cv::Mat DiscImage(cv::Size size, std::vector<cv::Point2d>* centres) {
  cv::Mat image(size, CV_8UC1, cv::Scalar(200));
  for (int y = 15; y + 13 < size.height; y += 30)
    for (int x = 15; x + 13 < size.width; x += 30) {
      cv::circle(image, cv::Point(x, y), 12, cv::Scalar(40), cv::FILLED);
      centres->emplace_back(x, y);
    }
  return image;
}
std::vector<Detection> DarkBlobs(const cv::Mat& window) {
  cv::Mat dark = window < 100, labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(dark, labels, stats, centroids);
  std::vector<Detection> found;
  for (int i = 1; i < n; ++i) {
    Detection d;
    d.box_px = cv::Rect2d(stats.at<int>(i, cv::CC_STAT_LEFT), stats.at<int>(i, cv::CC_STAT_TOP), stats.at<int>(i, cv::CC_STAT_WIDTH),
                          stats.at<int>(i, cv::CC_STAT_HEIGHT));
    d.score = 0.9f;
    found.push_back(d);
  }
  return found;
}
}  // namespace

TEST_CASE("DetectInWindows merges the windows of a large image: every cell once, where it is") {
  std::vector<cv::Point2d> centres;
  const cv::Mat image = DiscImage(cv::Size(1000, 610), &centres);
  WindowedDetection how;
  how.resample_factor = 1;
  how.window_px = cv::Size(256, 192);
  how.overlap_px = 40;  // more than one disc (25 px)
  const auto cells = DetectInWindows(image, how, DarkBlobs);
  int found = 0;
  for (const auto& c : centres) {
    int hits = 0;
    for (const auto& d : cells) hits += (d.centre_px - Eigen::Vector2d(c.x, c.y)).norm() < 1.5;
    found += hits == 1;
  }
  CHECK(found == static_cast<int>(centres.size()));
  CHECK(cells.size() == centres.size());
}

TEST_CASE("DetectInWindows maps a resampled tile's cells back to tile pixels") {
  std::vector<cv::Point2d> centres;
  const cv::Mat image = DiscImage(cv::Size(600, 420), &centres);
  WindowedDetection how;
  how.resample_factor = 0.5;  // the discs are 12 px across in the model's pixels
  how.window_px = cv::Size(128, 96);
  how.overlap_px = 20;
  const auto cells = DetectInWindows(image, how, DarkBlobs);
  int found = 0;
  for (const auto& c : centres)
    for (const auto& d : cells)
      if ((d.centre_px - Eigen::Vector2d(c.x, c.y)).norm() < 2 && std::abs(d.radius_px - 12.5) < 2) {
        ++found;
        break;
      }
  CHECK(found == static_cast<int>(centres.size()));
}
