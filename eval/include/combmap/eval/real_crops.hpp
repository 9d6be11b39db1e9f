#pragma once
// `combmap dataset from-real FOLDER`: the marked cells of real comb images (the formats of
// real_images.hpp) as capped-vs-open classification crops for training/classifier/train.py --real
// (docs/datasets.md, "Real crops"). Each crop is cut as classify.xresnet cuts it at run time
// (imaging::CropSquare: a square of crop_mm at the image's true scale, resized to 128 x 128), and
// open vs capped is decided as `combmap eval real` decides it (the interior grey, Otsu).
//
// Marks under a bee are left out. Layout: <out>/<split>/crops/<image>_m<mark>_f<k>.png and
// <out>/<split>/labels.csv with
//   file, image, mark, x_px, y_px, scale_um_per_px, scale_factor, capped (1/0)
// The split is by square comb region (split_region_mm on the comb, at the image's scale): the
// squares of an image, in a seeded shuffle, take train/val/test by their share of the marks, so
// neighbours (seen in each other's crops) share a split and the shares hold for one image.

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "combmap/eval/real_images.hpp"

namespace combmap::eval {

struct RealCropOptions {
  double crop_mm = 10.6;    // classify.xresnet's crop_mm
  int crop_output_px = 128;  // the net's input
  // Besides the true scale (1), cut each mark as if the image's scale were this factor times its
  // own (a scale error: > 1 shows the cells larger): exact cuts for scale augmentation.
  std::vector<double> scale_factors = {1.0};
  double split_region_mm = 20;
  std::array<double, 3> split = {0.8, 0.2, 0.0};  // train, val, test shares of the marks
  unsigned seed = 1;
};

struct RealCropSummary {
  int images = 0, crops = 0;
  std::array<int, 3> capped{}, open{};  // marks per split
  std::string text() const;
};

// The split (0 train, 1 val, 2 test) of every mark of one image: see above.
std::vector<int> SplitMarksByRegion(const MarkedImage& marks, double scale_mm_per_px, const RealCropOptions& options);

// Writes the crops of every image; throws std::runtime_error naming a file that cannot be read or
// written, std::invalid_argument naming a bad option.
RealCropSummary WriteRealCrops(std::vector<MarkedImage> images, const std::filesystem::path& out, const RealCropOptions& options);

}  // namespace combmap::eval
