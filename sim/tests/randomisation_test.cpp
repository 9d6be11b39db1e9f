// Domain randomisation of the camera (issue 15: where the real images vary): the per-tile noise
// sd (noise_sigma_spread), contrast (contrast_jitter) and JPEG quality (jpeg_quality_min). Off by
// default, and drawn only when on, so a default tile keeps its bytes (checked when they were added:
// combmap_sim_compare's figure identical before and after).
#include <doctest/doctest.h>

#include <cmath>
#include <opencv2/core.hpp>

#include "combmap/sim/small_world.hpp"
#include "test_util.hpp"

using namespace combmap::sim;

namespace {

// 640 x 480 px tiles over the brood nest, no bees, every camera effect off.
SimulatorOptions Clean() {
  auto o = SmallWorld({170, 100, 250, 150});
  o.seed = 5;
  auto& r = o.render;
  r.bee_coverage = 0, r.exposure_jitter = 0, r.illumination_gradient = 0, r.vignetting = 0, r.noise_sigma = 0;
  r.defocus_sigma_min_mm = r.defocus_sigma_max_mm = 0, r.jpeg_quality = 0;
  return o;
}

std::vector<cv::Mat> Tiles(const SimulatorOptions& o, int n) {
  const HiveSimulator sim(o);
  const auto plan = sim.PlanScans().front();
  std::vector<cv::Mat> out;
  for (int i = 0; i < n; ++i) out.push_back(sim.RenderTile(plan, i).image);
  return out;
}

double Sd(const cv::Mat& a) {
  cv::Scalar mean, sd;
  cv::meanStdDev(a, mean, sd);
  return sd[0];
}

}  // namespace

TEST_CASE("noise_sigma_spread draws each tile's noise sd in noise_sigma +- spread") {
  auto o = Clean();
  const auto clean = Tiles(o, 6);
  o.render.noise_sigma = 4, o.render.noise_sigma_spread = 3;
  const auto noisy = Tiles(o, 6);
  double lo = 1e9, hi = 0;
  for (int i = 0; i < 6; ++i) {
    cv::Mat d;
    cv::subtract(noisy[i], clean[i], d, cv::noArray(), CV_32F);
    const double sd = Sd(d);
    CAPTURE(sd);
    CHECK(sd > 0.8);  // 1 grey level and up, less the clipping of dark pixels
    CHECK(sd < 7.2);
    lo = std::min(lo, sd), hi = std::max(hi, sd);
  }
  CHECK(hi - lo > 1);  // not one sd for every tile
}

TEST_CASE("contrast_jitter scales each tile's contrast about its mean") {
  auto o = Clean();
  const auto plain = Tiles(o, 8);
  o.render.contrast_jitter = 0.25;
  const auto jittered = Tiles(o, 8);
  std::vector<double> factors;
  for (int i = 0; i < 8; ++i) {
    CHECK(std::abs(cv::mean(jittered[i])[0] - cv::mean(plain[i])[0]) < 2);  // the mean stays (clipping aside)
    factors.push_back(Sd(jittered[i]) / Sd(plain[i]));
  }
  const double lo = *std::min_element(factors.begin(), factors.end()), hi = *std::max_element(factors.begin(), factors.end());
  CHECK(lo >= 0.45);
  CHECK(hi <= 1.55);
  CHECK(hi - lo > 0.15);
}

TEST_CASE("jpeg_quality_min draws each tile's JPEG quality; a minimum above the quality is refused") {
  auto o = Clean();
  o.render.noise_sigma = 3, o.render.jpeg_quality = 95;
  const auto fixed = Tiles(o, 4);
  o.render.jpeg_quality_min = 95;  // the one quality: the same image
  const auto same = Tiles(o, 4);
  o.render.jpeg_quality_min = 20;
  const auto drawn = Tiles(o, 4);
  int differing = 0;
  for (int i = 0; i < 4; ++i) {
    CHECK(cv::norm(fixed[i], same[i], cv::NORM_INF) == 0);
    differing += cv::norm(fixed[i], drawn[i], cv::NORM_INF) > 0;
  }
  CHECK(differing >= 3);
  o.render.jpeg_quality_min = 96;
  const std::string error = testing::ErrorOf(o);
  CHECK(error.find("jpeg_quality_min") != std::string::npos);
  CHECK(error.find("jpeg_quality = 95") != std::string::npos);
  o.render.jpeg_quality_min = 50, o.render.jpeg_quality = 0;
  CHECK(testing::ErrorOf(o).find("jpeg_quality_min") != std::string::npos);
}
