// How long the map pictures take for a map of 20,000 cells (goal: under 2 s per view), drawing
// and PNG writing timed apart. Run: build/bin/combmap_bench_viewer [cells] [repeats]
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdlib>
#include <filesystem>

#include "combmap/viewer/map_pictures.hpp"
#include "combmap/viewer/scan_mosaic.hpp"
#include "test_maps.hpp"

using namespace combmap::viewer;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  const int cells = argc > 1 ? std::atoi(argv[1]) : 20000;
  const int repeats = argc > 2 ? std::atoi(argv[2]) : 3;
  const int cols = std::max(1, static_cast<int>(std::lround(std::sqrt(cells * 2.0))));
  const combmap::CombMap map = testing::LatticeMap(cells, cols, {5, 5}, 11, 5);
  // One scan's worth of tiles under it for the debug view: 90 tiles of 1920 x 1080 at 67 um/px.
  const auto tiles = testing::TilesOver(map, 10, 9, {60, 36}, {100, 55}, 8, {1920, 1080}, 0.067);
  const auto t0 = Clock::now();
  MosaicBuilder builder(PictureOptions{}.px_per_mm);
  for (const auto& t : tiles) builder.Add(t);
  const ScanMosaic mosaic = builder.Build(PictureOptions{}.max_image_px);
  const double mosaic_s = std::chrono::duration<double>(Clock::now() - t0).count();
  const auto dir = std::filesystem::temp_directory_path() / "combmap_bench_viewer";
  fmt::print("{} cells ({} columns of the hexagonal lattice), defaults px_per_mm {} and max_image_px {}\n", cells, cols,
             PictureOptions{}.px_per_mm, PictureOptions{}.max_image_px);
  fmt::print("stitching 90 tiles of 1920x1080 (downscaling as they arrive, then blending): {:.2f} s, mosaic {}x{}\n", mosaic_s,
             mosaic.image.cols, mosaic.image.rows);
  // Wall time depends on what else the machine runs; process CPU time (all threads) does not.
  fmt::print("{:<10} {:>10} {:>12} {:>10} {:>11} {:>10} {:>14}\n", "view", "draw [s]", "draw cpu [s]", "png [s]", "png cpu [s]", "total [s]", "picture");
  for (View v : {View::kSpatial, View::kSemantic, View::kDebug}) {
    double draw = 1e9, write = 1e9, draw_cpu = 1e9, write_cpu = 1e9;
    cv::Mat picture;
    for (int r = 0; r < repeats; ++r) {
      const auto a = Clock::now();
      const std::clock_t cpu = std::clock();
      picture = Render(v, map, &mosaic, 8, PictureOptions{});
      draw_cpu = std::min(draw_cpu, static_cast<double>(std::clock() - cpu) / CLOCKS_PER_SEC);
      const auto b = Clock::now();
      const std::clock_t cpu_png = std::clock();
      WritePng(dir / fmt::format("{}.png", ToString(v)), picture);
      write_cpu = std::min(write_cpu, static_cast<double>(std::clock() - cpu_png) / CLOCKS_PER_SEC);
      const auto c = Clock::now();
      draw = std::min(draw, std::chrono::duration<double>(b - a).count());
      write = std::min(write, std::chrono::duration<double>(c - b).count());
    }
    fmt::print("{:<10} {:>10.3f} {:>12.3f} {:>10.3f} {:>11.3f} {:>10.3f} {:>9}x{:<5}\n", ToString(v), draw, draw_cpu, write,
               write_cpu, draw + write, picture.cols, picture.rows);
  }
  std::filesystem::remove_all(dir);
  return 0;
}
