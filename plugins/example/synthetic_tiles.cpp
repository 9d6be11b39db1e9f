#include "synthetic_tiles.hpp"

#include <opencv2/imgproc.hpp>

namespace combmap::example {

StageInfo SyntheticTiles::Info() {
  return {.name = "example.synthetic_tiles",
          .summary = "synthetic comb-like tiles (dark cells on wax) for examples and tests",
          .yaml_example = "id: source\n"
                          "stage: example.synthetic_tiles\n"
                          "params: {scans: 2, tiles_per_scan: 4, cell_spacing_mm: 5.3, seed: 1}",
          .outputs = {kTile}};
}

SyntheticTiles::SyntheticTiles(const Options& options, const StageContext&) : options_(options) {}

std::optional<std::int64_t> SyntheticTiles::ExpectedMessages() const {
  return static_cast<std::int64_t>(options_.scans) * options_.tiles_per_scan;
}

bool SyntheticTiles::Next(SourceOutputs& out) {
  if (scan_ >= options_.scans) return false;
  if (tile_ == options_.tiles_per_scan) {
    out.EndScan({scan_, 0, scan_ * options_.scan_interval_days, options_.tiles_per_scan, 0});
    ++scan_;
    tile_ = 0;
    return true;
  }
  Tile t = Render(scan_, tile_++);
  out.SetKey(t.key());
  out.Emit(kTile, std::move(t));
  return true;
}

Tile SyntheticTiles::Render(int scan, int tile) const {
  Tile t;
  t.scan_id = scan;
  t.tile_index = tile;
  t.grid_col = tile;
  t.time_days = scan * options_.scan_interval_days;
  t.scale_mm_per_px = options_.scale_mm_per_px;
  const double width_mm = options_.width_px * options_.scale_mm_per_px;
  const double height_mm = options_.height_px * options_.scale_mm_per_px;
  // Tiles overlap by a quarter of their width along one row.
  t.camera_position_mm = {width_mm / 2 + tile * width_mm * 0.75, height_mm / 2};
  t.image = cv::Mat(options_.height_px, options_.width_px, CV_8UC1, cv::Scalar(190));
  // Cells on a hexagonal lattice in the hive frame, so overlapping tiles show the same cells.
  const double s = options_.cell_spacing_mm;
  const double row_mm = s * std::sqrt(3.0) / 2;
  const double radius_px = 0.42 * s / options_.scale_mm_per_px;
  const Eigen::Vector2d top_left = t.PixelToHive_mm({0, 0});
  const Eigen::Vector2d bottom_right = t.PixelToHive_mm({options_.width_px * 1.0, options_.height_px * 1.0});
  for (int r = static_cast<int>(std::floor(top_left.y() / row_mm)) - 1; r * row_mm < bottom_right.y() + s; ++r) {
    const double offset = (r % 2 != 0) ? s / 2 : 0;
    for (int c = static_cast<int>(std::floor(top_left.x() / s)) - 1; c * s < bottom_right.x() + s; ++c) {
      const Eigen::Vector2d uv = t.HiveToPixel_px({c * s + offset, r * row_mm});
      cv::circle(t.image, cv::Point(cvRound(uv.x()), cvRound(uv.y())), cvRound(radius_px), cv::Scalar(40), cv::FILLED,
                 cv::LINE_AA);
    }
  }
  std::mt19937 rng(static_cast<unsigned>(options_.seed * 1000003 + scan * 1009 + tile));
  cv::Mat noise(t.image.size(), CV_8UC1);
  cv::randu(noise, 0, 1);  // initialise; real values from our own seeded generator below
  std::normal_distribution<float> n(0.f, 6.f);
  for (int y = 0; y < noise.rows; ++y) {
    auto* row = t.image.ptr<std::uint8_t>(y);
    for (int x = 0; x < noise.cols; ++x) row[x] = cv::saturate_cast<std::uint8_t>(row[x] + n(rng));
  }
  return t;
}

}  // namespace combmap::example
