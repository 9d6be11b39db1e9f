#pragma once
// Maps and tiles made in code for the viewer's tests and benchmark: a small fixed map whose
// pictures are the golden images, and hexagonal lattices of any size.

#include <cmath>
#include <cstdint>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "combmap/map.hpp"
#include "combmap/tile.hpp"

namespace combmap::viewer::testing {

inline constexpr double kPitch_mm = 5.3;

// A uniform number in [lo, hi) from mt19937, whose output is the same on every platform (the
// standard distributions are not).
inline double Uniform(std::mt19937& rng, double lo, double hi) { return lo + (hi - lo) * (rng() / 4294967296.0); }

// Cells on a hexagonal lattice, `cols` per row, starting at origin_mm; classes, confidences and
// times vary deterministically with `seed`. Each cell has `measurements` position measurements
// scattered about 0.25 mm around it, and the covariance of that scatter.
inline CombMap LatticeMap(int cells, int cols, Eigen::Vector2d origin_mm, std::uint32_t seed, int measurements = 3) {
  CombMap map;
  map.side = 0;
  map.time_days = 12.5;
  map.scans = 9;
  map.next_cell_id = cells;
  std::mt19937 rng(seed);
  for (int i = 0; i < cells; ++i) {
    const int row = i / cols, col = i % cols;
    Cell c;
    c.id = i;
    c.position_mm = origin_mm + Eigen::Vector2d(col * kPitch_mm + (row % 2) * 0.5 * kPitch_mm, row * kPitch_mm * std::sqrt(0.75));
    c.radius_mm = 2.6 + Uniform(rng, -0.1, 0.1);
    c.summary.predicted_class = static_cast<ObservationClass>((i * 3 + row) % kNumObservationClasses);
    c.last_observed_class = static_cast<ObservationClass>(rng() % kNumObservationClasses);
    c.summary.confidence = static_cast<float>(0.15 + 0.85 * ((i * 7) % 10) / 9.0);
    c.summary.entropy_nats = static_cast<float>(Uniform(rng, 0, 3));
    c.first_observed_days = 0.5;
    c.last_observed_days = map.time_days - std::floor(Uniform(rng, 0, 6)) - 0.25;
    c.observations = 1 + static_cast<int>(rng() % 12);
    c.last_seen_scan = (i % 3 == 0) ? 8 : 8 - 1 - static_cast<std::int64_t>(rng() % 4);
    Eigen::Vector2d mean(0, 0);
    Eigen::Matrix2d m2 = Eigen::Matrix2d::Zero();
    for (int k = 0; k < measurements; ++k) {
      const Eigen::Vector2d d(Uniform(rng, -0.45, 0.45), Uniform(rng, -0.3, 0.3));
      c.measured_positions_mm.push_back((c.position_mm + d).cast<float>());
      mean += d;
      m2 += d * d.transpose();
    }
    if (measurements > 1) {
      mean /= measurements;
      c.position_covariance_mm2 = (m2 - measurements * mean * mean.transpose()) / (measurements - 1);
    }
    map.cells.push_back(std::move(c));
  }
  // Neighbours: the lattice's six directions (closer than 1.5 pitches).
  for (int i = 0; i < cells; ++i) {
    for (int j = i + 1; j < std::min(cells, i + cols + 2); ++j) {
      if ((map.cells[i].position_mm - map.cells[j].position_mm).norm() < 1.2 * kPitch_mm) map.edges.emplace_back(i, j);
    }
  }
  return map;
}

// The map the golden pictures show: 15 cells, every class, both sides of the forecast threshold,
// one cell measured once (no ellipse).
inline CombMap FixedMap() {
  CombMap map = LatticeMap(15, 5, {10, 8}, 7, 4);
  map.cells[4].measured_positions_mm.resize(1);
  map.cells[4].position_covariance_mm2.setZero();
  map.cells[0].last_observed_days = map.time_days;  // seen at map time: LS 0
  return map;
}

// Overlapping simulated tiles over a map: a grey comb with dark cells, each tile with its own
// brightness offset so the blending in the overlaps shows.
inline std::vector<Tile> TilesOver(const CombMap& map, int cols, int rows, Eigen::Vector2d first_centre_mm,
                                   Eigen::Vector2d step_mm, std::int64_t scan_id, cv::Size size_px = {300, 200},
                                   double scale_mm_per_px = 0.1) {
  std::vector<Tile> tiles;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      Tile t;
      t.scan_id = scan_id;
      t.tile_index = r * cols + c;
      t.grid_row = r;
      t.grid_col = c;
      t.time_days = map.time_days;
      t.scale_mm_per_px = scale_mm_per_px;
      t.camera_position_mm = first_centre_mm + Eigen::Vector2d(c * step_mm.x(), r * step_mm.y());
      const int offset = (t.tile_index % 3) * 25 - 25;
      t.image = cv::Mat(size_px, CV_8UC1, cv::Scalar(170 + offset));
      for (const Cell& cell : map.cells) {
        const Eigen::Vector2d px = t.HiveToPixel_px(cell.position_mm);
        cv::circle(t.image, cv::Point(cvRound(px.x()), cvRound(px.y())), cvRound(0.8 * cell.radius_mm / scale_mm_per_px),
                   cv::Scalar(60 + offset), cv::FILLED, cv::LINE_AA);
      }
      tiles.push_back(std::move(t));
    }
  }
  return tiles;
}

}  // namespace combmap::viewer::testing
