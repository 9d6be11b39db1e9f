// Map benchmark (issue 7): a full comb side (90 tiles a scan) end to end — simulator, YOLO,
// descriptors, classifier, map — scan after scan, with the time each scan takes and the
// process's resident memory when it ends. Prints figures; asserts nothing.
//
//   combmap_bench_map [--scans N] [--initial N] [--opencv-threads N] [--out DIR] [--set NODE.PARAM=VALUE ...]
//   combmap_bench_map --record DIR [--record-format png|jpg] [--scans N] [--set gantry.PARAM=VALUE ...]
//   combmap_bench_map --replay DIR [--initial N] [--opencv-threads N] [--out DIR] [--set NODE.PARAM=VALUE ...]
//
// --record writes the simulator's tiles of those scans to DIR (manifest.csv and an image a tile,
// gantry.record_folder) and stops; --replay runs the same pipeline with gantry.folder reading
// them back (decoding included, no renderer: what re-processing a camera archive costs). PNG is
// lossless, so a replay of a PNG recording gives the simulated run's maps byte for byte; the
// simulator's figures and the replay's are two rows to report side by side.
//
// It runs pipelines/week.yaml itself — the same world (held-out seed 101, docs/datasets.md),
// detector threshold, models and map settings as the figures of docs/map.md — without its
// pictures, RViz and scoring nodes (what they cost is output, not mapping), stopped after
// --scans scans (default 11: the week's 5 initial scans and 6 update scans). --initial
// overrides map.initial_scans (default: the week pipeline's 5). --set (repeatable) overrides any
// parameter as `combmap run --set` does: another classifier, its views, the world's seed.
// --opencv-threads overrides the pipeline's top-level opencv_threads (0: OpenCV's default).
//
// Seconds per scan are measured between the map's snapshots (scan_NNNNNN.cmap appear when a
// scan is merged); memory is sampled every 50 ms from /proc/self/statm, and the peak resident
// set is the kernel's (getrusage ru_maxrss); the process's CPU time (getrusage) is taken at each
// scan's end too. The goal (issue 21): under 20 s a scan on 2 cores, and memory that stays flat
// however many scans are replayed (a season: 120 scans, extrapolated from the replay's slope). Then the run's profile: each stage's share of
// the CPU time and the runtime's (combmap/run_profile.hpp, docs/performance.md).

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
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
#include "map_bench_pipeline.hpp"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double ResidentMiB() {
  std::ifstream statm("/proc/self/statm");
  long pages = 0, resident = 0;
  statm >> pages >> resident;
  return static_cast<double>(resident) * static_cast<double>(::sysconf(_SC_PAGESIZE)) / (1 << 20);
}

// The process's CPU time so far (user + system, all threads): on a shared machine it says what a
// scan costs where wall time says how busy the machine was.
double ProcessCpuSeconds() {
  rusage ru{};
  ::getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) + 1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

// Least-squares slope of y over x (0 for fewer than two points).
double Slope(const std::vector<double>& x, const std::vector<double>& y) {
  const double n = static_cast<double>(x.size());
  if (x.size() < 2) return 0;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) sx += x[i], sy += y[i], sxx += x[i] * x[i], sxy += x[i] * y[i];
  const double d = n * sxx - sx * sx;
  return d > 0 ? (n * sxy - sx * sy) / d : 0;
}

// The process's peak resident set so far, as the kernel counts it (Linux: in KiB).
double PeakResidentMiB() {
  rusage ru{};
  ::getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_maxrss) / 1024.0;
}

// A node's parameter as the run uses it (the pipeline's, unless overridden), or `fallback`.
int IntParam(const combmap::PipelineSpec& spec, const std::string& node, const std::string& name, int fallback) {
  int value = fallback;
  for (const auto& p : spec.FindNode(node)->params)  // in the order they apply: the last wins
    if (p.params[name]) value = p.params[name].as<int>();
  return value;
}

