// 100 cell crops through classify.xresnet's path (crop, normalise, OpenCV DNN in batches) and the
// same model in PyTorch eager (bench_torch.py, spawned with /usr/bin/python3) in the same run.
// Targets (issue 6): under 500 ms per 100 crops, and no slower than PyTorch.
//   combmap_bench_classify [MODEL.onnx] [--crops 100] [--batch 50] [--threads 2] [--runs 10]

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <opencv2/core/utility.hpp>
#include <string>
#include <vector>

#include "combmap/classifier/cell_classifier.hpp"
#include "combmap/sim/simulator.hpp"

namespace {
double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}
}  // namespace

int main(int argc, char** argv) {
  std::string model = COMBMAP_CLASSIFY_MODEL;
  int crops = 100, batch = 50, threads = 2, runs = 10;  // batch: the classify stage's default
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto next = [&] { return i + 1 < argc ? std::stoi(argv[++i]) : throw std::invalid_argument(a + " needs a value"); };
    if (a == "--crops") crops = next();
    else if (a == "--batch") batch = next();
    else if (a == "--threads") threads = next();
    else if (a == "--runs") runs = next();
    else model = a;
  }
  cv::setNumThreads(threads);
  combmap::classifier::CellClassifier net(model);

  // A brood-nest tile of the simulator; detections at the true centres, repeated up to `crops`.
  combmap::sim::SimulatorOptions o;
  o.gantry.season_days = 1;
  combmap::sim::HiveSimulator sim(o);
  const combmap::Tile tile = sim.RenderTile(sim.PlanScans().front(), 44);
  std::vector<combmap::Detection> dets;
  while (static_cast<int>(dets.size()) < crops)
    for (const auto& c : tile.ground_truth->cells) {
      if (static_cast<int>(dets.size()) == crops) break;
      combmap::Detection d;
      d.centre_px = c.centre_px;
      d.radius_px = c.radius_px;
      dets.push_back(d);
    }

  std::vector<double> total_ms, dnn_ms;
  for (int r = 0; r <= runs; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto cut = net.CropDetections(tile.image, dets, tile.scale_mm_per_px, net.card().crop_mm);
    const auto t1 = std::chrono::steady_clock::now();
    const auto p = net.Classify(cut, batch);
    const auto t2 = std::chrono::steady_clock::now();
    if (r == 0) continue;  // warm-up
    total_ms.push_back(std::chrono::duration<double, std::milli>(t2 - t0).count());
    dnn_ms.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
  }
  const double ours = Median(total_ms);
  fmt::print("model {}\n", model);
  fmt::print("OpenCV DNN ({} threads, batch {}): {} crops in {:.1f} ms median of {} runs (crop {:.1f} ms, net {:.1f} ms); "
             "target < 500 ms per 100 crops: {}\n",
             threads, batch, crops, ours, runs, ours - Median(dnn_ms), Median(dnn_ms),
             ours * 100.0 / crops < 500 ? "met" : "NOT met");

  const std::string cmd = fmt::format("/usr/bin/python3 {} {} {} {} {} {} 2>&1", COMBMAP_CLASSIFY_TORCH_SCRIPT, model, crops,
                                      batch, threads, runs);
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.c_str(), "r"), pclose);
  double torch_ms = -1;
  if (pipe) {
    char line[512];
    while (fgets(line, sizeof line, pipe.get())) {
      std::string s(line);
      fmt::print("  python: {}", s);
      if (s.rfind("torch_ms_per_run=", 0) == 0) torch_ms = std::stod(s.substr(17));
    }
  }
  if (torch_ms <= 0) {
    fmt::print("PyTorch eager: not measured (needs /usr/bin/python3 with torch, onnx, cv2)\n");
    return 0;
  }
  fmt::print("PyTorch eager ({} threads, batch {}): {:.1f} ms (network only)\n", threads, batch, torch_ms);
  fmt::print("ratio OpenCV DNN path / PyTorch eager: {:.2f} (network only: {:.2f}); no slower than PyTorch: {}\n", ours / torch_ms,
             Median(dnn_ms) / torch_ms, ours <= torch_ms ? "met" : "NOT met");
  return 0;
}
