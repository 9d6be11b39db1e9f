// Cells a bee hides per tile, from one frame and from a burst of frames at each stop (docs/simulator.md,
// "Bursts at a stop"). For each tile of the first scans of a world it renders frames_per_stop frames
// and counts, from the simulator's truth: cells fully visible, partly occluded and hidden by a bee
// in frame 0 (one frame per stop), in the sharpest frame, in the per-pixel median (hidden where bees
// cover the cell in a majority of frames), and where no frame shows the cell at all (the bound a
// bee-mask-aware merge could reach). A pixel check backs the truth: a cell counts as clean in an
// image when its interior differs from the same tile rendered without bees by at most 4 grey levels
// on average.
//   combmap_bench_burst [--seed 7] [--tiles 30] [--frames 5] [--bee-coverage 0.35]

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cstdlib>
#include <string>
#include <vector>

#include "combmap/imaging/burst_fusion.hpp"
#include "combmap/sim/simulator.hpp"

using namespace combmap;

namespace {

// Per tile: cells in view; hidden by a bee (a body on the centre); not hidden; open cells with no
// bee on any of the 24 test points (kFullyVisible; capped cells are kCapped); clean by the pixel check.
struct Counts {
  double cells = 0, hidden = 0, full = 0, clean = 0;
  void Add(const TileGroundTruth& truth) {
    for (const auto& c : truth.cells) {
      ++cells;
      hidden += c.visibility == CellVisibility::kHiddenByBee;
      full += c.visibility == CellVisibility::kFullyVisible;
    }
  }
};

// Cells of the tile whose interior (0.8 of the radius) in `image` matches the bee-free render;
// with `hidden_only`, only those the truth calls hidden by a bee.
int CleanCells(const cv::Mat& image, const cv::Mat& bee_free, const TileGroundTruth& truth, bool hidden_only = false) {
  cv::Mat diff;
  cv::absdiff(image, bee_free, diff);
  int clean = 0;
  for (const auto& c : truth.cells) {
    if (hidden_only && c.visibility != CellVisibility::kHiddenByBee) continue;
    cv::Mat disk = cv::Mat::zeros(image.size(), CV_8UC1);
    const cv::Point centre(static_cast<int>(std::lround(c.centre_px.x())), static_cast<int>(std::lround(c.centre_px.y())));
    const int r = std::max(1, static_cast<int>(0.8 * c.radius_px));
    if (centre.x - r < 0 || centre.y - r < 0 || centre.x + r >= image.cols || centre.y + r >= image.rows) continue;
    const cv::Rect box(centre.x - r, centre.y - r, 2 * r + 1, 2 * r + 1);
    cv::Mat roi = disk(box);
    cv::circle(roi, {r, r}, r, cv::Scalar(255), cv::FILLED);
    clean += cv::mean(diff(box), roi)[0] <= 4;
  }
  return clean;
}

}  // namespace

