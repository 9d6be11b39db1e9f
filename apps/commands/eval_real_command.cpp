// `combmap eval real`: scores a detector, and the classifier's capped-vs-open answer, on a folder
// of real comb images whose cells were marked by hand, at each image's true scale. The detector
// and the classifier are the pipelines' own stages, loaded from their plugins (docs/coco.md,
// "Marked real images"). Writes a table (stdout and real_metrics.txt), real_metrics.csv and an overlay
// per image, with IMAGE_located.csv: every mark and every located cell, which is on which.

#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>

#include <opencv2/imgcodecs.hpp>

#include "cli_common.hpp"
#include "combmap/eval/real_images.hpp"
#include "detector_stages.hpp"

namespace combmap::cli {

namespace fs = std::filesystem;

namespace {

struct EvalRealArgs {
  std::string folder;
  std::string images;  // where marked_cells.json's images are, when not beside it
  std::string detector = "yolo";
  bool marks_as_detections = false;  // the marks are the detections: the classifier scored on every marked cell
  std::vector<std::string> detector_overrides;
  bool lattice = false;
  std::vector<std::string> lattice_overrides;
  bool classify = true;
  std::vector<std::string> classifier_overrides;
  double score = 0.5;
  std::string out = "real_eval";
  std::vector<std::string> plugin_path;
};

bool CalledCapped(const ClassProbabilities& p) {
  const auto best = static_cast<ObservationClass>(std::max_element(p.begin(), p.end()) - p.begin());
  return best == ObservationClass::kCappedBrood || best == ObservationClass::kHoney;
}

std::string CsvValue(const std::optional<double>& v) { return v ? fmt::format("{:.4f}", *v) : ""; }

int EvalReal(const EvalRealArgs& args) {
  if (args.marks_as_detections && args.lattice) throw std::invalid_argument("--marks-as-detections: no --lattice (the marks are every cell)");
  if (args.marks_as_detections && !args.classify) throw std::invalid_argument("--marks-as-detections scores the classifier: drop --no-classifier");
  const std::string& detector_stage = DetectorStage(args.detector);
  // Every image must have its marks before anything runs.
  auto images = eval::ReadMarkedFolder(args.folder, args.images);
  PluginRegistry registry(SearchPath(args.plugin_path));
  fs::create_directories(args.out);
  MetricsRecorder metrics;
  std::unique_ptr<SingleStage> detector;
  if (!args.marks_as_detections)
    detector = MakeSingleStage(registry, detector_stage, "detector " + args.detector, args.detector_overrides, "name=value",
                               args.out, &metrics);
  std::unique_ptr<SingleStage> lattice;
  if (args.lattice)
    lattice = MakeSingleStage(registry, "lattice.complete", "lattice completion", args.lattice_overrides, "name=value",
                              args.out, &metrics);
  std::unique_ptr<SingleStage> classifier;
  if (args.classify)
    classifier = MakeSingleStage(registry, "classify.xresnet", "classifier", args.classifier_overrides, "name=value",
                                 args.out, &metrics);

  eval::RealScoreOptions options;
  options.score_threshold = args.score;
  std::vector<eval::RealImageScore> scores;
  std::ofstream csv(fs::path(args.out) / "real_metrics.csv");
  csv << "image,format,scale_um_per_px,marked,marked_open,marked_capped,detections,outside_region,matched,false_positives,"
         "precision,recall_all,recall_open,recall_capped,capped_called_capped,open_called_open,"
         "marked_hidden,on_bee,located,located_matched,located_matched_hidden,recall_located,recall_hidden_located,precision_located,"
         "marked_unclear,matched_unclear,unclear_called_capped\n";
  for (std::size_t i = 0; i < images.size(); ++i) {
    auto& marks = images[i];
    Tile tile;
    tile.tile_index = static_cast<int>(i);
    tile.image = eval::LoadMarkedImageGrey(&marks);
    tile.scale_mm_per_px = eval::ScaleMmPerPx(marks);
    const Packet tile_packet = Packet::Make(tile);
    Packet found = detector ? detector->Process(tile.key(), {{"tile", tile_packet}}).First("detections")
                            : Packet::Make(Detections{tile.key(), tile.scale_mm_per_px, eval::MarksAsDetections(marks)});
    std::vector<Detection> proposed;  // located, not seen: the lattice's cells on geometry alone
    if (lattice) {  // the detections, then the cells it proposes that the image shows
      const Emitted completed = lattice->Process(tile.key(), {{"tile", tile_packet}, {"detections", found}});
      found = completed.First("detections");
      proposed = completed.Require<Detections>("proposed").cells;
    }
    const auto& detections = found.Get<Detections>()->cells;
    std::vector<bool> called_capped;
    if (classifier) {
      const auto classes = classifier->Process(tile.key(), {{"tile", tile_packet}, {"detections", found}});
      for (const auto& p : classes.Require<CellClasses>("classes").probabilities) called_capped.push_back(CalledCapped(p));
    }
    eval::RealImageMatch match, located_match;
    const auto score = eval::ScoreRealImage(marks, detections, called_capped, options, &match, proposed, &located_match);
    scores.push_back(score);
    const fs::path overlay = fs::path(args.out) / (marks.image_file.stem().string() + "_real_eval.png");
    cv::imwrite(overlay.string(), eval::DrawRealOverlay(tile.image, marks, detections, called_capped, match, score, proposed, &located_match));
    std::ofstream(fs::path(args.out) / (marks.image_file.stem().string() + "_located.csv"))
        << eval::LocatedCsv(marks, eval::LocatedCells(detections, proposed), located_match);
    csv << fmt::format("{},{},{:.2f},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", score.image, marks.format,
                       1000 * score.scale_mm_per_px, score.marked, score.marked_open, score.marked_capped, score.detections,
                       score.outside_region, score.matched, score.false_positives, CsvValue(score.precision()),
                       CsvValue(score.recall_all()), CsvValue(score.recall_open()), CsvValue(score.recall_capped()),
                       CsvValue(score.capped_agreement()), CsvValue(score.open_agreement()), score.marked_hidden, score.on_bee,
                       score.located, score.located_matched, score.located_matched_hidden, CsvValue(score.recall_located()),
                       CsvValue(score.recall_hidden_located()), CsvValue(score.precision_located()), score.marked_unclear,
                       score.matched_unclear, score.unclear_called_capped);
    std::cout << fmt::format("{}: {} marks ({}, {:.1f} um/px), {} detections at score >= {} -> {}\n", marks.image_file.string(),
                             score.marked, marks.format, 1000 * score.scale_mm_per_px, score.detections, args.score, overlay.string());
  }
  const std::string table = fmt::format("detector {}{}{}\n", args.marks_as_detections ? "none (the marks as detections)" : args.detector,
                                        args.lattice ? " + lattice.complete" : "",
                                        args.classify ? ", classifier classify.xresnet" : "") +
                            eval::FormatRealScores(scores);
  std::cout << table;
  std::ofstream(fs::path(args.out) / "real_metrics.txt") << table;
  return kExitOk;
}

}  // namespace

// Registered by AddEvalCommands (eval_commands.cpp) on its `eval` subcommand.
void AddEvalRealCommand(CLI::App* eval, Command* run) {
  auto args = std::make_shared<EvalRealArgs>();
  auto* cmd = eval->add_subcommand("real", "score a detector and the capped-vs-open answer on real images with marked cells");
  cmd->add_option("folder", args->folder,
                  "folder of images with their marks (biorobotics JSON, brood-counter TXT, marked_cells.json), or of marked_cells.json "
                  "alone with --images")
      ->required();
  cmd->add_option("--images", args->images,
                  "folder of the images that FOLDER's marked_cells.json names, when they are kept apart from the marks");
  cmd->add_option("--detector", args->detector, DetectorNamesText())->check(CLI::IsMember(DetectorNames()));
  AddSetOption(cmd, &args->detector_overrides, "a detector parameter: name=value (repeatable)");
  cmd->add_flag("--marks-as-detections", args->marks_as_detections,
                "no detector: every marked cell in view is a detection, so the classifier's capped-vs-open answer is scored on all marks");
  cmd->add_flag("--lattice", args->lattice, "complete the detections along the comb's lattice (stage lattice.complete)");
  cmd->add_option("--lattice-set", args->lattice_overrides, "a lattice.complete parameter: name=value (repeatable)")
      ->allow_extra_args(false);
  cmd->add_option("--classifier-set", args->classifier_overrides, "a classify.xresnet parameter: name=value (repeatable)")
      ->allow_extra_args(false);
  cmd->add_flag("!--no-classifier", args->classify, "score the detector only");
  cmd->add_option("--score", args->score, "detections below this score are not counted")->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--out", args->out, "output directory for the table, the CSV and the overlays (default real_eval/)");
  AddPluginPathOption(cmd, &args->plugin_path);
  cmd->callback([run, args] { *run = [args] { return EvalReal(*args); }; });
}

}  // namespace combmap::cli
