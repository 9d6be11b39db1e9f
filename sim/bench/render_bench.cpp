// Rendered tiles per second at 67 and 25 um/px, OpenCV on one thread (one core) unless
// --threads N is given. --write DIR also saves the first tile of each scale as PNG.
//   combmap_bench_render [--tiles N] [--threads N] [--write DIR]

#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "combmap/sim/simulator.hpp"

int main(int argc, char** argv) {
  int tiles = 20, threads = 1;
  std::string write_dir;
  CLI::App app{"Rendered tiles per second at 67 and 25 um/px"};
  app.add_option("--tiles", tiles, "tiles per scale")->check(CLI::Range(1, 100000));
  app.add_option("--threads", threads, "OpenCV threads")->check(CLI::Range(1, 1024));
  app.add_option("--write", write_dir, "save the first tile of each scale as PNG here");
  CLI11_PARSE(app, argc, argv);
  cv::setNumThreads(threads);
  for (double scale : {0.067, 0.025}) {
    combmap::sim::SimulatorOptions o;
    o.render.scale_mm_per_px = scale;
    o.gantry.season_days = 2;
    const auto t0 = std::chrono::steady_clock::now();
    combmap::sim::HiveSimulator sim(o);
    const auto plans = sim.PlanScans();
    const auto t1 = std::chrono::steady_clock::now();
    int done = 0;
    std::size_t cells = 0;
    for (const auto& plan : plans) {
      for (int j = 0; j < static_cast<int>(plan.tiles.size()) && done < tiles; ++j, ++done) {
        const combmap::Tile tile = sim.RenderTile(plan, j);
        cells += tile.ground_truth->cells.size();
        if (done == 0 && !write_dir.empty())
          cv::imwrite(write_dir + "/tile_" + std::to_string(static_cast<int>(scale * 1000)) + "um.png", tile.image);
      }
      if (done >= tiles) break;
    }
    const auto t2 = std::chrono::steady_clock::now();
    const double setup = std::chrono::duration<double>(t1 - t0).count();
    const double secs = std::chrono::duration<double>(t2 - t1).count();
    std::printf("scale %.3f mm/px: %.2f tiles/s (%d tiles, %.1f ms/tile, %.1f cells/tile, %d OpenCV threads; setup %.2f s)\n",
                scale, done / secs, done, 1000 * secs / done, static_cast<double>(cells) / done, threads, setup);
  }
  return 0;
}
