// `combmap dataset export`: seeded training/evaluation datasets from the hive simulator
// (docs/datasets.md).

#include <fmt/format.h>

#include <iostream>
#include <map>
#include <optional>
#include <sstream>

#include "cli_common.hpp"
#include "combmap/options_yaml.hpp"
#include "combmap/sim/datasets.hpp"

namespace combmap::cli {

void AddDatasetFromRealCommand(CLI::App* dataset, Command* run);  // dataset_real_command.cpp

namespace {

struct ExportArgs {
  std::string kind = "all";
  std::string out;
  std::vector<std::string> overrides;  // name=value, simulator or dataset parameter
  std::string params_file;
  std::string split;                   // "0.7,0.15,0.15"
  std::optional<std::int64_t> seed;
  std::int64_t seed_value = 0;
  std::string command;                 // as typed, quoted in the READMEs

  std::vector<sim::DatasetKind> Kinds() const {
    if (kind == "all") return {sim::DatasetKind::kDetection, sim::DatasetKind::kClassification, sim::DatasetKind::kTriplets,
                               sim::DatasetKind::kTilePairs, sim::DatasetKind::kMapPairs};
    std::vector<sim::DatasetKind> out_kinds;
    std::stringstream ss(kind);
    for (std::string k; std::getline(ss, k, ',');) {
      const auto parsed = sim::ParseDatasetKind(k);
      if (!parsed) {
        Diagnostics d;
        d.Error({"--kind", 0, 0}, "unknown dataset kind '" + k + "'",
                "one of detection, classification, triplets, tile-pairs, map-pairs, all (comma-separated)");
        d.ThrowIfAny("invalid arguments");
      }
      out_kinds.push_back(*parsed);
    }
    return out_kinds;
  }

  // The file first, then each --set, then --split and --seed: later wins.
  sim::ExportOptions Load() const {
    sim::ExportOptions options;
    Diagnostics d;
    for (const auto& source : CommandLineParams(params_file, overrides, "image_width_px=640", &d)) {
      sim::LoadExportParams(source.params, source.file, &options, &d);
    }
    if (!split.empty()) {
      YAML::Node m(YAML::NodeType::Map);
      m["split"] = YAML::Load("[" + split + "]");
      sim::LoadExportParams(m, "--split " + split, &options, &d);
    }
    if (seed) {
      YAML::Node m(YAML::NodeType::Map);
      m["seed"] = *seed;
      sim::LoadExportParams(m, "--seed", &options, &d);
    }
    if (d.empty()) sim::CheckExportOptions(options, &d);
    d.ThrowIfAny("invalid dataset export parameters");
    return options;
  }
};

std::string QuoteArg(const std::string& a) {
  if (!a.empty() && a.find_first_of(" \t\"'$\\[]{}*?;&|<>()") == std::string::npos) return a;
  std::string q = "'";
  for (char c : a) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

int RunExport(const ExportArgs& args) {
  const auto kinds = args.Kinds();
  const auto options = args.Load();
  const auto summary = sim::ExportDatasets(options, kinds, args.out, args.command);
  std::cout << fmt::format("{} scan(s), {} tiles rendered in {:.1f} s; wrote into {}:\n", summary.scans, summary.tiles_rendered,
                           summary.seconds, args.out);
  for (const auto& [kind, counts] : summary.counts) {
    std::cout << "  " << sim::ToString(kind) << ":";
    std::map<std::string, std::int64_t> totals;
    for (const auto& m : counts.per_split)
      for (const auto& [k, v] : m) totals[k] += v;
    for (const auto& [k, v] : totals) std::cout << fmt::format(" {} {};", k, v);
    if (totals.empty()) std::cout << " nothing (see its README.md)";
    std::cout << "\n";
  }
  return kExitOk;
}

}  // namespace

void AddDatasetCommands(CLI::App& app, Command* run) {
  auto* dataset = app.add_subcommand("dataset", "training sets: simulated (export), real marked images (from-real), review corrections (from-review)");
  dataset->require_subcommand(1);
  auto args = std::make_shared<ExportArgs>();
  auto* exp = dataset->add_subcommand("export", "export seeded datasets with train/val/test splits (docs/datasets.md)");
  exp->add_option("--kind", args->kind,
                  "detection, classification, triplets, tile-pairs, map-pairs or all; several comma-separated")
      ->capture_default_str();
  exp->add_option("--out", args->out, "output directory; each dataset goes into a folder named by its kind")->required();
  AddSetOption(exp, &args->overrides, "a simulator or dataset parameter: name=value (repeatable)");
  exp->add_option("--params", args->params_file, "YAML map of simulator and dataset parameters");
  exp->add_option("--split", args->split, "train,val,test shares, e.g. 0.7,0.15,0.15 (the 'split' parameter)");
  auto* seed = exp->add_option("--seed", args->seed_value, "the simulator seed (also seeds splits and triplet sampling)");
  exp->callback([run, args, seed] {
    if (seed->count() > 0) args->seed = args->seed_value;
    // The command as given, quoted in the READMEs.
    std::string c = "combmap dataset export --kind " + QuoteArg(args->kind) + " --out " + QuoteArg(args->out);
    if (!args->params_file.empty()) c += " --params " + QuoteArg(args->params_file);
    for (const auto& o : args->overrides) c += " --set " + QuoteArg(o);
    if (!args->split.empty()) c += " --split " + QuoteArg(args->split);
    if (args->seed) c += fmt::format(" --seed {}", *args->seed);
    args->command = c;
    *run = [args] { return RunExport(*args); };
  });
  AddDatasetFromRealCommand(dataset, run);
}

}  // namespace combmap::cli
