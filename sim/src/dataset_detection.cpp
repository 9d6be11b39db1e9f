// The cell-detection dataset (COCO): tile images per split, one annotation file per split
// (docs/datasets.md "Detection").

#include <fmt/format.h>

#include <opencv2/imgproc.hpp>

#include "dataset_export.hpp"

namespace combmap::sim::exporting {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

class DetectionWriter : public DatasetWriter {
 public:
  using DatasetWriter::DatasetWriter;

  void MakeDirectories() override {
    for (const auto& split : kSplitNames) fs::create_directories(Dir() / "images" / std::string(split));
    fs::create_directories(Dir() / "annotations");
    for (auto& c : coco_) {
      c = json{{"info", {{"description", "combmap_sim cell detection"}, {"version", "1"}}},
               {"licenses", json::array()},
               {"images", json::array()},
               {"annotations", json::array()},
               {"categories", json::array({{{"id", 1}, {"name", "fully_visible"}, {"supercategory", "cell"}},
                                           {{"id", 2}, {"name", "partially_occluded"}, {"supercategory", "cell"}}})}};
    }
  }

  // Full tiles are shared with the other datasets (hard links); scaled ones are this dataset's own.
  void WriteTile(std::size_t scan_index, const Tile& t, fs::path* first_copy) const override {
    const ScanPlan& scan = plan_.scans[scan_index];
    const fs::path path = Dir() / "images" / std::string(kSplitNames[(*plan_.split_tiles)(t.tile_index)]) /
                          TileName(scan.scan_id, t.tile_index);
    if (d_.detection_image_scale == 1) {
      WriteTileImage(path, t.image, first_copy);
      return;
    }
    cv::Mat small;
    cv::resize(t.image, small, ScaledSize(t.image), 0, 0, cv::INTER_AREA);
    WritePng(path, small);
  }

  void AddScan(const RenderedScan& scan) override {
    for (const Tile& t : scan.tiles) AddTile(*scan.plan, t);
  }

  void Finish(const YAML::Node& options) override {
    for (int s = 0; s < 3; ++s) WriteJson(Dir() / "annotations" / fmt::format("{}.json", kSplitNames[s]), coco_[s]);
    WriteReadme(Dir(), "Cell detection (COCO)", ReadmeBody(), counts_, plan_.command, options);
  }

 private:
  fs::path Dir() const { return plan_.Dir(DatasetKind::kDetection); }

  cv::Size ScaledSize(const cv::Mat& image) const {
    return {std::max(1, static_cast<int>(std::lround(image.cols * d_.detection_image_scale))),
            std::max(1, static_cast<int>(std::lround(image.rows * d_.detection_image_scale)))};
  }

  // The tile's image entry and one box per detectable cell, in the split of its tile index.
  void AddTile(const ScanPlan& plan, const Tile& t) {
    const int split = (*plan_.split_tiles)(t.tile_index);
    const cv::Size size = d_.detection_image_scale == 1 ? t.image.size() : ScaledSize(t.image);
    const double sx = static_cast<double>(size.width) / t.image.cols, sy = static_cast<double>(size.height) / t.image.rows;
    const std::int64_t image_id = ++image_ids_;
    const auto& truth = *t.ground_truth;
    coco_[split]["images"].push_back({{"id", image_id},
                                      {"file_name", fmt::format("images/{}/{}", kSplitNames[split], TileName(plan.scan_id, t.tile_index))},
                                      {"width", size.width},
                                      {"height", size.height},
                                      {"scan_id", plan.scan_id},
                                      {"side", plan.side},
                                      {"tile_index", t.tile_index},
                                      {"time_days", Round(t.time_days, 1e-6)},
                                      {"odometry_position_mm", Vec(t.camera_position_mm, 1e-4)},
                                      {"true_position_mm", Vec(truth.true_camera_position_mm, 1e-4)},
                                      {"scale_mm_per_px", t.scale_mm_per_px / sx}});
    ++counts_.per_split[split]["images"];
    for (const auto& c : truth.cells)
      if (Detectable(c, d_)) AddBox(c, t.image.size(), sx, sy, split, image_id);
  }

  // Box = centre +- radius, clipped to the image (border cells are partially occluded).
  void AddBox(const CellTruth& c, const cv::Size& image, double sx, double sy, int split, std::int64_t image_id) {
    const double x0 = std::max(0.0, c.centre_px.x() - c.radius_px) * sx;
    const double y0 = std::max(0.0, c.centre_px.y() - c.radius_px) * sy;
    const double x1 = std::min<double>(image.width, c.centre_px.x() + c.radius_px) * sx;
    const double y1 = std::min<double>(image.height, c.centre_px.y() + c.radius_px) * sy;
    const double w = Round(x1 - x0, 1e-2), h = Round(y1 - y0, 1e-2);
    const int category = c.visibility == CellVisibility::kFullyVisible ? 1 : 2;
    coco_[split]["annotations"].push_back({{"id", ++annotation_ids_},
                                           {"image_id", image_id},
                                           {"category_id", category},
                                           {"bbox", json::array({Round(x0, 1e-2), Round(y0, 1e-2), w, h})},
                                           {"area", Round(w * h, 1e-2)},
                                           {"iscrowd", 0},
                                           {"cell_id", c.cell_id}});
    ++counts_.per_split[split][category == 1 ? "fully_visible" : "partially_occluded"];
  }

  std::string ReadmeBody() const {
    return "Tile images (`images/<split>/s<scan>_t<tile>.png`, 8-bit grey, resized by `detection_image_scale`) with COCO "
           "annotations per split (`annotations/<split>.json`). " +
           std::string(d_.detection_cells == "all"
                           ? "Every cell in view is annotated, open or capped (`detection_cells: all`, issue 14)"
                           : "Only open cells are annotated (`detection_cells: open`, docs/method.md §4.1)") +
           ": category 1 `fully_visible`, 2 `partially_occluded` (a bee covers part of the opening or capping, or the "
           "image border cuts it); cells whose centre is under a bee are not. `bbox` = [x, y, w, h] px of centre +- radius, clipped to "
           "the image; `file_name` is relative to this folder. Images carry scan_id, tile_index, time_days, odometry and "
           "true positions; annotations carry cell_id.\n\nSplit by tile index: every scan of a grid position is in one "
           "split, so the same view of the comb (on another day) never crosses splits. Neighbouring tiles overlap by "
           "`tile_overlap`, so overlap regions can still be seen from two splits.\n\n" + plan_.Made();
  }

  std::array<json, 3> coco_;
  std::int64_t image_ids_ = 0, annotation_ids_ = 0;
};

}  // namespace

std::unique_ptr<DatasetWriter> MakeDetectionWriter(const ExportPlan& plan, DatasetCounts* counts) {
  return std::make_unique<DetectionWriter>(plan, counts);
}

}  // namespace combmap::sim::exporting
