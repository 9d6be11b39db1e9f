// Map benchmark (issue 7): a full comb side (90 tiles a scan) end to end — simulator, YOLO,
// descriptors, classifier, map — scan after scan, with the time each scan takes and the
// process's resident memory when it ends. Prints figures; asserts nothing.
//
//   combmap_bench_map [--scans N] [--initial N] [--out DIR]
//
// Seconds per scan are measured between the map's snapshots (scan_NNNNNN.cmap appear when a
// scan is merged); memory is sampled every 50 ms from /proc/self/statm. The goal: under 60 s a
// scan on 2 cores, and memory that stays flat however many scans are replayed.

#include <fmt/format.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <thread>

#include "combmap/diagnostics.hpp"
#include "combmap/pipeline.hpp"
#include "combmap/registry.hpp"
#include "combmap/runtime.hpp"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double ResidentMiB() {
  std::ifstream statm("/proc/self/statm");
  long pages = 0, resident = 0;
  statm >> pages >> resident;
  return static_cast<double>(resident) * static_cast<double>(::sysconf(_SC_PAGESIZE)) / (1 << 20);
}

std::string Pipeline(int scans, int initial) {
  // season_days: scans are two a day per side; side 0 only.
  return fmt::format(R"(version: 1
max_in_flight: 8
nodes:
  - {{id: gantry, stage: gantry.sim, params: {{side: 0, season_days: {}, scans_per_day: 2, bee_coverage: 0.3, seed: 7}}}}
  - {{id: detect, stage: detect_yolo.onnx, inputs: {{tile: gantry/tile}}, concurrency: 2, params: {{model: cell_yolo.onnx}}}}
  - {{id: describe, stage: describe_cells.xresnet, inputs: {{tile: gantry/tile, detections: detect/detections}},
     concurrency: 2, params: {{model: cell_descriptor.onnx}}}}
  - {{id: classify, stage: classify.xresnet, inputs: {{tile: gantry/tile, detections: detect/detections}},
     concurrency: 2, params: {{model: cell_classifier_w16.onnx}}}}
  - {{id: map, stage: map.update, inputs: {{tile: gantry/tile, detections: detect/detections,
     descriptors: describe/descriptors, classes: classify/classes}},
     params: {{initial_scans: {}, confusion_matrix_path: cell_classifier_w16_confusion.csv}}}}
  - {{id: counts, stage: map.counts, inputs: {{map: map/map, forecast: map/forecast}}}}
)",
                     scans / 2.0, initial);
}

}  // namespace

int main(int argc, char** argv) {
  int scans = 8, initial = 2;
  fs::path out = fs::temp_directory_path() / "combmap-bench-map";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--scans")) scans = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--initial")) initial = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--out")) out = argv[i + 1];
  }
  if (scans <= initial || initial < 1) {
    std::cerr << "usage: combmap_bench_map [--scans N] [--initial N < N] [--out DIR]\n";
    return 2;
  }
  if (!std::getenv("COMBMAP_MODEL_PATH")) ::setenv("COMBMAP_MODEL_PATH", COMBMAP_SOURCE_DIR "/models", 1);
  fs::remove_all(out);

  combmap::Diagnostics d;
  auto spec = combmap::ParsePipelineText(Pipeline(scans, initial), "bench-map.yaml", &d);
  combmap::PluginRegistry registry(combmap::PluginRegistry::DefaultSearchPath());
  combmap::ValidatePipeline(spec, registry, &d);
  d.ThrowIfAny("bench pipeline");

  struct ScanEnd {
    std::string file;
    double at_s, resident_mib;
  };
  std::vector<ScanEnd> ends;
  std::atomic<bool> done{false};
  double peak_mib = 0;
  const auto start = Clock::now();
  std::thread watcher([&] {
    std::set<std::string> seen;
    while (!done) {
      const double now = std::chrono::duration<double>(Clock::now() - start).count();
      const double rss = ResidentMiB();
      peak_mib = std::max(peak_mib, rss);
      std::error_code ec;
      for (const auto& e : fs::directory_iterator(out / "map", ec)) {
        const std::string name = e.path().filename().string();
        if (name.rfind("scan_", 0) == 0 && e.path().extension() == ".cmap" && seen.insert(name).second)
          ends.push_back({name, now, rss});
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  combmap::RunOptions o;
  o.quiet = true;
  o.output_dir = out;
  const auto summary = combmap::RunPipeline(spec, registry, o);
  done = true;
  watcher.join();
  if (summary.status != "ok") {
    std::cerr << "bench run failed: " << summary.status << "\n";
    return 1;
  }
  std::sort(ends.begin(), ends.end(), [](const ScanEnd& a, const ScanEnd& b) { return a.file < b.file; });
  fmt::print("map benchmark: side 0 (90 tiles a scan), {} scans, initial map from {}, {} threads available\n", scans,
             initial, std::thread::hardware_concurrency());
  fmt::print("{:<22} {:>10} {:>12}\n", "snapshot", "s/scan", "resident MiB");
  std::vector<double> per_scan;
  for (std::size_t i = 0; i < ends.size(); ++i) {
    const double dt = i == 0 ? ends[i].at_s / initial : ends[i].at_s - ends[i - 1].at_s;
    if (i > 0) per_scan.push_back(dt);
    fmt::print("{:<22} {:>10.1f} {:>12.0f}{}\n", ends[i].file, dt, ends[i].resident_mib, i == 0 ? "  (initial map: mean of its scans)" : "");
  }
  if (per_scan.empty()) return 0;
  std::vector<double> sorted = per_scan;
  std::sort(sorted.begin(), sorted.end());
  fmt::print("update scans: median {:.1f} s/scan (goal < 60 s), {:.2f} s/tile\n", sorted[sorted.size() / 2],
             sorted[sorted.size() / 2] / 90);
  fmt::print("resident memory after the first update scan {:.0f} MiB, after the last {:.0f} MiB (growth {:+.0f} MiB over {} scans); peak {:.0f} MiB\n",
             ends[1].resident_mib, ends.back().resident_mib, ends.back().resident_mib - ends[1].resident_mib,
             ends.size() - 2, peak_mib);
  return 0;
}
