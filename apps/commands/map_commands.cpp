// `combmap map show|export` (any saved map M_k of a run) and `combmap eval map` (a saved map
// against the ground truth an eval.map node wrote).

#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>

#include "cli_common.hpp"
#include "combmap/eval/map_metrics.hpp"
#include "combmap/map_io.hpp"

namespace combmap::cli {

namespace fs = std::filesystem;

namespace {

struct MapArgs {
  std::string path;
  std::optional<double> at_days;
  void AddTo(CLI::App* cmd) {
    cmd->add_option("MAP", path, "a map file (.cmap) or a run's map history directory (e.g. out/default/map)")->required();
    cmd->add_option("--at", at_days, "the newest map at or before this time (days); needs a history directory");
  }
  std::pair<fs::path, CombMap> Load() const {
    const fs::path file = FindMapSnapshot(path, at_days);
    return {file, ReadMapFile(file)};
  }
};

std::string MapSummary(const fs::path& file, const CombMap& m) {
  std::array<int, kNumObservationClasses> by_class{};
  double confidence = 0;
  std::int64_t observations = 0;
  int unseen_day = 0;
  for (const Cell& c : m.cells) {
    ++by_class[static_cast<int>(c.summary.predicted_class)];
    confidence += c.summary.confidence;
    observations += c.observations;
    unseen_day += m.time_days - c.last_observed_days >= 1;
  }
  const double n = std::max<std::size_t>(1, m.cells.size());
  std::string s = fmt::format("map {}\n", file.string());
  s += fmt::format("  side {}, day {:.2f}, {} scans merged (last scan id {})\n", m.side, m.time_days, m.scans, m.last_scan_id);
  s += fmt::format("  {} cells, {} neighbour edges, {} filter states\n", m.cells.size(), m.edges.size(), m.state_names.size());
  s += fmt::format("  mean observations per cell {:.1f}, mean confidence {:.2f}, {} cells unseen for a day or more\n",
                   observations / n, confidence / n, unseen_day);
  s += "  predicted class:";
  for (int k = 0; k < kNumObservationClasses; ++k) s += fmt::format(" {} {}", kObservationClassNames[k], by_class[k]);
  return s + "\n";
}

void ExportCsv(std::ostream& out, const CombMap& m) {
  out << "id,x_mm,y_mm,r_mm,class,confidence,entropy,last_observed_class,first_observed_days,last_seen_days,"
         "last_seen_scan,observations,views,confirmed\n";
  for (const Cell& c : m.cells)
    out << fmt::format("{},{:.4f},{:.4f},{:.4f},{},{:.4f},{:.4f},{},{:.4f},{:.4f},{},{},{},{}\n", c.id, c.position_mm.x(),
                       c.position_mm.y(), c.radius_mm, ToString(c.summary.predicted_class), c.summary.confidence,
                       c.summary.entropy_nats, ToString(c.last_observed_class), c.first_observed_days, c.last_observed_days,
                       c.last_seen_scan, c.observations, c.views, int(c.confirmed));
}

void ExportJson(std::ostream& out, const CombMap& m) {
  nlohmann::json j;
  j["side"] = m.side;
  j["time_days"] = m.time_days;
  j["scans"] = m.scans;
  j["last_scan_id"] = m.last_scan_id;
  j["cells"] = nlohmann::json::array();
  for (const Cell& c : m.cells) {
    nlohmann::json probabilities;
    for (int k = 0; k < kNumObservationClasses; ++k) probabilities[std::string(kObservationClassNames[k])] = c.class_probabilities[k];
    j["cells"].push_back({{"id", c.id},
                          {"x_mm", c.position_mm.x()},
                          {"y_mm", c.position_mm.y()},
                          {"r_mm", c.radius_mm},
                          {"class", ToString(c.summary.predicted_class)},
                          {"confidence", c.summary.confidence},
                          {"entropy", c.summary.entropy_nats},
                          {"class_probabilities", probabilities},
                          {"last_observed_class", ToString(c.last_observed_class)},
                          {"first_observed_days", c.first_observed_days},
                          {"last_seen_days", c.last_observed_days},
                          {"last_seen_scan", c.last_seen_scan},
                          {"observations", c.observations},
                          {"views", c.views},
                          {"confirmed", c.confirmed}});
  }
  j["edges"] = m.edges;
  out << j.dump(1) << "\n";
}

}  // namespace

void AddMapCommands(CLI::App& app, Command* run) {
  auto* map = app.add_subcommand("map", "look into saved comb maps (any scan's map of a run)");
  map->require_subcommand(1);

  auto show_args = std::make_shared<MapArgs>();
  auto* show = map->add_subcommand("show", "print a summary of a map");
  show_args->AddTo(show);
  show->callback([run, show_args] {
    *run = [show_args] {
      const auto [file, m] = show_args->Load();
      std::cout << MapSummary(file, m);
      return kExitOk;
    };
  });

  auto export_args = std::make_shared<MapArgs>();
  auto format = std::make_shared<std::string>("csv");
  auto out_file = std::make_shared<std::string>();
  auto* exp = map->add_subcommand("export", "write a map's cells as CSV or JSON");
  export_args->AddTo(exp);
  exp->add_option("--format", *format, "csv or json")->check(CLI::IsMember({"csv", "json"}));
  exp->add_option("--out", *out_file, "output file (default: standard output)");
  exp->callback([run, export_args, format, out_file] {
    *run = [export_args, format, out_file] {
      const auto [file, m] = export_args->Load();
      std::ofstream f;
      if (!out_file->empty()) {
        f.open(*out_file);
        if (!f) throw std::runtime_error(fmt::format("cannot write '{}'", *out_file));
      }
      std::ostream& out = out_file->empty() ? std::cout : f;
      if (*format == "csv") ExportCsv(out, m);
      else ExportJson(out, m);
      if (!out_file->empty()) std::cerr << fmt::format("{} cells of {} written to {}\n", m.cells.size(), file.string(), *out_file);
      return kExitOk;
    };
  });

  CLI::App* eval = nullptr;
  try {
    eval = app.get_subcommand("eval");
  } catch (const CLI::OptionNotFound&) {
    eval = app.add_subcommand("eval", "the thesis's metric tables");
  }
  auto eval_args = std::make_shared<MapArgs>();
  auto truth = std::make_shared<std::string>();
  auto* em = eval->add_subcommand("map", "score a saved map against the simulator's ground truth (true_cells.csv of eval.map)");
  eval_args->AddTo(em);
  em->add_option("--truth", *truth, "true_cells.csv written by an eval.map node of the same simulation")->required();
  auto anchor = std::make_shared<std::string>();
  em->add_option("--anchor", *anchor,
                 fmt::format("the map's anchor error, as eval.map wrote it (default: {} beside --truth, if there; "
                             "without one the offset search starts at zero)",
                             eval::kMapAnchorFileName));
  em->callback([run, eval_args, truth, anchor] {
    *run = [eval_args, truth, anchor] {
      const auto [file, m] = eval_args->Load();
      const auto t = eval::ReadTruthCsv(*truth);
      eval::MapMetricsOptions o;
      fs::path anchor_file = *anchor;
      if (anchor_file.empty() && fs::exists(fs::path(*truth).parent_path() / eval::kMapAnchorFileName))
        anchor_file = fs::path(*truth).parent_path() / eval::kMapAnchorFileName;
      if (!anchor_file.empty()) {
        o.prior_offset_mm = eval::ReadMapAnchorCsv(anchor_file);
        std::cout << fmt::format("map anchor from {}: ({:.2f}, {:.2f}) mm\n", anchor_file.string(), o.prior_offset_mm->x(),
                                 o.prior_offset_mm->y());
      } else {
        std::cout << "no map anchor file: the offset search starts at zero\n";
      }
      std::cout << eval::FormatMapMetrics(eval::EvaluateMap(m, t, o));
      return kExitOk;
    };
  });
}

}  // namespace combmap::cli
