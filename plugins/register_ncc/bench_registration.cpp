// Image registration benchmark and Tab. 6/7 figures on simulated scans.
//
//   combmap_bench_registration [--scans N] [--tiles-per-scan T] [--no-sift]
//
// Speed: NCC and SIFT for one pair of neighbouring 1920 x 1080 tiles at 67 um/px with the default
// window (1.3 mm), median over pairs, with OpenCV on one thread and on all cores (goal: NCC
// < 50 ms); the least squares over a 90-tile scan. Accuracy: the thesis's Tab. 6/7 layout (mean
// +- std of |error| in x and y, px) under the 2023 and the fixed odometry profile, over N scans
// (default 2) of side 0; goal: NCC + least squares halves the odometry error under 2023.
// Times are medians of wall-clock and of process CPU time: on a machine shared with other jobs
// the wall clock grows with the load, the CPU time does not.

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <opencv2/core/utility.hpp>
#include <random>
#include <string>

#include "combmap/registration/image_registration.hpp"
#include "combmap/registration/least_squares.hpp"
#include "combmap/sim/simulator.hpp"

using namespace combmap::registration;
using Clock = std::chrono::steady_clock;

namespace {

combmap::sim::SimulatorOptions Options(const std::string& profile) {
  combmap::sim::SimulatorOptions o;
  o.gantry.season_days = 30;
  o.gantry.num_sides = 1;
  o.odometry.odometry_profile = profile;
  return o;
}

double CpuMs() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec / 1e6;
}

struct Timing {
  double wall_ms = 0;  // median
  double cpu_ms = 0;   // median CPU time of the process (all threads): what a shared machine's load does not inflate
};

template <class F>
Timing Median(int repeats, F&& f) {
  std::vector<double> wall, cpu;
  for (int i = 0; i < repeats; ++i) {
    const auto start = Clock::now();
    const double cpu_start = CpuMs();
    f(i);
    cpu.push_back(CpuMs() - cpu_start);
    wall.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
  }
  std::sort(wall.begin(), wall.end());
  std::sort(cpu.begin(), cpu.end());
  return {wall[wall.size() / 2], cpu[cpu.size() / 2]};
}

}  // namespace

int main(int argc, char** argv) {
  int scans = 2, tiles_per_scan = 0;
  bool with_sift = true;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--scans") && i + 1 < argc) scans = std::stoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--tiles-per-scan") && i + 1 < argc) tiles_per_scan = std::stoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--no-sift")) with_sift = false;
    else {
      fmt::print(stderr, "usage: {} [--scans N] [--tiles-per-scan T] [--no-sift]\n", argv[0]);
      return 2;
    }
  }

  // ---- speed
  {
    const combmap::sim::HiveSimulator sim(Options("2023"));
    const auto plan = sim.PlanScans().front();
    // Horizontal (0-1, 4-5) and vertical (0-19, 4-15) neighbours.
    const std::vector<std::pair<int, int>> pairs = {{0, 1}, {4, 5}, {0, 19}, {4, 15}, {40, 41}, {41, 58}};
    std::vector<std::pair<combmap::Tile, combmap::Tile>> tiles;
    for (auto [a, b] : pairs) tiles.emplace_back(sim.RenderTile(plan, a), sim.RenderTile(plan, b));
    const int repeats = static_cast<int>(tiles.size()) * 3;
    fmt::print("one tile pair, {}x{} px at {} um/px, window +-1.3 mm, median of {} runs over {} pairs\n",
               tiles[0].first.image.cols, tiles[0].first.image.rows, tiles[0].first.scale_mm_per_px * 1000, repeats,
               tiles.size());
    const int threads = cv::getNumThreads();
    for (int t : {1, threads}) {
      cv::setNumThreads(t);
      const Timing ncc = Median(repeats, [&](int i) {
        const auto& [a, b] = tiles[i % tiles.size()];
        RegisterTilesNcc(a, b, {});
      });
      const Timing sift = Median(static_cast<int>(tiles.size()), [&](int i) {
        const auto& [a, b] = tiles[i % tiles.size()];
        RegisterTilesSift(a, b, {});
      });
      fmt::print("  OpenCV threads {}: NCC {:6.1f} ms wall, {:6.1f} ms CPU (goal < 50 ms)   SIFT {:6.1f} ms wall, {:6.1f} ms CPU\n",
                 t, ncc.wall_ms, ncc.cpu_ms, sift.wall_ms, sift.cpu_ms);
    }
    cv::setNumThreads(1);
    NccOptions full;
    full.working_scale = 1;
    const Timing reference = Median(static_cast<int>(tiles.size()), [&](int i) {
      const auto& [a, b] = tiles[i % tiles.size()];
      RegisterTilesNcc(a, b, full);
    });
    fmt::print("  NCC at full resolution only (working_scale 1), 1 thread: {:.1f} ms wall, {:.1f} ms CPU\n", reference.wall_ms,
               reference.cpu_ms);
    cv::setNumThreads(threads);

    std::mt19937 rng(1);
    std::normal_distribution<double> noise(0, 0.05);
    std::vector<Eigen::Vector2d> prior;
    std::vector<TileOffset> offsets;
    for (int r = 0; r < 9; ++r)
      for (int c = 0; c < 10; ++c) prior.emplace_back(34.7 * c, 19.5 * r);
    for (int r = 0; r < 9; ++r)
      for (int c = 0; c < 10; ++c) {
        const int i = r * 10 + c;
        if (c + 1 < 10) offsets.push_back({.a = i, .b = i + 1, .offset_mm = {34.7 + noise(rng), noise(rng)}});
        if (r + 1 < 9) offsets.push_back({.a = i, .b = i + 10, .offset_mm = {noise(rng), 19.5 + noise(rng)}});
      }
    fmt::print("  least squares, 90 tiles / {} pairs: {:.3f} ms\n\n", offsets.size(),
               Median(50, [&](int) { SolveTilePositions(prior, offsets); }).wall_ms);
    std::fflush(stdout);
  }

  // ---- Tab. 6/7
  for (const std::string profile : {"2023", "fixed"}) {
    const combmap::sim::HiveSimulator sim(Options(profile));
    TileRegistrationEvaluator eval({}, {}, with_sift);
    int done = 0;
    for (const auto& plan : sim.PlanScans()) {
      if (done == scans) break;
      const int n = tiles_per_scan > 0 ? std::min<int>(tiles_per_scan, plan.tiles.size()) : static_cast<int>(plan.tiles.size());
      for (int j = 0; j < n; ++j) {
        if (!plan.tiles[j].missing) eval.Add(sim.RenderTile(plan, j));
      }
      eval.EndScan();
      ++done;
    }
    const auto e = eval.Result();
    fmt::print("{}", FormatTileRegistrationTable(e, profile == "2023" ? "IS1-like: 2023 odometry" : "IS2-like: fixed odometry"));
    if (profile == "2023") {
      const auto& odo = e.rows[0];
      const auto& lsq = e.rows[2];
      fmt::print("  NCC + least squares / odometry: x {:.2f}, y {:.2f} (goal <= 0.5)\n", lsq.x.mean_px / odo.x.mean_px,
                 lsq.y.mean_px / odo.y.mean_px);
    }
    fmt::print("\n");
    std::fflush(stdout);
  }
}
