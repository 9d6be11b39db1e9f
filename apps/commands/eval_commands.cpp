// `combmap eval detection`: detection metrics from COCO JSON files, as the thesis reports them
// (default) or as pycocotools' COCOeval computes them (--coco); text on stdout, --json for a file.

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <fstream>
#include <iostream>

#include "cli_common.hpp"
#include "combmap/eval/coco_eval.hpp"
#include "combmap/eval/detection_metrics.hpp"

namespace combmap::cli {

void AddEvalRealCommand(CLI::App* eval, Command* run);  // eval_real_command.cpp
void AddEvalCalibrationCommand(CLI::App* eval, Command* run);  // eval_calibration_command.cpp

namespace {

struct EvalDetectionArgs {
  std::string gt, results, json_out;
  double score = 0.5;
  bool agnostic = false;
  bool coco = false;
  std::vector<int> max_dets = {1, 10, 100};
};

nlohmann::json OptionalJson(const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(); }

nlohmann::json ThesisJson(const std::vector<eval::ClassDetectionMetrics>& metrics, const EvalDetectionArgs& args) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& m : metrics) {
    rows.push_back({{"category_id", m.category_id}, {"name", m.name}, {"ground_truth", m.ground_truth},
                    {"detections", m.detections}, {"AP", OptionalJson(m.ap)}, {"AP50", OptionalJson(m.ap50)},
                    {"AP75", OptionalJson(m.ap75)}, {"precision", m.precision}, {"recall", m.recall},
                    {"true_positives", m.true_positives}, {"false_positives", m.false_positives},
                    {"false_negatives", m.false_negatives}});
  }
  return {{"mode", "thesis"}, {"score_threshold", args.score}, {"pr_iou", 0.5}, {"classes", rows}};
}

nlohmann::json CocoJson(const eval::CocoEvalResult& r, const EvalDetectionArgs& args) {
  nlohmann::json stats = nlohmann::json::object(), cats = nlohmann::json::array();
  for (const auto& [name, value] : r.stats) stats[name] = value;
  for (const auto& c : r.categories) {
    cats.push_back({{"category_id", c.category_id}, {"name", c.name}, {"ground_truth", c.ground_truth},
                    {"detections", c.detections}, {"AP", c.ap}, {"AP50", c.ap50}, {"AP75", c.ap75}, {"AR", c.ar}});
  }
  return {{"mode", "coco"}, {"max_dets", args.max_dets}, {"iou_thresholds", eval::CocoIouThresholds()},
          {"stats", stats}, {"categories", cats}};
}

int EvalDetection(const EvalDetectionArgs& args) {
  const auto gt = eval::ReadCocoGroundTruth(args.gt);
  const auto dets = eval::ReadCocoResults(args.results, gt);
  const std::string counts = fmt::format("{} images, {} boxes, {} detections", gt.image_files.size(), gt.boxes.size(), dets.size());
  nlohmann::json j;
  if (args.coco) {
    const eval::CocoEvalOptions options{.max_dets = args.max_dets};
    const auto r = eval::EvaluateCoco(gt, dets, options);
    std::cout << counts << " (pycocotools COCOeval, bbox)\n" << eval::FormatCocoSummary(r, options);
    j = CocoJson(r, args);
  } else {
    eval::DetectionEvalOptions o;
    o.score_threshold = args.score;
    auto m = eval::EvaluateDetections(gt.boxes, dets, gt.categories, o);
    if (args.agnostic) {
      o.class_agnostic = true;
      auto a = eval::EvaluateDetections(gt.boxes, dets, gt.categories, o);
      a[0].name = "any class";
      m.push_back(a[0]);
    }
    std::cout << eval::FormatDetectionTable(
        m, fmt::format("{} (%, P/R at IoU 0.5, score >= {})", counts, args.score));
    j = ThesisJson(m, args);
  }
  if (!args.json_out.empty()) {
    j["ground_truth"] = args.gt;
    j["results"] = args.results;
    j["images"] = gt.image_files.size();
    j["annotations"] = gt.boxes.size();
    j["detection_count"] = dets.size();
    std::ofstream out(args.json_out);
    if (!(out << j.dump(1) << "\n")) throw std::runtime_error("cannot write " + args.json_out);
  }
  return kExitOk;
}

}  // namespace

void AddEvalCommands(CLI::App& app, Command* run) {
  auto* eval = app.add_subcommand("eval", "the thesis's metric tables");
  eval->require_subcommand(1);
  auto args = std::make_shared<EvalDetectionArgs>();
  auto* det = eval->add_subcommand("detection", "AP@[.50:.05:.95], AP50, P and R per class (COCO JSON in)");
  det->add_option("--gt", args->gt, "COCO ground truth (images, annotations, categories)")->required();
  det->add_option("--results", args->results, "COCO results: a list of {image_id|file_name, category_id, bbox, score}")
      ->required();
  det->add_option("--score", args->score, "score threshold for precision and recall")->check(CLI::Range(0.0, 1.0));
  auto* agnostic = det->add_flag("--class-agnostic", args->agnostic, "also match regardless of class");
  det->add_flag("--coco", args->coco,
                "pycocotools' COCOeval instead: maxDets, area ranges, iscrowd, its 12 summary figures (docs/coco.md)")
      ->excludes(agnostic);
  det->add_option("--max-dets", args->max_dets, "with --coco: three ascending per-image caps (default 1,10,100)")
      ->delimiter(',')
      ->expected(3);
  det->add_option("--json", args->json_out, "also write every figure to this JSON file");
  det->callback([run, args] { *run = [args] { return EvalDetection(*args); }; });
  AddEvalRealCommand(eval, run);
  AddEvalCalibrationCommand(eval, run);
}

}  // namespace combmap::cli
