// `combmap dataset from-real FOLDER --out DIR`: the marked cells of real comb images as
// capped-vs-open classification crops, cut as classify.xresnet cuts them (docs/datasets.md,
// "Real crops"; eval/include/combmap/eval/real_crops.hpp). The classifier's real-crop training
// (training/classifier/train.py --real) reads them.

#include <fmt/format.h>

#include <iostream>

#include "cli_common.hpp"
#include "combmap/eval/real_crops.hpp"

namespace combmap::cli {

namespace {

struct FromRealArgs {
  std::string folder;
  std::string images;  // where marked_cells.json's images are, when not beside it
  std::string out;
  std::vector<double> split = {0.8, 0.2, 0.0};
  eval::RealCropOptions options;
};

int FromReal(FromRealArgs args) {
  if (args.split.size() != 3) throw std::invalid_argument("--split: give three shares, e.g. 0.8,0.2,0");
  args.options.split = {args.split[0], args.split[1], args.split[2]};
  const auto summary = eval::WriteRealCrops(eval::ReadMarkedFolder(args.folder, args.images), args.out, args.options);
  std::cout << fmt::format("{}\nwritten to {}/{{train,val,test}}/labels.csv\n", summary.text(), args.out);
  return kExitOk;
}

}  // namespace

// Registered by AddDatasetCommands (dataset_commands.cpp) on its `dataset` subcommand.
void AddDatasetFromRealCommand(CLI::App* dataset, Command* run) {
  auto args = std::make_shared<FromRealArgs>();
  auto* cmd = dataset->add_subcommand("from-real", "capped-vs-open classification crops of real images with marked cells");
  cmd->add_option("folder", args->folder, "folder of images with their marks (the formats `combmap eval real` reads)")->required();
  cmd->add_option("--images", args->images,
                 "folder of the images that FOLDER/marked_cells.json names (FOLDER then holds only the marks; "
                 "e.g. the shared real-image set, which is never committed)");
  cmd->add_option("--out", args->out, "output directory (train/, val/, test/ go into it)")->required();
  cmd->add_option("--split", args->split, "train,val,test shares of the marks, by comb square")->delimiter(',')->capture_default_str();
  cmd->add_option("--split-region-mm", args->options.split_region_mm, "side of the comb squares that decide a mark's split")
      ->check(CLI::Range(1.0, 500.0))
      ->capture_default_str();
  cmd->add_option("--seed", args->options.seed, "seeds the order in which the squares take the shares")->capture_default_str();
  cmd->add_option("--scale-factors", args->options.scale_factors,
                  "cut each mark at these multiples of the image's true scale too (1 = true; e.g. 0.87,1,1.15)")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--crop-mm", args->options.crop_mm, "crop side (classify.xresnet's crop_mm)")
      ->check(CLI::Range(1.0, 100.0))
      ->capture_default_str();
  cmd->callback([run, args] { *run = [args] { return FromReal(*args); }; });
}

}  // namespace combmap::cli
