// Builds docs/simulator-vs-real.png: a real Scanning Bee tile (about 33 um/px) downscaled next to
// a simulated tile rendered at the same scale, both labelled.
//   combmap_sim_compare REAL_TILE.jpg OUT.png [seed]

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <cstdlib>

#include "combmap/sim/simulator.hpp"

int main(int argc, char** argv) {
  if (argc < 3) { std::fprintf(stderr, "usage: %s REAL_TILE.jpg OUT.png [seed]\n", argv[0]); return 2; }
  const cv::Mat real = cv::imread(argv[1], cv::IMREAD_GRAYSCALE);
  if (real.empty()) { std::fprintf(stderr, "cannot read %s\n", argv[1]); return 1; }
  combmap::sim::SimulatorOptions o;
  o.seed = argc > 3 ? std::atoll(argv[3]) : 7;
  o.render.scale_mm_per_px = 0.033;
  o.render.bee_coverage = 0.35;
  o.gantry.season_days = 3;
  combmap::sim::HiveSimulator sim(o);
  const auto plans = sim.PlanScans();
  // A tile in the middle of side 0, over the brood nest's edge.
  const auto& plan = plans.at(2);
  const int j = static_cast<int>(plan.tiles.size()) / 2 + 3;
  const cv::Mat render = sim.RenderTile(plan, j).image;
  const cv::Size half(960, 540);
  cv::Mat a, b;
  cv::resize(real, a, half, 0, 0, cv::INTER_AREA);
  cv::resize(render, b, half, 0, 0, cv::INTER_AREA);
  cv::Mat fig(half.height + 40, half.width * 2 + 10, CV_8U, cv::Scalar(255));
  a.copyTo(fig(cv::Rect(0, 40, half.width, half.height)));
  b.copyTo(fig(cv::Rect(half.width + 10, 40, half.width, half.height)));
  cv::putText(fig, "real (Scanning Bee 2024, MIT), ~33 um/px", {10, 28}, cv::FONT_HERSHEY_SIMPLEX, 0.8, cv::Scalar(0), 2);
  cv::putText(fig, "combmap_sim render, 33 um/px", {half.width + 20, 28}, cv::FONT_HERSHEY_SIMPLEX, 0.8, cv::Scalar(0), 2);
  cv::imwrite(argv[2], fig);
  return 0;
}
