#pragma once
// example.synthetic_tiles — a small source of synthetic comb-like tiles: dark round cells on a
// light background at a hexagonal spacing, a few scans of a few tiles. It exists so that the
// runtime and the tutorial in docs/writing-a-plugin.md have data with no simulator at hand.
//
//   - id: source
//     stage: example.synthetic_tiles
//     params: {scans: 2, tiles_per_scan: 4, cell_spacing_mm: 5.3, seed: 1}

#include <random>

#include "combmap/stage.hpp"

namespace combmap::example {

class SyntheticTiles final : public Source {
 public:
  struct Options {
    int scans = 2;
    int tiles_per_scan = 4;
    int width_px = 640;
    int height_px = 360;
    double scale_mm_per_px = 0.067;
    double cell_spacing_mm = 5.3;
    double scan_interval_days = 0.5;
    int seed = 1;
    template <class V> void VisitParams(V&& v) {
      v("scans", scans, Param().Min(0).Max(100000).Doc("number of scans"));
      v("tiles_per_scan", tiles_per_scan, Param().Min(1).Max(10000).Doc("tiles in each scan, in one row"));
      v("width_px", width_px, Param().Unit("px").Min(16).Max(8192).Doc("image width"));
      v("height_px", height_px, Param().Unit("px").Min(16).Max(8192).Doc("image height"));
      v("scale_mm_per_px", scale_mm_per_px, Param().Unit("mm/px").Above(0).Max(1).Doc("pixel size on the comb"));
      v("cell_spacing_mm", cell_spacing_mm, Param().Unit("mm").Min(1).Max(20).Doc("distance between cell centres"));
      v("scan_interval_days", scan_interval_days, Param().Unit("days").Above(0).Max(30).Doc("time between scans"));
      v("seed", seed, Param().Doc("seed of the cell pattern and noise"));
    }
  };
  static constexpr Output<Tile> kTile{"tile", "one synthetic tile"};
  static StageInfo Info();

  SyntheticTiles(const Options& options, const StageContext& context);
  bool Next(SourceOutputs& out) override;
  std::optional<std::int64_t> ExpectedMessages() const override;

 private:
  Tile Render(int scan, int tile) const;
  Options options_;
  int scan_ = 0;
  int tile_ = 0;
};

}  // namespace combmap::example