int main(int argc, char** argv) {
  std::int64_t seed = 7;
  int tiles = 30, frames = 5;
  double coverage = 0.35;
  CLI::App app{"Cells a burst's fusions reveal under moving bees, against one frame"};
  app.add_option("--seed", seed, "world seed");
  app.add_option("--tiles", tiles, "tiles scored")->check(CLI::Range(1, 100000));
  app.add_option("--frames", frames, "frames per stop")->check(CLI::Range(2, 100));
  app.add_option("--bee-coverage", coverage, "share of the comb bees cover")->check(CLI::Range(0.0, 1.0));
  CLI11_PARSE(app, argc, argv);
  sim::SimulatorOptions o;
  o.seed = seed;
  o.gantry.season_days = 1;
  o.render.bee_coverage = coverage;
  o.burst.frames_per_stop = frames;
  o.gantry.seconds_per_tile = std::max(o.gantry.seconds_per_tile, frames * o.burst.seconds_per_frame + 1);
  const sim::HiveSimulator sim(o);
  sim::SimulatorOptions bare = o;
  bare.render.bee_coverage = 0;
  const sim::HiveSimulator bee_free_sim(bare);

  Counts first, sharpest, median, consensus, none_shows;
  int done = 0;
  double sharpest_s = 0, median_s = 0, consensus_s = 0;  // fusion time, summed over tiles
  double median_hidden_clean = 0, consensus_hidden_clean = 0;  // cells a fusion's truth calls hidden whose pixels are clean
  for (const auto& plan : sim.PlanScans()) {
    if (plan.side != 0) continue;
    for (int t = 0; t < static_cast<int>(plan.tiles.size()) && done < tiles; ++t, ++done) {
      const sim::RenderedBurst burst = sim.RenderBurst(plan, t);
      const std::vector<Tile>& shots = burst.frames;
      const std::vector<cv::Mat>& images = burst.images;
      const std::vector<cv::Mat>& masks = burst.bee_masks;
      const cv::Mat bee_free = bee_free_sim.RenderTile(plan, t).image;
      const auto t0 = std::chrono::steady_clock::now();
      const imaging::FusedBurst sharp = imaging::FuseBurst(images, imaging::BurstFusion::kSharpest);
      const auto t1 = std::chrono::steady_clock::now();
      const imaging::FusedBurst med = imaging::FuseBurst(images, imaging::BurstFusion::kMedian);
      const auto t2 = std::chrono::steady_clock::now();
      const imaging::FusedBurst agreed = imaging::FuseBurst(images, imaging::BurstFusion::kConsensus);
      const auto t3 = std::chrono::steady_clock::now();
      sharpest_s += std::chrono::duration<double>(t1 - t0).count();
      median_s += std::chrono::duration<double>(t2 - t1).count();
      consensus_s += std::chrono::duration<double>(t3 - t2).count();
      const TileGroundTruth agreed_truth = sim.TruthUnderBeeMask(plan, t, imaging::FusedOcclusion(masks, agreed));
      const TileGroundTruth med_truth = sim.TruthUnderBeeMask(plan, t, imaging::FusedOcclusion(masks, med));
      cv::Mat in_every_frame = masks[0].clone();
      for (const cv::Mat& m : masks) in_every_frame &= m;

      first.Add(*shots[0].ground_truth);
      first.clean += CleanCells(images[0], bee_free, *shots[0].ground_truth);
      sharpest.Add(*shots[static_cast<std::size_t>(sharp.frame)].ground_truth);
      sharpest.clean += CleanCells(sharp.image, bee_free, *shots[0].ground_truth);
      median.Add(med_truth);
      median.clean += CleanCells(med.image, bee_free, *shots[0].ground_truth);
      median_hidden_clean += CleanCells(med.image, bee_free, med_truth, true);
      consensus.Add(agreed_truth);
      consensus.clean += CleanCells(agreed.image, bee_free, *shots[0].ground_truth);
      consensus_hidden_clean += CleanCells(agreed.image, bee_free, agreed_truth, true);
      none_shows.Add(sim.TruthUnderBeeMask(plan, t, in_every_frame));
    }
    if (done >= tiles) break;
  }
  fmt::print("world seed {}, side 0, {} tiles of 1920 x 1080 px at 0.067 mm/px, bee_coverage {}, {} frames per stop "
             "{} s apart, bee_still_share {}, bee_walk_speed_mm_per_s {}\n",
             seed, done, coverage, frames, o.burst.seconds_per_frame, o.burst.bee_still_share,
             o.burst.bee_walk_speed_mm_per_s);
  fmt::print("{:<34} {:>8} {:>8} {:>11} {:>20} {:>15}\n", "cells per tile", "in view", "hidden", "not hidden",
             "open, fully visible", "clean (pixels)");
  auto row = [&](const char* name, const Counts& c, bool pixels) {
    const std::string clean = pixels ? fmt::format("{:.1f}", c.clean / done) : "-";
    fmt::print("{:<34} {:>8.1f} {:>8.1f} {:>11.1f} {:>20.1f} {:>15}\n", name, c.cells / done, c.hidden / done,
               (c.cells - c.hidden) / done, c.full / done, clean);
  };
  row("one frame (burst_fuse: first)", first, true);
  row("sharpest frame", sharpest, true);
  row("median of the burst", median, true);
  row("consensus of the burst", consensus, true);
  row("bound: hidden in every frame", none_shows, false);
  fmt::print("of the hidden cells, clean by the pixel check: median {:.1f}, consensus {:.1f} per tile\n",
             median_hidden_clean / done, consensus_hidden_clean / done);
  fmt::print("fusion time per tile (this thread): sharpest {:.1f} ms, median {:.1f} ms, consensus {:.1f} ms\n",
             1e3 * sharpest_s / done, 1e3 * median_s / done, 1e3 * consensus_s / done);
  return 0;
}
