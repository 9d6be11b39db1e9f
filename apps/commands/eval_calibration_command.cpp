// `combmap eval calibration`: the calibration statistics (eval/include/combmap/eval/image_statistics.hpp)
// of real marked images and of rendered tiles with their truth, side by side: grey levels of
// interiors, walls and cappings, texture, edge width, noise, illumination, JPEG, bee coverage
// (docs/simulator.md, "Measured against real images"). Reads the marks as `combmap eval real`
// does. Writes calibration.md (the table, also on stdout), calibration.csv and calibration.png
// (crops of open comb, cappings and bees per image).

#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <iostream>

#include <opencv2/imgcodecs.hpp>

#include "cli_common.hpp"
#include "combmap/eval/image_statistics.hpp"
#include "combmap/options_yaml.hpp"
#include "combmap/sim/simulator.hpp"

namespace combmap::cli {

namespace fs = std::filesystem;

namespace {

struct EvalCalibrationArgs {
  std::vector<std::string> inputs;  // marked images or folders
  std::string images;               // where marked_cells.json's images are, when not beside it
  bool sim = false;
  std::string sim_params;
  std::vector<std::string> sim_overrides;
  std::vector<double> sim_scales_um;  // empty: the world's own render.scale_mm_per_px
  int sim_tiles = 2;
  double crop_mm = 16, px_per_mm = 8;
  std::string out = "calibration";
};

std::vector<eval::MarkedImage> ReadInputs(const EvalCalibrationArgs& args) {
  std::vector<eval::MarkedImage> marked;
  for (const auto& in : args.inputs) {
    if (!fs::exists(in)) throw std::runtime_error(fmt::format("'{}': no such file or folder", in));
    if (fs::is_directory(in)) {
      // --images is for the folders whose marked_cells.json names images kept elsewhere.
      const bool apart = !args.images.empty() && fs::exists(fs::path(in) / "marked_cells.json");
      for (auto& m : eval::ReadMarkedFolder(in, apart ? args.images : std::string())) marked.push_back(std::move(m));
    } else {
      marked.push_back(eval::ReadMarkedImage(in));
    }
  }
  return marked;
}

sim::SimulatorOptions LoadSimOptions(const EvalCalibrationArgs& args) {
  sim::SimulatorOptions o;
  Diagnostics d;
  const auto sources = CommandLineParams(args.sim_params, args.sim_overrides, "bee_coverage=0.35", &d);
  for (std::size_t i = 0; i < sources.size(); ++i)
    LoadOptions(sources[i].params, sources[i].file, "simulator", &o, &d, i + 1 == sources.size());
  d.ThrowIfAny("invalid simulator parameters (--sim-params, --sim-set)");
  return o;
}

// `count` tiles of the world's first scan at `scale_mm_per_px`: of 4 x count tiles spread evenly
// along the snake, those showing most of both open and capped cells (a tile of open brood alone
// says nothing about cappings).
std::vector<eval::CalibrationImage> RenderTiles(sim::SimulatorOptions o, double scale_mm_per_px, int count) {
  o.render.scale_mm_per_px = scale_mm_per_px;
  const sim::HiveSimulator simulator(o);
  const auto plans = simulator.PlanScans();
  if (plans.empty()) throw std::runtime_error("--sim: the world plans no scan");
  const auto& plan = plans.front();
  const int n = static_cast<int>(plan.tiles.size()), candidates = std::min(n, 4 * count);
  std::vector<std::pair<int, eval::CalibrationImage>> scored;
  for (int k = 0; k < candidates; ++k) {
    const int index = static_cast<int>((k + 0.5) * n / candidates);
    sim::TileExtras extras;
    const Tile tile = simulator.RenderTile(plan, index, &extras);
    auto image = eval::CalibrationImageOf(tile, extras.bee_mask, fmt::format("sim-{:.0f}um-t{}", 1000 * scale_mm_per_px, index));
    image.source = fmt::format("sim: seed {} scan {} tile {}", o.seed, plan.scan_id, index);
    int open = 0, capped = 0;
    for (const auto& c : image.cells) {
      open += c.kind == eval::CalibrationCellKind::kOpen;
      capped += eval::IsCappedKind(c.kind);
    }
    scored.emplace_back(std::min(open, capped), std::move(image));
  }
  std::stable_sort(scored.begin(), scored.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<eval::CalibrationImage> out;
  for (int k = 0; k < std::min(count, static_cast<int>(scored.size())); ++k) out.push_back(std::move(scored[k].second));
  return out;
}

int EvalCalibration(const EvalCalibrationArgs& args) {
  if (args.inputs.empty() && !args.sim) throw std::invalid_argument("nothing to measure: name marked images or folders, or --sim");
  // Every image must have its marks before anything is measured.
  const auto marked = ReadInputs(args);
  std::vector<eval::CalibrationImage> real, rendered;
  for (const auto& m : marked) real.push_back(eval::CalibrationImageOf(m));
  if (args.sim) {
    const auto o = LoadSimOptions(args);
    std::vector<double> scales;
    for (double um : args.sim_scales_um) scales.push_back(um / 1000);
    if (scales.empty()) scales.push_back(o.render.scale_mm_per_px);
    for (double s : scales)
      for (auto& im : RenderTiles(o, s, args.sim_tiles)) rendered.push_back(std::move(im));
  }
  std::vector<const eval::CalibrationImage*> images;
  for (const auto* block : {&real, &rendered})
    for (const auto& im : *block) images.push_back(&im);
  fs::create_directories(args.out);
  std::vector<eval::ImageStatistics> stats;
  for (const auto* im : images) {
    stats.push_back(eval::MeasureImageStatistics(*im));
    const auto& s = stats.back();
    std::cout << fmt::format("{} ({}): {:.1f} um/px, {} cells ({} open, {} capped, {} under bees), {} walls\n", s.name, s.source,
                             1000 * s.scale_mm_per_px, im->cells.size(), s.cells_open, s.cells_capped, s.cells_under_bee, s.edges);
  }
  const std::string table = eval::FormatCalibrationTable(stats);
  std::cout << table;
  std::ofstream(fs::path(args.out) / "calibration.md") << table;
  std::ofstream(fs::path(args.out) / "calibration.csv") << eval::CalibrationCsv(stats);
  const fs::path picture = fs::path(args.out) / "calibration.png";
  cv::imwrite(picture.string(), eval::DrawCalibrationCrops({real, rendered}, args.px_per_mm, args.crop_mm));
  std::cout << "wrote " << (fs::path(args.out) / "calibration.md").string() << ", calibration.csv, " << picture.string() << "\n";
  return kExitOk;
}

}  // namespace

// Registered by AddEvalCommands (eval_commands.cpp) on its `eval` subcommand.
void AddEvalCalibrationCommand(CLI::App* eval, Command* run) {
  auto args = std::make_shared<EvalCalibrationArgs>();
  auto* cmd = eval->add_subcommand("calibration", "measure real marked images and rendered tiles side by side (the simulator's calibration)");
  cmd->add_option("inputs", args->inputs,
                  "marked images, or folders of them (the formats `combmap eval real` reads; marked_cells.json alone with --images)");
  cmd->add_option("--images", args->images, "folder of the images that a folder's marked_cells.json names, when kept apart from the marks (other folders ignore it)");
  cmd->add_flag("--sim", args->sim, "also render tiles of a simulated world and measure them with their truth");
  cmd->add_option("--sim-params", args->sim_params, "YAML file of simulator parameters (the names gantry.sim takes)");
  cmd->add_option("--sim-set", args->sim_overrides, "a simulator parameter: name=value (repeatable), e.g. bee_coverage=0.35")
      ->allow_extra_args(false);
  cmd->add_option("--sim-scale", args->sim_scales_um, "render at these pixel sizes, um/px (comma-separated; default the world's)")
      ->delimiter(',')
      ->check(CLI::Range(10.0, 200.0));
  cmd->add_option("--sim-tiles", args->sim_tiles, "tiles per scale (default 2)")->check(CLI::Range(1, 50));
  cmd->add_option("--crop-mm", args->crop_mm, "side of each crop of the picture, mm (default 16)")->check(CLI::Range(4.0, 60.0));
  cmd->add_option("--px-per-mm", args->px_per_mm, "the picture's resolution (default 8: below every image's own)")->check(CLI::Range(2.0, 40.0));
  cmd->add_option("--out", args->out, "output directory (default calibration/)");
  cmd->callback([run, args] { *run = [args] { return EvalCalibration(*args); }; });
}

}  // namespace combmap::cli
