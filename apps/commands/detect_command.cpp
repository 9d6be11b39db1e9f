// `combmap detect`: try a detector on your own images. Writes COCO-style results and an overlay
// picture per image with each detection in its class colour and the counts in a legend.

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cli_common.hpp"
#include "combmap/eval/detection_metrics.hpp"
#include "detector_stages.hpp"
#include "combmap/tile_bounds.hpp"
#include "combmap/image_file.hpp"

namespace combmap::cli {

namespace fs = std::filesystem;

namespace {

struct DetectArgs {
  std::string detector = "cht";
  std::vector<std::string> overrides;
  double scale_um_per_px = 0;
  std::vector<std::string> images;
  std::string out = "detections";
  std::string gt;  // COCO ground truth whose image ids the results take
  std::vector<std::string> plugin_path;
};

const cv::Scalar kFullyVisibleColour(80, 200, 60);        // BGR green
const cv::Scalar kPartiallyOccludedColour(0, 150, 255);   // BGR orange

void DrawLegend(cv::Mat& img, int full, int partial) {
  const double s = std::max(0.6, img.cols / 1600.0);
  const int pad = static_cast<int>(12 * s), line = static_cast<int>(34 * s);
  cv::rectangle(img, cv::Rect(pad, pad, static_cast<int>(420 * s), line * 3 + pad), cv::Scalar(255, 255, 255), cv::FILLED);
  auto text = [&](int row, const std::string& t, const cv::Scalar& c) {
    const cv::Point at(pad * 2, pad + line * (row + 1) - static_cast<int>(8 * s));
    if (row > 0) cv::circle(img, at + cv::Point(static_cast<int>(8 * s), -static_cast<int>(8 * s)), static_cast<int>(8 * s), c, cv::FILLED);
    cv::putText(img, t, at + cv::Point(row > 0 ? static_cast<int>(26 * s) : 0, 0), cv::FONT_HERSHEY_SIMPLEX, 0.8 * s,
                cv::Scalar(20, 20, 20), std::max(1, static_cast<int>(2 * s)), cv::LINE_AA);
  };
  text(0, fmt::format("{} cells", full + partial), {});
  text(1, fmt::format("fully visible: {}", full), kFullyVisibleColour);
  text(2, fmt::format("partially occluded: {}", partial), kPartiallyOccludedColour);
}

// Image ids: the ground truth's (matched by file name) with --gt, else 1, 2, ... in argument order.
std::vector<std::int64_t> ImageIds(const DetectArgs& args) {
  std::vector<std::int64_t> ids;
  if (args.gt.empty()) {
    for (std::size_t i = 0; i < args.images.size(); ++i) ids.push_back(static_cast<std::int64_t>(i) + 1);
    return ids;
  }
  const auto gt = eval::ReadCocoGroundTruth(args.gt);
  for (const auto& file : args.images) {
    try {
      ids.push_back(eval::ImageIdOfFile(gt, file));
    } catch (const std::runtime_error& e) {
      throw std::invalid_argument(fmt::format("--gt {}: image {}: {}", args.gt, file, e.what()));
    }
  }
  return ids;
}

int Detect(const DetectArgs& args) {
  const std::string& stage_name = DetectorStage(args.detector);
  PluginRegistry registry(SearchPath(args.plugin_path));
  const std::vector<std::int64_t> image_ids = ImageIds(args);
  fs::create_directories(args.out);
  const auto detector =
      MakeSingleStage(registry, stage_name, "detector " + args.detector, args.overrides, "min_radius_mm=2.2", args.out);

  nlohmann::json results = nlohmann::json::array();
  nlohmann::json images = nlohmann::json::array();
  int failures = 0;
  for (std::size_t i = 0; i < args.images.size(); ++i) {
    const auto& file = args.images[i];
    Tile tile;
    tile.tile_index = static_cast<int>(i);
    tile.scale_mm_per_px = args.scale_um_per_px / 1000.0;
    // One bad image is reported and skipped; the others are still detected.
    Emitted emitted;
    try {
      tile.image = ReadGrayImage(file);
      if (const auto problem = TileGeometryProblem(tile.image.cols, tile.image.rows, tile.scale_mm_per_px); !problem.empty())
        throw std::invalid_argument(problem);
      emitted = detector->Process(tile.key(), {{"tile", Packet::Make(tile)}});
    } catch (const ImageFileError& e) {
      std::cerr << "error: " << file << ": " << e.reason() << "; skipped\n";
      ++failures;
      continue;
    } catch (const std::exception& e) {
      std::cerr << "error: " << file << ": " << e.what() << "; skipped\n";
      ++failures;
      continue;
    }
    const Detections& found = emitted.Require<Detections>("detections");
    images.push_back({{"id", image_ids[i]}, {"file_name", file}, {"width", tile.image.cols}, {"height", tile.image.rows}});
    cv::Mat overlay;
    cv::cvtColor(tile.image, overlay, cv::COLOR_GRAY2BGR);
    int full = 0, partial = 0;
    for (const auto& c : found.cells) {
      const bool is_full = c.detection_class == DetectionClass::kFullyVisible;
      (is_full ? full : partial)++;
      results.push_back({{"image_id", image_ids[i]}, {"file_name", file}, {"category_id", static_cast<int>(c.detection_class) + 1},
                         {"bbox", {c.box_px.x, c.box_px.y, c.box_px.width, c.box_px.height}}, {"score", c.score},
                         {"centre_px", {c.centre_px.x(), c.centre_px.y()}}, {"radius_px", c.radius_px}});
      cv::circle(overlay, cv::Point(cvRound(c.centre_px.x()), cvRound(c.centre_px.y())), cvRound(c.radius_px),
                 is_full ? kFullyVisibleColour : kPartiallyOccludedColour, std::max(2, overlay.cols / 800), cv::LINE_AA);
    }
    DrawLegend(overlay, full, partial);
    const auto overlay_file = fs::path(args.out) / (fs::path(file).stem().string() + "_detections.png");
    cv::imwrite(overlay_file.string(), overlay);
    std::cout << fmt::format("{}: {} cells ({} fully visible, {} partially occluded) -> {}\n", file, full + partial, full,
                             partial, overlay_file.string());
  }
  detector->Close();
  const auto results_file = fs::path(args.out) / "results.json";
  std::ofstream(results_file) << results.dump(1) << "\n";
  // COCO's image-info shape (as image_info_test2017.json): the images and the categories the results use.
  const nlohmann::json image_info = {
      {"images", images},
      {"categories", {{{"id", 1}, {"name", "fully_visible"}}, {{"id", 2}, {"name", "partially_occluded"}}}}};
  std::ofstream(fs::path(args.out) / "images.json") << image_info.dump(1) << "\n";
  std::cout << "COCO-style results: " << results_file.string() << "\n";
  return failures == 0 ? kExitOk : kExitRunFailed;
}

}  // namespace

void AddDetectCommand(CLI::App& app, Command* run) {
  auto args = std::make_shared<DetectArgs>();
  auto* cmd = app.add_subcommand("detect", "run a cell detector on your own images (COCO results + overlays)");
  cmd->add_option("--detector", args->detector, DetectorNamesText())->check(CLI::IsMember(DetectorNames()));
  AddSetOption(cmd, &args->overrides, "a detector parameter: name=value (repeatable)");
  cmd->add_option("--scale", args->scale_um_per_px, "pixel size of the images on the comb, um/px (e.g. 67)")
      ->required()
      ->check(CLI::Range(1.0, 1000.0));
  cmd->add_option("images", args->images, "image files")->required();
  cmd->add_option("--out", args->out, "output directory (default detections/)");
  cmd->add_option("--gt", args->gt, "COCO ground truth: results take its image ids (matched by file name)")
      ->check(CLI::ExistingFile);
  AddPluginPathOption(cmd, &args->plugin_path);
  cmd->callback([run, args] { *run = [args] { return Detect(*args); }; });
}

}  // namespace combmap::cli