// --record: the simulator's tiles of `scans` scans into `folder`; prints what it took.
int Record(const combmap::PipelineSpec& week, const combmap::PluginRegistry& registry, const fs::path& folder,
           const std::string& format, combmap::Diagnostics* d) {
  fs::remove_all(folder);
  const auto spec = combmap::bench::RecordPipeline(week, format);
  combmap::ValidatePipeline(spec, registry, d);
  d->ThrowIfAny("bench record pipeline");
  combmap::RunOptions o;
  o.quiet = true;
  o.output_dir = folder;
  const double cpu0 = ProcessCpuSeconds();
  const auto summary = combmap::RunPipeline(spec, registry, o);
  if (summary.status != "ok") {
    std::cerr << "bench record run failed: " << summary.status << "\n";
    return 1;
  }
  fmt::print("recorded {} scans ({} tiles, {}) of world seed {} into {} in {:.1f} s, {:.1f} s CPU (rendering and encoding)\n",
             combmap::bench::RecordedScans(folder), summary.messages_done, format, IntParam(week, "gantry", "seed", 0),
             folder.string(), summary.wall_seconds, ProcessCpuSeconds() - cpu0);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  int scans = 11, initial = -1, opencv_threads = -1;
  fs::path out = fs::temp_directory_path() / "combmap-bench-map";
  fs::path record, replay;
  std::string record_format = "png";
  std::vector<std::string> sets;
  CLI::App app{"A week-like pipeline's scans on the simulator: time, CPU and memory per scan and per stage"};
  auto* scans_option = app.add_option("--scans", scans, "scans in all (initial + update)")->check(CLI::Range(2, 100000));
  app.add_option("--initial", initial, "scans the initial map is built from (default: map.update's initial_scans)")
      ->check(CLI::Range(1, 100000));
  app.add_option("--opencv-threads", opencv_threads, "cv::setNumThreads for the run (0: OpenCV's default)")
      ->check(CLI::Range(0, 1024));
  app.add_option("--out", out, "output directory (emptied first)");
  app.add_option("--set", sets, "a pipeline parameter NODE.PARAM=VALUE (repeatable)");
  auto* record_option = app.add_option("--record", record, "write the simulator's tiles of --scans scans to this folder (emptied first: the run's outputs, the tiles in recording/) and stop");
  app.add_option("--record-format", record_format, "the recorded images' format (png: lossless)")
      ->check(CLI::IsMember({"png", "jpg"}));
  app.add_option("--replay", replay, "read the tiles from this --record folder (gantry.folder) instead of rendering them")
      ->excludes(record_option)
      ->check(CLI::ExistingDirectory);
  CLI11_PARSE(app, argc, argv);
  if (!std::getenv("COMBMAP_MODEL_PATH")) ::setenv("COMBMAP_MODEL_PATH", COMBMAP_SOURCE_DIR "/models", 1);
  fs::remove_all(out);

  combmap::Diagnostics d;
  if (!replay.empty()) {
    // The recording fixed the world and the scans: a simulator setting would silently not apply.
    for (const auto& s : sets)
      if (s.rfind("gantry.", 0) == 0) {
        std::cerr << "combmap_bench_map: --set " << s << " sets the simulator, which --replay does not run (record with it)\n";
        return 2;
      }
    const int recorded = combmap::bench::RecordedScans(replay);
    if (scans_option->count() > 0 && scans != recorded) {
      std::cerr << "combmap_bench_map: --scans " << scans << " but " << replay.string() << " holds " << recorded << " scans\n";
      return 2;
    }
    scans = recorded;
  }
  auto spec = combmap::bench::WeekPipeline(COMBMAP_SOURCE_DIR "/pipelines/week.yaml", scans, initial, sets, &d);
  d.ThrowIfAny("bench pipeline");
  combmap::PluginRegistry registry(combmap::PluginRegistry::DefaultSearchPath());
  if (!record.empty()) return Record(spec, registry, record, record_format, &d);
  // A replay's world is the recording's (its log says which); the simulator's seed otherwise.
  const std::string world = replay.empty() ? fmt::format("world seed {}", IntParam(spec, "gantry", "seed", 0)) : "the recorded world: its effective_pipeline.yaml";
  if (!replay.empty()) spec = combmap::bench::ReplayPipeline(spec, replay);
  initial = IntParam(spec, "map", "initial_scans", 5);  // 5: map.update's default
  if (scans <= initial) {
    std::cerr << "combmap_bench_map: --scans (" << scans << ") must exceed the initial scans (" << initial << ")\n";
    return 2;
  }
  if (opencv_threads >= 0) spec.opencv_threads = opencv_threads;
  combmap::ValidatePipeline(spec, registry, &d);
  d.ThrowIfAny("bench pipeline");

  struct ScanEnd {
    std::string file;
    double at_s, cpu_s, resident_mib;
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
          ends.push_back({name, now, ProcessCpuSeconds(), rss});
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
  fmt::print("map benchmark: pipelines/week.yaml (side 0, 90 tiles a scan, {}), {} scans, initial map from {}, "
             "{} threads available, opencv_threads {}, tiles {}\n",
             world, scans, initial, std::thread::hardware_concurrency(), spec.opencv_threads,
             replay.empty() ? std::string("rendered by gantry.sim") : "replayed from " + replay.string() + " (gantry.folder)");
  for (const auto& s : sets) fmt::print("  --set {}\n", s);
  fmt::print("{:<22} {:>10} {:>10} {:>12}\n", "snapshot", "s/scan", "CPU s/scan", "resident MiB");
  std::vector<double> per_scan, cpu_per_scan, scan_number, resident;
  for (std::size_t i = 0; i < ends.size(); ++i) {
    const double dt = i == 0 ? ends[i].at_s / initial : ends[i].at_s - ends[i - 1].at_s;
    const double cpu = i == 0 ? ends[i].cpu_s / initial : ends[i].cpu_s - ends[i - 1].cpu_s;
    if (i > 0) {
      per_scan.push_back(dt);
      cpu_per_scan.push_back(cpu);
      scan_number.push_back(static_cast<double>(initial + i));
      resident.push_back(ends[i].resident_mib);
    }
    fmt::print("{:<22} {:>10.1f} {:>10.1f} {:>12.0f}{}\n", ends[i].file, dt, cpu, ends[i].resident_mib,
               i == 0 ? "  (initial map: mean of its scans)" : "");
  }
  if (per_scan.empty()) return 0;
  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  const double wall = median(per_scan), cpu = median(cpu_per_scan);
  const double load = [] {
    double l[1] = {0};
    return ::getloadavg(l, 1) == 1 ? l[0] : -1;
  }();
  fmt::print("update scans: median {:.1f} s/scan (goal < 20 s, issue 21), {:.2f} s/tile; median CPU {:.1f} s/scan "
             "(/ {} threads = {:.1f} s: the scan's wall time on an idle machine if the work spread evenly); load average at the end {:.1f}\n",
             wall, wall / 90, cpu, std::thread::hardware_concurrency(), cpu / std::max(1u, std::thread::hardware_concurrency()), load);
  fmt::print("resident memory after the first update scan {:.0f} MiB, after the last {:.0f} MiB (growth {:+.0f} MiB over {} scans); peak {:.0f} MiB\n",
             ends[1].resident_mib, ends.back().resident_mib, ends.back().resident_mib - ends[1].resident_mib,
             ends.size() - 2, peak_mib);
  fmt::print("peak resident memory (getrusage ru_maxrss): {:.0f} MiB\n", PeakResidentMiB());
  // A season of one side (60 days x 2 scans) from this replay: the median scan's time 120 times,
  // memory grown at the replay's fitted slope (the update scans', least squares).
  const double slope = Slope(scan_number, resident);
  fmt::print("season (120 scans of 90 tiles), extrapolated from these {} update scans: {:.2f} h at the median s/scan, "
             "{:.2f} h of CPU; resident memory slope {:+.2f} MiB/scan -> {:.0f} MiB at scan 120\n",
             per_scan.size(), 120 * wall / 3600, 120 * cpu / 3600, slope, ends.back().resident_mib + slope * (120 - scan_number.back()));
  fmt::print("{}", combmap::FormatRunProfile(summary));
  return 0;
}
