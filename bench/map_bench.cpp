// Map benchmark (issue 7): a full comb side (90 tiles a scan) end to end — simulator, YOLO,
// descriptors, classifier, map — scan after scan, with the time each scan takes and the
// process's resident memory when it ends. Prints figures; asserts nothing.
//
//   combmap_bench_map [--scans N] [--initial N] [--out DIR]
//
// It runs pipelines/week.yaml itself — the same world (held-out seed 101, docs/datasets.md),
// detector threshold, models and map settings as the figures of docs/map.md — without its
// pictures, RViz and scoring nodes (what they cost is output, not mapping), stopped after
// --scans scans (default 11: the week's 5 initial scans and 6 update scans). --initial
// overrides map.initial_scans (default: the week pipeline's 5).
//
// Seconds per scan are measured between the map's snapshots (scan_NNNNNN.cmap appear when a
// scan is merged); memory is sampled every 50 ms from /proc/self/statm, and the peak resident
// set is the kernel's (getrusage ru_maxrss). The goal: under 60 s a scan on 2 cores, and memory
// that stays flat however many scans are replayed. Then the run's profile: each stage's share of
// the CPU time and the runtime's (combmap/run_profile.hpp, docs/performance.md).

#include <fmt/format.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <thread>
#include <vector>

#include "combmap/diagnostics.hpp"
#include "combmap/pipeline.hpp"
#include "combmap/registry.hpp"
#include "combmap/run_profile.hpp"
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

// The process's peak resident set so far, as the kernel counts it (Linux: in KiB).
double PeakResidentMiB() {
  rusage ru{};
  ::getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_maxrss) / 1024.0;
}

// pipelines/week.yaml without its output sinks, stopped after `scans` scans; `initial` < 0
// keeps the pipeline's initial_scans.
combmap::PipelineSpec WeekPipeline(int scans, int initial, combmap::Diagnostics* d) {
  auto spec = combmap::ParsePipelineFile(COMBMAP_SOURCE_DIR "/pipelines/week.yaml", d);
  std::erase_if(spec.nodes, [](const combmap::NodeSpec& n) { return n.id == "pictures" || n.id == "rviz" || n.id == "score"; });
  combmap::ApplyOverride(&spec, fmt::format("gantry.max_scans={}", scans), d);
  if (initial >= 0) combmap::ApplyOverride(&spec, fmt::format("map.initial_scans={}", initial), d);
  return spec;
}

// The initial_scans the run uses (the pipeline's, unless overridden).
int InitialScans(const combmap::PipelineSpec& spec) {
  int initial = 5;  // map.update's default
  for (const auto& p : spec.FindNode("map")->params)  // in the order they apply: the last wins
    if (p.params["initial_scans"]) initial = p.params["initial_scans"].as<int>();
  return initial;
}

}  // namespace

int main(int argc, char** argv) {
  int scans = 11, initial = -1;
  fs::path out = fs::temp_directory_path() / "combmap-bench-map";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--scans")) scans = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--initial")) initial = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--out")) out = argv[i + 1];
  }
  if (!std::getenv("COMBMAP_MODEL_PATH")) ::setenv("COMBMAP_MODEL_PATH", COMBMAP_SOURCE_DIR "/models", 1);
  fs::remove_all(out);

  combmap::Diagnostics d;
  auto spec = WeekPipeline(scans, initial, &d);
  d.ThrowIfAny("bench pipeline");
  initial = InitialScans(spec);
  if (scans <= initial || initial < 1) {
    std::cerr << "usage: combmap_bench_map [--scans N] [--initial N < N] [--out DIR]\n";
    return 2;
  }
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
  fmt::print("map benchmark: pipelines/week.yaml (side 0, 90 tiles a scan, world seed {}), {} scans, initial map from {}, "
             "{} threads available\n",
             spec.FindNode("gantry")->params.front().params["seed"].as<int>(), scans, initial,
             std::thread::hardware_concurrency());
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
  fmt::print("peak resident memory (getrusage ru_maxrss): {:.0f} MiB\n", PeakResidentMiB());
  fmt::print("{}", combmap::FormatRunProfile(summary));
  return 0;
}
