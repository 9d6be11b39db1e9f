#include "detection_eval.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <fstream>
#include <stdexcept>

#include "combmap/cell_truth.hpp"

namespace combmap::eval_stages {

namespace {
const std::map<int, std::string> kCategories = {{1, "fully_visible"}, {2, "partially_occluded"}};
}

std::vector<eval::GroundTruthBox> GroundTruthBoxes(const Tile& tile, std::int64_t image_id, bool open_only) {
  std::vector<eval::GroundTruthBox> out;
  for (const auto& c : tile.ground_truth->cells) {
    if (!combmap::InView(c) || (open_only && combmap::IsCapped(c))) continue;
    const int category = c.visibility == CellVisibility::kFullyVisible ? 1 : 2;
    out.push_back({image_id, category,
                   cv::Rect2d(c.centre_px.x() - c.radius_px, c.centre_px.y() - c.radius_px, 2 * c.radius_px, 2 * c.radius_px)});
  }
  return out;
}

std::vector<eval::DetectedBox> DetectedBoxes(const Detections& detections, std::int64_t image_id) {
  std::vector<eval::DetectedBox> out;
  for (const auto& d : detections.cells) {
    out.push_back({image_id, static_cast<int>(d.detection_class) + 1, d.box_px, d.score});
  }
  return out;
}

StageInfo DetectionEval::Info() {
  return {.name = "eval.detection",
          .summary = "AP, AP50, precision and recall of a detector against the simulator's ground truth",
          .yaml_example = "id: score\nstage: eval.detection\ninputs: {tile: gantry/tile, detections: detect/detections}",
          .inputs = {kTile, kDetections}};
}

DetectionEval::DetectionEval(const Options& options, const StageContext& context)
    : options_(options), context_(context) {}

void DetectionEval::Process(const Inputs& in, Outputs&) {
  const Tile& tile = *in.Get(kTile);
  if (!tile.ground_truth) {
    throw std::runtime_error("eval.detection needs tiles with ground truth (a gantry.sim source); " +
                             tile.key().ToString() + " has none");
  }
  std::lock_guard lock(mutex_);
  const std::int64_t id = next_image_++;
  auto gt = GroundTruthBoxes(tile, id, options_.cells == "open");
  auto dets = DetectedBoxes(*in.Get(kDetections), id);
  ground_truth_.insert(ground_truth_.end(), gt.begin(), gt.end());
  detections_.insert(detections_.end(), dets.begin(), dets.end());
}

void DetectionEval::EndOfStream(Outputs&) {
  eval::DetectionEvalOptions o;
  o.score_threshold = options_.score_threshold;
  auto per_class = eval::EvaluateDetections(ground_truth_, detections_, kCategories, o);
  o.class_agnostic = true;
  auto agnostic = eval::EvaluateDetections(ground_truth_, detections_, kCategories, o);
  agnostic[0].name = options_.cells == "open" ? "any open cell" : "any cell";
  per_class.push_back(agnostic[0]);
  nlohmann::json j;
  for (const auto& m : per_class) {
    const std::string key = m.category_id == 0 ? "any" : m.name;
    auto set = [&](const std::string& name, double v, const char* doc) { context_.metrics->Set(key + "." + name, v, "%", doc); };
    if (m.ap) set("ap", 100 * *m.ap, "AP@[.50:.05:.95]");
    if (m.ap50) set("ap50", 100 * *m.ap50, "AP at IoU 0.5");
    set("precision", 100 * m.precision, "precision at IoU 0.5, score >= threshold");
    set("recall", 100 * m.recall, "recall at IoU 0.5, score >= threshold");
    j[key] = {{"ap", m.ap.value_or(-1)}, {"ap50", m.ap50.value_or(-1)}, {"ap75", m.ap75.value_or(-1)},
              {"precision", m.precision}, {"recall", m.recall}, {"ground_truth", m.ground_truth},
              {"detections", m.detections}};
  }
  j["tiles"] = next_image_;
  std::ofstream(context_.output_dir / (options_.file_prefix + ".txt"))
      << eval::FormatDetectionTable(per_class, fmt::format("detection on {} tiles (%, IoU 0.5, score >= {})", next_image_,
                                                           options_.score_threshold));
  std::ofstream(context_.output_dir / (options_.file_prefix + ".json")) << j.dump(2) << "\n";
}

}  // namespace combmap::eval_stages
