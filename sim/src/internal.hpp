#pragma once
// Internals shared by the simulator's translation units.

#include <cmath>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <memory>
#include <random>
#include <vector>

#include "combmap/sim/comb.hpp"
#include "combmap/sim/options.hpp"
#include "combmap/sim/simulator.hpp"

namespace combmap::sim::detail {

inline constexpr double kPi = 3.14159265358979323846;

// SplitMix64 finaliser: decorrelates stream seeds built from (seed, tag, index...).
inline std::uint64_t Mix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
inline std::uint64_t StreamSeed(std::initializer_list<std::uint64_t> parts) {
  std::uint64_t h = 0x243F6A8885A308D3ull;
  for (auto p : parts) h = Mix(h ^ Mix(p));
  return h;
}

// Stream tags, so that no two purposes share a random stream.
enum Tag : std::uint64_t { kTagComb = 1, kTagBiology, kTagScanTimes, kTagOdometry, kTagBees, kTagTile, kTagTexture, kTagCellLook, kTagBurst };

// A seeded stream with distributions written out here, so that the numbers do not depend on
// the standard library's distribution implementations.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}
  std::uint64_t Next() { return engine_(); }
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }  // [0, 1)
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  int UniformInt(int n) { return static_cast<int>(Uniform() * n); }  // [0, n)
  bool Bernoulli(double p) { return Uniform() < p; }
  double Normal() {  // Box-Muller, one value per call for simplicity
    double u1 = Uniform();
    if (u1 < 1e-300) u1 = 1e-300;
    return std::sqrt(-2 * std::log(u1)) * std::cos(2 * kPi * Uniform());
  }
  double Normal(double mean, double sd) { return mean + sd * Normal(); }

 private:
  std::mt19937_64 engine_;
};

// Per-day probability c with 1 - (1 - c)^n = p over a stage of n days.
inline double PerDay(double p_stage, double n_days) {
  if (p_stage <= 0) return 0;
  if (p_stage >= 1) return 1;
  return 1 - std::pow(1 - p_stage, 1 / std::max(1.0, n_days));
}

std::vector<Comb> BuildCombs(const SimulatorOptions& o);

// Per-day cell states of one side for days [0, days).
class Biology {
 public:
  Biology(const SimulatorOptions& o, const Comb& comb, int days);
  // Every cell keeps its content all season (a photo's cells, surface.hpp); day_in_stage counts the days.
  Biology(const std::vector<CellState>& fixed, int days);
  int days() const { return days_; }
  const CellState& At(int day, int cell_index) const { return states_[static_cast<std::size_t>(day) * n_ + cell_index]; }

 private:
  int days_ = 0;
  std::size_t n_ = 0;
  std::vector<CellState> states_;
};

TileGrid MakeGrid(const SimulatorOptions& o, int side);
std::vector<ScanPlan> MakePlans(const SimulatorOptions& o);
Eigen::Vector2d SampleScanOffset(const OdometryOptions& o, Rng& rng);

}  // namespace combmap::sim::detail

namespace combmap::sim::detail {

struct Bee {
  Eigen::Vector2d centre_mm;  // thorax-abdomen junction
  double heading = 0;         // radians, head direction in the hive frame
  double length_mm = 13;
  double wing_spread = 0;     // radians each wing is opened away from the body axis
  double tone = 0;            // brightness variation between bees, about -1..1
};

struct Surface;

// Tile images. Built once; Render is const and keeps no state between calls.
class Renderer {
 public:
  // With a surface (a real comb face), tiles show the photo instead of rendered wax and cells.
  explicit Renderer(const SimulatorOptions& o, std::shared_ptr<const Surface> surface = nullptr);
  // The bees on a side during a scan (seeded by the scan id).
  std::vector<Bee> BeesOfScan(const Comb& comb, std::int64_t scan_id) const;
  // The scan's bees at frame `frame` of the burst at a stop: frame 0 is BeesOfScan; each later
  // frame walks them on (BurstOptions), seeded by (scan, tile, bee).
  std::vector<Bee> BeesAtFrame(const Comb& comb, std::int64_t scan_id, int tile_index, int frame) const;
  // Renders frame `frame` of the tile whose camera truly is at `true_pos`; fills image,
  // ground-truth cells and optionally the bee mask.
  void Render(const Comb& comb, const Biology& biology, int day, std::int64_t scan_id, int tile_index, int frame,
              const Eigen::Vector2d& true_pos, cv::Mat* image, TileGroundTruth* truth, cv::Mat* bee_mask) const;
  // The ground truth of that tile were bees to cover `bee_mask` (as Render's bee_mask: after lens
  // distortion when it is on).
  void TruthUnderMask(const Comb& comb, const Biology& biology, int day, const Eigen::Vector2d& true_pos,
                      const cv::Mat& bee_mask, TileGroundTruth* truth) const;
  double mean_bee_area_mm2() const { return mean_bee_area_mm2_; }

 private:
  SimulatorOptions o_;
  // Periodic textures in the hive frame, mip levels of texel size texel_mm * 2^k.
  struct Texture { std::vector<cv::Mat> levels; double texel_mm = 0.05; };
  Texture wax_, fine_;
  // The surface photo, pre-filtered to about the tile scale; its pixel (u, v) lies at
  // ((u, v) + surface_origin_px_) * surface_texel_mm_ (per axis) in the hive frame.
  std::shared_ptr<const Surface> surface_;
  cv::Mat surface_px_;
  Eigen::Vector2d surface_texel_mm_{0, 0}, surface_origin_px_{0, 0};
  void SampleSurface(const Eigen::Vector2d& top_left_mm, cv::Mat* out) const;
  cv::Mat map_x_, map_y_;  // lens distortion: distorted pixel -> ideal pixel
  double mean_bee_area_mm2_ = 45;
  void Sample(const Texture& t, const Eigen::Vector2d& top_left_mm, double scale, cv::Mat* out) const;
  Bee PlaceBee(const Comb& comb, Rng& rng) const;
  // Indices of the comb's cells that touch the tile at true_pos.
  std::vector<int> CellsOfTile(const Comb& comb, const Eigen::Vector2d& true_pos) const;
  // Ground truth of `cells`; `hidden(ideal_px)` says whether a bee body covers an undistorted pixel.
  void FillTruth(const Comb& comb, const Biology& biology, int day, const Eigen::Vector2d& true_pos,
                 const std::vector<int>& cells, const std::function<bool(const Eigen::Vector2d&)>& hidden,
                 TileGroundTruth* truth) const;
  Eigen::Vector2d Distort(const Eigen::Vector2d& ideal_px) const;
};

}  // namespace combmap::sim::detail
