// Faster R-CNN benchmark: time per 1920 x 1080 simulated tile (67 um/px, bees 35 %), median over
// tiles, of the C++ stage (OpenCV DNN + glue) and of the same model in PyTorch eager (2 threads,
// training/frcnn/bench_torch.py on the same tile images), with the ratio. Goal (reduced model,
// this 2-core machine): <= 1.5 s per tile, no slower than PyTorch.
//
//   combmap_bench_frcnn [SETTINGS.yaml [CHECKPOINT.pth]]   (defaults: models/cell_frcnn_r18.*)

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include "combmap/sim/simulator.hpp"
#include "frcnn_detector.hpp"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  const fs::path source = COMBMAP_SOURCE_DIR;
  const fs::path settings = argc > 1 ? fs::path(argv[1]) : source / "models/cell_frcnn_r18.yaml";
  const fs::path weights = argc > 2 ? fs::path(argv[2]) : source / "models/cell_frcnn_r18.pth";
  cv::setNumThreads(2);
  combmap::sim::SimulatorOptions o;
  o.gantry.season_days = 1;
  o.render.bee_coverage = 0.35;
  const combmap::sim::HiveSimulator sim(o);
  const auto plan = sim.PlanScans().front();
  const fs::path dir = fs::temp_directory_path() / fmt::format("combmap_bench_frcnn_{}", getpid());
  fs::create_directories(dir);
  std::vector<combmap::Tile> tiles;
  std::string images;
  for (int t = 0; t < 8; ++t) {
    tiles.push_back(sim.RenderTile(plan, t * 11));
    const auto png = dir / fmt::format("tile{}.png", t);
    cv::imwrite(png.string(), tiles.back().image);
    images += " " + png.string();
  }
  const combmap::detect_frcnn::FasterRcnn model(settings);
  model.Detect(tiles[0].image);  // warm-up (allocations, OpenCV's layer setup)
  std::vector<double> ms;
  std::size_t cells = 0;
  for (const auto& tile : tiles) {
    const auto start = std::chrono::steady_clock::now();
    const auto raw = model.Detect(tile.image);
    cells += combmap::detect_frcnn::ToCells(raw, 0.05, 0.3).size();
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
  }
  std::sort(ms.begin(), ms.end());
  const double cpp_ms = ms[ms.size() / 2];
  fmt::print("Faster R-CNN {} on {} tiles of {}x{} px (median per tile, 2 threads)\n", settings.filename().string(),
             tiles.size(), tiles[0].image.cols, tiles[0].image.rows);
  fmt::print("  C++ (OpenCV DNN + glue)  {:8.1f} ms  {:4} detections/tile  (goal <= 1500 ms)\n", cpp_ms, cells / tiles.size());

  if (!fs::exists(weights)) {
    fmt::print("  PyTorch eager: skipped, no checkpoint {}\n", weights.string());
  } else {
    const std::string cmd = fmt::format("/usr/bin/python3 {} --weights {} --settings {} --images{} 2>/dev/null",
                                        (source / "training/frcnn/bench_torch.py").string(), weights.string(),
                                        settings.string(), images);
    double torch_ms = -1;
    std::size_t torch_cells = 0;
    if (FILE* p = popen(cmd.c_str(), "r")) {
      char line[256];
      while (fgets(line, sizeof line, p))
        if (std::sscanf(line, "median_ms %lf detections %zu", &torch_ms, &torch_cells) == 2) break;
      pclose(p);
    }
    if (torch_ms < 0) {
      fmt::print("  PyTorch eager: failed ({})\n", cmd);
    } else {
      fmt::print("  PyTorch eager (torchvision) {:8.1f} ms  {:4} detections/tile\n", torch_ms, torch_cells);
      fmt::print("  ratio C++ / PyTorch: {:.2f} (goal <= 1)\n", cpp_ms / torch_ms);
    }
  }
  fs::remove_all(dir);
}
