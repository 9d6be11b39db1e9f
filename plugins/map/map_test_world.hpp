#pragma once
// A small synthetic comb for the map's tests: a hexagonal lattice of cells with distinct random
// descriptors, seen by a 3 x 3 grid of overlapping tiles whose odometry is off by a per-scan
// offset (up to `odometry_error_mm`) plus a little per-tile noise, with detection jitter and
// misses; optionally each tile's image (thumbnail), cut from a rendering of the comb where the
// tile truly is, so that the map can correlate images. Everything is seeded.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "map_builder.hpp"

namespace combmap::map::testing {

struct TrueCell {
  Eigen::Vector2d centre_mm;
  double radius_mm = 2.4;
  Descriptor descriptor{};
  ObservationClass content = ObservationClass::kOther;
  bool hidden = false;  // under a bee: never detected
  // > 0: the detector never finds it, lattice.complete proposes it in this share of the views
  // (TileCells::by_detector false): a capping with faint walls.
  double lattice_only_rate = 0;
};

struct World {
  std::vector<TrueCell> cells;
  std::vector<Eigen::Vector2d> tile_centres_mm;
  Eigen::Vector2d footprint_mm{50, 30};
  double odometry_error_mm = 2.5;
  double tile_noise_mm = 0.1;
  double jitter_mm = 0.05;
  double miss_rate = 0.03;
  bool thumbnails = false;            // give every tile its image at thumbnail_mm_per_px
  double thumbnail_mm_per_px = 0.6;   // MapOptions::scan_offset_image_mm_per_px
  std::mt19937_64 rng{7};

  World() {
    const double pitch = 5.37;
    for (int row = 0; row * pitch * std::sqrt(3.0) / 2 < 80; ++row) {
      for (int col = 0; col * pitch < 120; ++col) {
        TrueCell c;
        c.centre_mm = {col * pitch + (row % 2 ? pitch / 2 : 0), row * pitch * std::sqrt(3.0) / 2};
        c.descriptor = RandomUnit();
        cells.push_back(c);
      }
    }
    for (double y : {15.0, 40.0, 65.0})
      for (double x : {25.0, 60.0, 95.0}) tile_centres_mm.emplace_back(x, y);
  }
  // The comb drawn at `mm_per_px`: cells as dark rings with a content grey of their own, on wax
  // with some texture; the image of a tile is a crop of it. Drawn once per scale.
  cv::Mat Rendering(double mm_per_px) {
    if (!rendering_.empty() && rendering_mm_per_px_ == mm_per_px) return rendering_;
    std::mt19937_64 paint(11);
    std::uniform_int_distribution<int> grey(40, 220);
    const int w = static_cast<int>((kExtent.x() + 2 * kMargin) / mm_per_px);
    const int h = static_cast<int>((kExtent.y() + 2 * kMargin) / mm_per_px);
    cv::Mat img(h, w, CV_8UC1);
    cv::RNG texture(11);  // not cv::theRNG(): every World draws the same comb
    texture.fill(img, cv::RNG::UNIFORM, 150, 190);
    cv::GaussianBlur(img, img, cv::Size(), 3);
    for (const TrueCell& c : cells) {
      const cv::Point p(static_cast<int>((c.centre_mm.x() + kMargin) / mm_per_px),
                        static_cast<int>((c.centre_mm.y() + kMargin) / mm_per_px));
      cv::circle(img, p, std::max(1, static_cast<int>(2.0 / mm_per_px)), cv::Scalar(grey(paint)), cv::FILLED);
      cv::circle(img, p, std::max(1, static_cast<int>(2.4 / mm_per_px)), cv::Scalar(30), 1);
    }
    rendering_ = img;
    rendering_mm_per_px_ = mm_per_px;
    return img;
  }
  // What a camera truly centred at `centre_mm` sees (footprint_mm), at `mm_per_px`.
  cv::Mat ImageAt(const Eigen::Vector2d& centre_mm, double mm_per_px) {
    const cv::Mat r = Rendering(mm_per_px);
    const cv::Size size(static_cast<int>(std::lround(footprint_mm.x() / mm_per_px)),
                        static_cast<int>(std::lround(footprint_mm.y() / mm_per_px)));
    const cv::Point corner(static_cast<int>(std::lround((centre_mm.x() - footprint_mm.x() / 2 + kMargin) / mm_per_px)),
                           static_cast<int>(std::lround((centre_mm.y() - footprint_mm.y() / 2 + kMargin) / mm_per_px)));
    cv::Mat out(size, CV_8UC1, cv::Scalar(170));
    const cv::Rect want(corner, size), have = want & cv::Rect(0, 0, r.cols, r.rows);
    if (!have.empty()) r(have).copyTo(out(cv::Rect(have.tl() - corner, have.size())));
    return out;
  }
  Descriptor RandomUnit() {
    std::normal_distribution<float> n(0, 1);
    Descriptor d;
    double s = 0;
    for (float& x : d) {
      x = n(rng);
      s += double(x) * x;
    }
    for (float& x : d) x = static_cast<float>(x / std::sqrt(s));
    return d;
  }
  // The tiles of one scan, with the scan's odometry offset; `offset` receives it.
  std::vector<TileCells> Scan(std::int64_t scan_id, double time_days, Eigen::Vector2d* offset = nullptr) {
    std::uniform_real_distribution<double> off(-odometry_error_mm, odometry_error_mm);
    std::uniform_real_distribution<double> noise(-tile_noise_mm, tile_noise_mm);
    std::normal_distribution<double> jitter(0, jitter_mm);
    std::normal_distribution<float> dnoise(0, 0.03f);
    std::uniform_real_distribution<double> unit(0, 1);
    const Eigen::Vector2d scan_offset(off(rng), off(rng));
    if (offset) *offset = scan_offset;
    std::vector<TileCells> tiles;
    for (std::size_t j = 0; j < tile_centres_mm.size(); ++j) {
      TileCells t;
      t.key = {scan_id, static_cast<int>(j)};
      t.time_days = time_days;
      const Eigen::Vector2d error = scan_offset + Eigen::Vector2d(noise(rng), noise(rng));
      t.odometry_position_mm = tile_centres_mm[j] + error;
      t.footprint_mm = footprint_mm;
      if (thumbnails) t.thumbnail = ImageAt(tile_centres_mm[j], thumbnail_mm_per_px);
      for (const TrueCell& c : cells) {
        const Eigen::Vector2d d = (c.centre_mm - tile_centres_mm[j]).cwiseAbs();
        if (d.x() > footprint_mm.x() / 2 - c.radius_mm || d.y() > footprint_mm.y() / 2 - c.radius_mm) continue;
        const double u = unit(rng);
        if (c.hidden || (c.lattice_only_rate > 0 ? u >= c.lattice_only_rate : u < miss_rate)) continue;
        t.by_detector.push_back(c.lattice_only_rate == 0);
        // Where the detection lands in the hive frame when the tile is placed by odometry.
        t.centres_mm.push_back(c.centre_mm + error + Eigen::Vector2d(jitter(rng), jitter(rng)));
        t.radii_mm.push_back(c.radius_mm + jitter(rng));
        Descriptor desc = c.descriptor;
        double s = 0;
        for (float& x : desc) {
          x += dnoise(rng);
          s += double(x) * x;
        }
        for (float& x : desc) x = static_cast<float>(x / std::sqrt(s));
        t.descriptors.push_back(desc);
        ClassProbabilities p{};
        p[static_cast<int>(c.content)] = 1;
        t.probabilities.push_back(p);
      }
      tiles.push_back(std::move(t));
    }
    return tiles;
  }
  // Cells at least this far inside some tile footprint: every scan sees them.
  std::vector<int> CellsInView() const {
    std::vector<int> out;
    for (std::size_t i = 0; i < cells.size(); ++i) {
      for (const auto& tc : tile_centres_mm) {
        const Eigen::Vector2d d = (cells[i].centre_mm - tc).cwiseAbs();
        if (d.x() <= footprint_mm.x() / 2 - cells[i].radius_mm && d.y() <= footprint_mm.y() / 2 - cells[i].radius_mm) {
          out.push_back(static_cast<int>(i));
          break;
        }
      }
    }
    return out;
  }

