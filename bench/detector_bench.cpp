// Detector benchmark: time per 1920 x 1080 simulated tile at 67 um/px (bees 35 %), median over
// tiles. Goals on this 2-core machine: CHT <= 150 ms, YOLO <= 400 ms. The YOLO model also runs in
// PyTorch eager (2 threads) on the same tiles in the same run (training/yolo/time_torch.py through
// Debian's /usr/bin/python3) and the ratio is printed; goal: OpenCV DNN no slower than PyTorch.
// Faster R-CNN joins here the same way.

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <unistd.h>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include "combmap/model_path.hpp"
#include "combmap/sim/simulator.hpp"
#include "hough_detector.hpp"
#include "yolo_detector.hpp"

namespace {

template <class Detect>
std::pair<double, double> MedianMs(const std::vector<combmap::Tile>& tiles, Detect&& detect) {
  std::vector<double> ms;
  std::size_t cells = 0;
  detect(tiles.front());  // warm-up (first inference allocates)
  for (const auto& tile : tiles) {
    const auto start = std::chrono::steady_clock::now();
    cells += detect(tile);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
  }
  std::sort(ms.begin(), ms.end());
  return {ms[ms.size() / 2], static_cast<double>(cells) / tiles.size()};
}

// Runs a command, returns its stdout (empty if it failed).
std::string Capture(const std::string& command) {
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  if (!pipe) return {};
  std::string out;
  std::array<char, 512> buffer{};
  while (fgets(buffer.data(), buffer.size(), pipe.get())) out += buffer.data();
  return out;
}

// YOLO: the shipped model through the stage's code, then the same weights in PyTorch eager.
void BenchYolo(const std::vector<combmap::Tile>& tiles) {
  namespace fs = std::filesystem;
  const combmap::detect_yolo::YoloOptions yolo_options;
  fs::path onnx, weights;
  try {
    onnx = combmap::ResolveModelPath(fs::path(), yolo_options.model);
    weights = combmap::ResolveModelPath(fs::path(), fs::path(yolo_options.model).replace_extension(".pt"));
  } catch (const std::exception& e) {
    fmt::print("  YOLO: skipped, {}\n", e.what());
    return;
  }
  const combmap::detect_yolo::YoloCellDetector yolo(onnx, yolo_options);
  const auto [yolo_ms, yolo_cells] = MedianMs(tiles, [&](const combmap::Tile& t) {
    return yolo.Detect(t.image, t.scale_mm_per_px).size();
  });
  fmt::print("  YOLO OpenCV DNN {}x{}      {:7.1f} ms  {:5.0f} detections/tile  (goal <= 400 ms)\n",
             yolo_options.input_width_px, yolo_options.input_height_px, yolo_ms, yolo_cells);

  const fs::path dir = fs::temp_directory_path() / fmt::format("combmap_bench_{}", getpid());
  fs::create_directories(dir);
  std::string files;
  for (std::size_t i = 0; i < tiles.size(); ++i) {
    const fs::path f = dir / fmt::format("tile{:02}.png", i);
    cv::imwrite(f.string(), tiles[i].image);
    files += " " + f.string();
  }
  const double factor = tiles[0].scale_mm_per_px / yolo_options.working_scale_mm_per_px;
  const std::string command = fmt::format(
      "/usr/bin/python3 {}/training/yolo/time_torch.py --weights {} --threads 2 --factor {} --input {}x{} --conf {}{} 2>&1",
      COMBMAP_SOURCE_DIR, weights.string(), factor, yolo_options.input_height_px, yolo_options.input_width_px,
      yolo_options.confidence_threshold, files);
  const std::string reply = Capture(command);
  fs::remove_all(dir);
  double torch_ms = 0, torch_cells = 0;
  if (std::sscanf(reply.c_str(), "median_ms %lf detections_per_tile %lf", &torch_ms, &torch_cells) != 2) {
    fmt::print("  YOLO PyTorch eager: failed ({}): {}\n", command, reply);
    return;
  }
  fmt::print("  YOLO PyTorch eager, 2 threads  {:7.1f} ms  {:5.0f} detections/tile\n", torch_ms, torch_cells);
  fmt::print("  YOLO OpenCV DNN / PyTorch eager = {:.2f} (goal <= 1: no slower than PyTorch)\n", yolo_ms / torch_ms);
}

}  // namespace

int main() {
  combmap::sim::SimulatorOptions o;
  o.gantry.season_days = 1;
  o.render.bee_coverage = 0.35;
  const combmap::sim::HiveSimulator sim(o);
  const auto plan = sim.PlanScans().front();
  std::vector<combmap::Tile> tiles;
  for (int t = 0; t < 12; ++t) tiles.push_back(sim.RenderTile(plan, t * 7));
  cv::setNumThreads(2);

  fmt::print("detector on {} tiles of {}x{} px at {} mm/px (median per tile, OpenCV {} threads)\n", tiles.size(),
             tiles[0].image.cols, tiles[0].image.rows, tiles[0].scale_mm_per_px, cv::getNumThreads());
  for (const auto& [contrast, denoise] : std::vector<std::pair<std::string, std::string>>{
           {"clahe", "bilateral"}, {"clahe", "gaussian"}, {"equalize", "gaussian"}}) {
    combmap::detect_cht::HoughOptions options;
    options.contrast = contrast;
    options.denoise = denoise;
    const auto [ms, cells] = MedianMs(tiles, [&](const combmap::Tile& t) {
      return combmap::detect_cht::DetectCells(t.image, t.scale_mm_per_px, options).size();
    });
    fmt::print("  CHT {:8} + {:9}  {:7.1f} ms  {:5.0f} detections/tile  (goal <= 150 ms)\n", contrast, denoise, ms, cells);
  }

  BenchYolo(tiles);
}
