// The PNG line plot: tick values, series colours on the canvas, bands, bad input named.
#include "combmap/eval/plot.hpp"

#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>

using combmap::eval::LinePlot;

namespace {
int PixelsOf(const cv::Mat& img, const cv::Scalar& bgr) {
  cv::Mat mask;
  cv::inRange(img, bgr, bgr, mask);
  return cv::countNonZero(mask);
}
}  // namespace

TEST_CASE("nice ticks are 1, 2 or 5 times a power of ten and cover the range") {
  const auto t = combmap::eval::NiceTicks(0, 0.7, 8);
  REQUIRE(t.size() == 8);
  CHECK(t.front() == doctest::Approx(0.0));
  CHECK(t[1] == doctest::Approx(0.1));
  CHECK(t.back() == doctest::Approx(0.7));
  const auto u = combmap::eval::NiceTicks(63, 97, 6);
  CHECK(u.front() <= 63);
  CHECK(u.back() >= 97);
  CHECK(u[1] - u[0] == doctest::Approx(10.0));
  CHECK(combmap::eval::NiceTicks(5, 5).size() >= 2);  // a flat range still gets an axis
}

TEST_CASE("series are drawn in their colours, bands shaded, and the PNG is written") {
  LinePlot p;
  p.title = "test";
  p.x_label = "x";
  p.y_label = "y";
  p.series.push_back({.label = "a", .x = {0, 1, 2}, .y = {0, 1, 4}, .colour = cv::Scalar(255, 0, 0)});
  p.series.push_back({.label = "b", .x = {0, 1, 2}, .y = {3, 2, 1}, .y_std = {0.5, 0.5, 0.5}, .colour = cv::Scalar(0, 0, 255)});
  const cv::Mat img = combmap::eval::RenderPlot(p);
  CHECK(img.cols == p.width_px);
  CHECK(img.rows == p.height_px);
  CHECK(PixelsOf(img, cv::Scalar(255, 0, 0)) > 100);
  CHECK(PixelsOf(img, cv::Scalar(0, 0, 255)) > 100);
  // The band: red blended 25 % into white.
  CHECK(PixelsOf(img, cv::Scalar(191, 191, 255)) > 1000);
  const auto path = std::filesystem::temp_directory_path() / "combmap_plot_test.png";
  combmap::eval::WritePlotPng(path, p);
  std::ifstream png(path, std::ios::binary);
  char magic[8] = {};
  png.read(magic, 8);
  CHECK(std::string(magic + 1, 3) == "PNG");
  CHECK(std::filesystem::file_size(path) > 1000);
  std::filesystem::remove(path);
}

TEST_CASE("mismatched series lengths and an unwritable file are named") {
  LinePlot p;
  p.series.push_back({.label = "broken", .x = {0, 1}, .y = {1}});
  CHECK_THROWS_WITH(combmap::eval::RenderPlot(p), doctest::Contains("plot series 'broken': 2 x values but 1 y values"));
  LinePlot ok;
  ok.series.push_back({.label = "a", .x = {0, 1}, .y = {0, 1}});
  CHECK_THROWS_WITH(combmap::eval::WritePlotPng("/no/such/dir/p.png", ok), doctest::Contains("/no/such/dir/p.png"));
}
