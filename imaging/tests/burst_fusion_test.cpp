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
cv::Mat WithBee(cv::Point bee, cv::Mat* mask, int bee_grey = 100) {
  cv::Mat frame = Comb();
  cv::circle(frame, bee, 12, cv::Scalar(bee_grey), cv::FILLED);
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

TEST_CASE("FuseBurst: the consensus shows the cell that bees hid in three of five frames, where the median shows a bee") {
  // Three walkers over the cell, each a different part of a bee (another grey); two frames see the comb.
  std::vector<cv::Mat> frames(5), masks(5);
  frames[0] = WithBee({38, 30}, &masks[0], 100);
  frames[1] = WithBee({80, 30}, &masks[1]);
  frames[2] = WithBee({42, 28}, &masks[2], 140);
  frames[3] = WithBee({40, 33}, &masks[3], 215);
  frames[4] = WithBee({15, 45}, &masks[4]);
  const FusedBurst median = FuseBurst(frames, BurstFusion::kMedian);
  CHECK(median.image.at<std::uint8_t>(30, 40) == 100);  // 60, 60, 100, 140, 215: a bee grey, the ghost the median leaves
  CHECK(FusedOcclusion(masks, median).at<std::uint8_t>(30, 40) != 0);
  const FusedBurst agreed = FuseBurst(frames, BurstFusion::kConsensus);
  CHECK(agreed.frame == -1);
  CHECK(cv::norm(agreed.image, Comb(), cv::NORM_INF) == 0);  // the comb everywhere
  const cv::Mat hidden = FusedOcclusion(masks, agreed);
  CHECK(cv::countNonZero(hidden) == 0);
  const int source = agreed.source_frame.at<std::uint8_t>(30, 40);
  CHECK((source == 1 || source == 4));  // the cell's group formed around a frame that saw it
}

TEST_CASE("FuseBurst: the consensus keeps a bee that rests through the burst, and averages independent sensor noise") {
  std::vector<cv::Mat> frames(5), masks(5);
  cv::RNG rng(7);
  for (int k = 0; k < 5; ++k) {
    frames[k] = WithBee({40 + (k % 2), 30}, &masks[k]);  // barely moves
    cv::Mat noise(frames[k].size(), CV_16SC1);
    rng.fill(noise, cv::RNG::NORMAL, 0, 3);
    cv::Mat noisy;
    frames[k].convertTo(noisy, CV_16SC1);
    noisy += noise;
    noisy.convertTo(frames[k], CV_8UC1);
  }
  const FusedBurst agreed = FuseBurst(frames, BurstFusion::kConsensus);
  CHECK(std::abs(agreed.image.at<std::uint8_t>(30, 40) - 100) <= 4);  // the resting bee stays
  CHECK(FusedOcclusion(masks, agreed).at<std::uint8_t>(30, 40) != 0);
  // Away from the bee all five frames agree despite their noise: the mean is closer to the comb.
  cv::Mat error_fused, error_single;
  cv::absdiff(agreed.image(cv::Rect(60, 0, 40, 60)), Comb()(cv::Rect(60, 0, 40, 60)), error_fused);
  cv::absdiff(frames[0](cv::Rect(60, 0, 40, 60)), Comb()(cv::Rect(60, 0, 40, 60)), error_single);
  CHECK(cv::mean(error_fused)[0] < 0.6 * cv::mean(error_single)[0]);
}

TEST_CASE("ParseBurstFusion names the four fusions and nothing else") {
  for (auto f : {BurstFusion::kFirst, BurstFusion::kSharpest, BurstFusion::kMedian, BurstFusion::kConsensus})
    CHECK(ParseBurstFusion(ToString(f)) == f);
  CHECK_FALSE(ParseBurstFusion("mean").has_value());
}
