#include <doctest/doctest.h>

#include <opencv2/core.hpp>

#include "combmap/imaging/cell_crop.hpp"

using combmap::imaging::CropSquare;

namespace {
// Pixel value = 10 * row + column (fits 8 bits for a 20 x 20 image).
cv::Mat Ramp() {
  cv::Mat image(20, 20, CV_8UC1);
  for (int r = 0; r < image.rows; ++r)
    for (int c = 0; c < image.cols; ++c) image.at<unsigned char>(r, c) = static_cast<unsigned char>(10 * r + c);
  return image;
}
}  // namespace

TEST_CASE("CropSquare: a crop inside the image at its own size copies the pixels around the centre") {
  const cv::Mat image = Ramp();
  const cv::Mat crop = CropSquare(image, {10, 8}, 4, 4);
  REQUIRE(crop.size() == cv::Size(4, 4));
  REQUIRE(crop.type() == CV_8UC1);
  CHECK(cv::norm(crop, image(cv::Rect(8, 6, 4, 4)), cv::NORM_INF) == 0);
}

TEST_CASE("CropSquare: what lies outside the image is black") {
  const cv::Mat image(20, 20, CV_8UC1, cv::Scalar(200));
  const cv::Mat crop = CropSquare(image, {0, 0}, 4, 4);  // the top-left quarter lies outside
  CHECK(crop.at<unsigned char>(0, 0) == 0);
  CHECK(crop.at<unsigned char>(1, 3) == 0);
  CHECK(crop.at<unsigned char>(3, 1) == 0);
  CHECK(crop.at<unsigned char>(2, 2) == 200);
  CHECK(crop.at<unsigned char>(3, 3) == 200);
}

TEST_CASE("CropSquare: a crop far outside the image is all black at the asked size") {
  const cv::Mat crop = CropSquare(cv::Mat(20, 20, CV_8UC1, cv::Scalar(200)), {500, 500}, 8, 16);
  CHECK(crop.size() == cv::Size(16, 16));
  CHECK(cv::countNonZero(crop) == 0);
}

TEST_CASE("CropSquare: shrinking averages (area interpolation)") {
  cv::Mat image(20, 20, CV_8UC1, cv::Scalar(0));
  image(cv::Rect(10, 0, 10, 20)).setTo(100);  // right half 100
  const cv::Mat crop = CropSquare(image, {10, 10}, 20, 2);
  CHECK(crop.at<unsigned char>(0, 0) == 0);
  CHECK(crop.at<unsigned char>(0, 1) == 100);
}