 private:
  static constexpr double kMargin = 60;  // mm of wax drawn around the cells
  inline static const Eigen::Vector2d kExtent{125, 85};
  cv::Mat rendering_;
  double rendering_mm_per_px_ = 0;
};

// Matches map cells to true cells after removing the map's global offset (the first scan's
// odometry error): returns per true cell the matched map cell index or -1, and the offset.
struct Matching {
  std::vector<int> map_cell_of_true;
  std::vector<int> true_of_map_cell;
  std::vector<double> errors_mm;
  Eigen::Vector2d offset_mm{0, 0};
};

inline Matching MatchToTruth(const World& w, const CombMap& map, double gate_mm = 1.3) {
  Matching m;
  // Offset: median over nearest pairs within 3 mm.
  std::vector<double> dx, dy;
  for (const Cell& c : map.cells) {
    double best = 1e9;
    Eigen::Vector2d bd;
    for (const TrueCell& t : w.cells) {
      const double d = (c.position_mm - t.centre_mm).norm();
      if (d < best) best = d, bd = c.position_mm - t.centre_mm;
    }
    if (best < 3) dx.push_back(bd.x()), dy.push_back(bd.y());
  }
  if (!dx.empty()) {
    std::nth_element(dx.begin(), dx.begin() + dx.size() / 2, dx.end());
    std::nth_element(dy.begin(), dy.begin() + dy.size() / 2, dy.end());
    m.offset_mm = {dx[dx.size() / 2], dy[dy.size() / 2]};
  }
  m.map_cell_of_true.assign(w.cells.size(), -1);
  m.true_of_map_cell.assign(map.cells.size(), -1);
  for (std::size_t i = 0; i < map.cells.size(); ++i) {
    const Eigen::Vector2d p = map.cells[i].position_mm - m.offset_mm;
    double best = gate_mm;
    int bt = -1;
    for (std::size_t t = 0; t < w.cells.size(); ++t) {
      const double d = (p - w.cells[t].centre_mm).norm();
      if (d < best) best = d, bt = static_cast<int>(t);
    }
    if (bt >= 0 && m.map_cell_of_true[bt] < 0) {
      m.map_cell_of_true[bt] = static_cast<int>(i);
      m.true_of_map_cell[i] = bt;
      m.errors_mm.push_back(best);
    }
  }
  return m;
}

}  // namespace combmap::map::testing
