// `combmap eval detection`: the thesis's detection metrics from COCO JSON files.

#include <fmt/format.h>

#include <iostream>

#include "cli_common.hpp"
#include "combmap/eval/detection_metrics.hpp"

namespace combmap::cli {

void AddEvalRealCommand(CLI::App* eval, Command* run);  // eval_real_command.cpp

void AddEvalCommands(CLI::App& app, Command* run) {
  auto* eval = app.add_subcommand("eval", "the thesis's metric tables");
  eval->require_subcommand(1);
  struct Args {
    std::string gt, results;
    double score = 0.5;
    bool agnostic = false;
  };
  auto args = std::make_shared<Args>();
  auto* det = eval->add_subcommand("detection", "AP@[.50:.05:.95], AP50, P and R per class (COCO JSON in)");
  det->add_option("--gt", args->gt, "COCO ground truth (images, annotations, categories)")->required();
  det->add_option("--results", args->results, "COCO results: a list of {image_id|file_name, category_id, bbox, score}")
      ->required();
  det->add_option("--score", args->score, "score threshold for precision and recall")->check(CLI::Range(0.0, 1.0));
  det->add_flag("--class-agnostic", args->agnostic, "also match regardless of class");
  det->callback([run, args] {
    *run = [args] {
      const auto gt = eval::ReadCocoGroundTruth(args->gt);
      const auto dets = eval::ReadCocoResults(args->results, gt);
      eval::DetectionEvalOptions o;
      o.score_threshold = args->score;
      auto m = eval::EvaluateDetections(gt.boxes, dets, gt.categories, o);
      if (args->agnostic) {
        o.class_agnostic = true;
        auto a = eval::EvaluateDetections(gt.boxes, dets, gt.categories, o);
        a[0].name = "any class";
        m.push_back(a[0]);
      }
      std::cout << eval::FormatDetectionTable(
          m, fmt::format("{} images, {} boxes, {} detections (%, P/R at IoU 0.5, score >= {})", gt.image_files.size(),
                         gt.boxes.size(), dets.size(), args->score));
      return kExitOk;
    };
  });
  AddEvalRealCommand(eval, run);
}

}  // namespace combmap::cli
