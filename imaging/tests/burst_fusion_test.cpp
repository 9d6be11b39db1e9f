#include <doctest/doctest.h>

#include <opencv2/imgproc.hpp>

#include <stdexcept>

#include "combmap/imaging/burst_fusion.hpp"

using namespace combmap::imaging;

namespace {

// A light comb with one dark open cell at (40, 30); each frame has a dark blob (a bee) whose
// centre is given, radius 12 px.
cv::Mat Comb() {
  cv::Mat comb(60, 100, CV_8UC1, cv::Scalar(170));
  cv::circle(comb, {40, 30}, 6, cv::Scalar(60), cv::FILLED);
  return comb;
}
cv::Mat WithBee(cv::Point bee, cv::Mat* mask) {
  cv::Mat frame = Comb();
  cv::circle(frame, bee, 12, cv::Scalar(100), cv::FILLED);
  *mask = cv::Mat::zeros(frame.size(), CV_8UC1);
  cv::circle(*mask, bee, 12, cv::Scalar(255), cv::FILLED);
  return frame;
}

}  // namespace

TEST_CASE("FuseBurst: a median reveals the cell a moving bee hid in one frame (known answer)") {
  std::vector<cv::Mat> frames(3), masks(3);
  frames[0] = WithBee({80, 30}, &masks[0]);
  frames[1] = WithBee({40, 30}, &masks[1]);  // over the cell
  frames[2] = WithBee({15, 45}, &masks[2]);
  const FusedBurst fused = FuseBurst(frames, BurstFusion::kMedian);
  CHECK(fused.frame == -1);
  // Every pixel a bee covered in only one frame is the comb's.
  CHECK(cv::norm(fused.image, Comb(), cv::NORM_INF) == 0);
  const cv::Mat hidden = FusedOcclusion(masks, fused);
  CHECK(cv::countNonZero(hidden) == 0);
  // The single frame hides the cell: its centre is bee grey there.
  CHECK(frames[1].at<std::uint8_t>(30, 40) == 100);
  CHECK(fused.image.at<std::uint8_t>(30, 40) == 60);
}

TEST_CASE("FuseBurst: a bee that stays put is still there in the median, and FusedOcclusion says so") {
  std::vector<cv::Mat> frames(3), masks(3);
  frames[0] = WithBee({40, 30}, &masks[0]);
  frames[1] = WithBee({42, 30}, &masks[1]);  // barely moved
  frames[2] = WithBee({80, 30}, &masks[2]);
  const FusedBurst fused = FuseBurst(frames, BurstFusion::kMedian);
  CHECK(fused.image.at<std::uint8_t>(30, 40) == 100);
  const cv::Mat hidden = FusedOcclusion(masks, fused);
  CHECK(hidden.at<std::uint8_t>(30, 40) != 0);  // two of three frames cover it
  CHECK(hidden.at<std::uint8_t>(30, 80) == 0);  // one of three
}

TEST_CASE("FuseBurst: an even count takes the rounded mean of the two middle values") {
  std::vector<cv::Mat> frames;
  for (int v : {10, 40, 21, 200}) frames.emplace_back(2, 2, CV_8UC1, cv::Scalar(v));
  CHECK(MedianOfFrames(frames).at<std::uint8_t>(1, 1) == 31);  // (21 + 40 + 1) / 2
  std::vector<cv::Mat> masks;
  for (int v : {255, 255, 0, 0}) masks.emplace_back(2, 2, CV_8UC1, cv::Scalar(v));
  CHECK(cv::countNonZero(FusedOcclusion(masks, {frames[0], -1})) == 4);  // two of four: no majority of comb
}

TEST_CASE("FuseBurst: sharpest takes the frame with the most edge contrast, first takes frame 0") {
  cv::Mat mask;
  const cv::Mat sharp = WithBee({80, 30}, &mask);
  cv::Mat soft;
  cv::GaussianBlur(sharp, soft, cv::Size(0, 0), 2.5);
  const std::vector<cv::Mat> frames = {soft, sharp, soft};
  CHECK(Sharpness(sharp) > Sharpness(soft));
  const FusedBurst fused = FuseBurst(frames, BurstFusion::kSharpest);
  CHECK(fused.frame == 1);
  CHECK(cv::norm(fused.image, sharp, cv::NORM_INF) == 0);
  CHECK(FuseBurst(frames, BurstFusion::kFirst).frame == 0);
}

TEST_CASE("FuseBurst: frames of different sizes are refused, naming the frame and both sizes") {
  const std::vector<cv::Mat> frames = {cv::Mat(60, 100, CV_8UC1, cv::Scalar(0)), cv::Mat(60, 90, CV_8UC1, cv::Scalar(0))};
  CHECK_THROWS_WITH_AS(FuseBurst(frames, BurstFusion::kMedian),
                       doctest::Contains("frame 1 is 90 x 60 px"), std::invalid_argument);
  CHECK_THROWS_AS(FuseBurst({}, BurstFusion::kFirst), std::invalid_argument);
}

TEST_CASE("ParseBurstFusion names the three fusions and nothing else") {
  for (auto f : {BurstFusion::kFirst, BurstFusion::kSharpest, BurstFusion::kMedian}) CHECK(ParseBurstFusion(ToString(f)) == f);
  CHECK_FALSE(ParseBurstFusion("mean").has_value());
}
