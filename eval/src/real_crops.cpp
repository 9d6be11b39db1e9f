#include "combmap/eval/real_crops.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <numeric>
#include <random>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>

#include "combmap/imaging/cell_crop.hpp"

namespace combmap::eval {
namespace fs = std::filesystem;

namespace {

constexpr std::array<const char*, 3> kSplits = {"train", "val", "test"};

void CheckOptions(const RealCropOptions& o) {
  if (!(o.crop_mm > 0)) throw std::invalid_argument(fmt::format("crop_mm {} must be > 0", o.crop_mm));
  if (o.crop_output_px < 8) throw std::invalid_argument(fmt::format("crop_output_px {} must be >= 8", o.crop_output_px));
  if (!(o.split_region_mm > 0)) throw std::invalid_argument(fmt::format("split_region_mm {} must be > 0", o.split_region_mm));
  if (o.scale_factors.empty()) throw std::invalid_argument("scale_factors: give at least one (1 = the true scale)");
  for (double f : o.scale_factors)
    if (!(f >= 0.5 && f <= 2)) throw std::invalid_argument(fmt::format("scale factor {} is outside [0.5, 2]", f));
  const double sum = o.split[0] + o.split[1] + o.split[2];
  if (!(o.split[0] >= 0 && o.split[1] >= 0 && o.split[2] >= 0 && sum > 0))
    throw std::invalid_argument("split: three shares >= 0 that do not all vanish");
}

int SplitOfShare(double u, const std::array<double, 3>& share) {
  return u < share[0] ? 0 : u < share[0] + share[1] ? 1 : 2;
}

}  // namespace

std::string RealCropSummary::text() const {
  std::string t = fmt::format("{} image(s), {} crops;", images, crops);
  for (int s = 0; s < 3; ++s) t += fmt::format(" {}: {} capped + {} open marks", kSplits[s], capped[s], open[s]);
  return t;
}

std::vector<int> SplitMarksByRegion(const MarkedImage& marks, double scale_mm_per_px, const RealCropOptions& o) {
  CheckOptions(o);
  const double sum = o.split[0] + o.split[1] + o.split[2];
  const std::array<double, 3> share = {o.split[0] / sum, o.split[1] / sum, o.split[2] / sum};
  // Marks per square, then the squares in a seeded order, each split by the middle of its share.
  std::map<std::pair<long, long>, std::vector<int>> squares;
  for (std::size_t i = 0; i < marks.cells.size(); ++i) {
    const Eigen::Vector2d mm = marks.cells[i].centre_px * scale_mm_per_px;
    squares[{std::lround(std::floor(mm.x() / o.split_region_mm)), std::lround(std::floor(mm.y() / o.split_region_mm))}].push_back(
        static_cast<int>(i));
  }
  std::vector<const std::vector<int>*> order;
  for (const auto& [key, members] : squares) order.push_back(&members);
  std::mt19937 rng(o.seed);
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<int> split(marks.cells.size(), 0);
  const double total = static_cast<double>(marks.cells.size());
  double before = 0;
  for (const auto* members : order) {
    const double w = static_cast<double>(members->size());
    const int s = SplitOfShare((before + w / 2) / total, share);
    for (int i : *members) split[i] = s;
    before += w;
  }
  return split;
}

RealCropSummary WriteRealCrops(std::vector<MarkedImage> images, const fs::path& out, const RealCropOptions& o) {
  CheckOptions(o);
  std::array<std::ofstream, 3> csv;
  for (int s = 0; s < 3; ++s) {
    fs::create_directories(out / kSplits[s] / "crops");
    csv[s].open(out / kSplits[s] / "labels.csv");
    if (!csv[s]) throw std::runtime_error(fmt::format("cannot write '{}'", (out / kSplits[s] / "labels.csv").string()));
    csv[s] << "file,image,mark,x_px,y_px,scale_um_per_px,scale_factor,capped\n";
  }
  RealCropSummary summary;
  for (auto& marks : images) {
    const cv::Mat grey = LoadMarkedImageGrey(&marks);
    const double scale = ScaleMmPerPx(marks);
    const std::vector<int> split = SplitMarksByRegion(marks, scale, o);
    const std::string stem = marks.image_file.stem().string();
    for (std::size_t i = 0; i < marks.cells.size(); ++i) {
      const MarkedCell& c = marks.cells[i];
      if (c.hidden || c.unclear) continue;  // under a bee, or its content not told: no label to learn
      (c.capped ? summary.capped : summary.open)[split[i]]++;
      for (std::size_t k = 0; k < o.scale_factors.size(); ++k) {
        // The classifier's cut (CellClassifier::CropDetections) with the scale taken as factor x true.
        const cv::Mat crop = imaging::CropSquare(grey, c.centre_px, o.crop_mm / (scale * o.scale_factors[k]), o.crop_output_px);
        const std::string file = fmt::format("{}/crops/{}_m{}_f{}.png", kSplits[split[i]], stem, i, k);
        if (!cv::imwrite((out / file).string(), crop)) throw std::runtime_error(fmt::format("cannot write '{}'", (out / file).string()));
        csv[split[i]] << fmt::format("{},{},{},{:.2f},{:.2f},{:.3f},{:.4f},{}\n", file, marks.image_file.filename().string(), i,
                                     c.centre_px.x(), c.centre_px.y(), 1000 * scale, o.scale_factors[k], c.capped ? 1 : 0);
        ++summary.crops;
      }
    }
    ++summary.images;
  }
  return summary;
}

}  // namespace combmap::eval
