#pragma once
// example.dark_spots — finds dark round spots (open cells of the synthetic tiles) by thresholding
// and contour moments. A deliberately small detector: the tutorial's example of a transform.
//
//   - id: spots
//     stage: example.dark_spots
//     inputs: {tile: source/tile}
//     params: {threshold: 100, min_radius_mm: 1.0, max_radius_mm: 4.0}

#include "combmap/stage.hpp"

namespace combmap::example {

class DarkSpots final : public Stage {
 public:
  struct Options {
    int threshold = 100;
    double min_radius_mm = 1.0;
    double max_radius_mm = 4.0;
    template <class V> void VisitParams(V&& v) {
      v("threshold", threshold, Param().Min(1).Max(254).Doc("grey level below which a pixel is dark"));
      v("min_radius_mm", min_radius_mm, Param().Unit("mm").Above(0).Max(50).Doc("smallest spot kept"));
      v("max_radius_mm", max_radius_mm, Param().Unit("mm").Above(0).Max(50).Doc("largest spot kept"));
    }
    bool IsValid(std::string* error) const;
  };
  static constexpr Input<Tile> kTile{"tile", "the tile to search"};
  static constexpr Output<Detections> kDetections{"detections", "one detection per dark spot"};
  static StageInfo Info();

  DarkSpots(const Options& options, const StageContext& context);
  void Process(const Inputs& in, Outputs& out) override;

 private:
  Options options_;
};

}  // namespace combmap::example
