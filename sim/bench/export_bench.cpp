// Wall time of a small export of every dataset kind: the settings of sim/tests/datasets_test.cpp
// (seed 3, 5 days, 2 scans a day, side 0, 320 x 240 px tiles over a 5 x 4-tile region, at most
// 12 tiles a scan). The test checks what is exported; this prints how long it takes (it once
// was a timed unit test: < 30 s).
//   combmap_bench_export [--repeats N] [--out DIR]

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "combmap/sim/datasets.hpp"

int main(int argc, char** argv) {
  int repeats = 3;
  std::filesystem::path out = std::filesystem::temp_directory_path() / "combmap_bench_export";
  CLI::App app{"Dataset export speed on a small simulated world"};
  app.add_option("--repeats", repeats, "exports timed")->check(CLI::Range(1, 1000));
  app.add_option("--out", out, "scratch output directory");
  CLI11_PARSE(app, argc, argv);
  combmap::sim::ExportOptions o;
  o.sim.seed = 3;
  o.sim.gantry.season_days = 5;
  o.sim.gantry.scans_per_day = 2;
  o.sim.render.image_width_px = 320;
  o.sim.render.image_height_px = 240;
  o.sim.gantry.tile_overlap = 0.2;
  o.sim.gantry.scan_region_side0_mm = {150, 80, 230, 130};
  o.dataset.days = 5;
  o.dataset.max_tiles_per_scan = 12;
  o.dataset.split_region_mm = 8;
  o.dataset.map_initial_scans = 5;
  using combmap::sim::DatasetKind;
  const std::vector<DatasetKind> all = {DatasetKind::kDetection, DatasetKind::kClassification, DatasetKind::kTriplets,
                                        DatasetKind::kTilePairs, DatasetKind::kMapPairs};
  std::vector<double> seconds;
  std::int64_t tiles = 0;
  for (int r = 0; r < repeats; ++r) {
    std::filesystem::remove_all(out);
    const auto t0 = std::chrono::steady_clock::now();
    tiles = combmap::sim::ExportDatasets(o, all, out, "combmap_bench_export").tiles_rendered;
    seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::filesystem::remove_all(out);
  std::sort(seconds.begin(), seconds.end());
  fmt::print("dataset export (all kinds, seed 3, 10 scans, {} tiles of 320 x 240 px): median {:.2f} s, min {:.2f} s of {} runs\n",
             tiles, seconds[seconds.size() / 2], seconds.front(), repeats);
}
