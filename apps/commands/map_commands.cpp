// `combmap map show|export` (any saved map M_k of a run) and `combmap eval map` (a saved map
// against the ground truth an eval.map node wrote).

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>

#include <yaml-cpp/yaml.h>

#include "cli_common.hpp"
#include "combmap/eval/map_metrics.hpp"
#include "combmap/map_io.hpp"
#include "combmap/season_time.hpp"
#include "commands/map_sqlite.hpp"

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

// The season's epoch a map's times count from: --epoch, else the `season_epoch` of the run's
// effective_pipeline.yaml beside the map's history directory, else the Unix epoch.
double SeasonEpochOf(const fs::path& map_path, const std::string& epoch_arg) {
  if (!epoch_arg.empty()) return ParseSeasonEpoch(epoch_arg);
  const fs::path dir = fs::is_directory(map_path) ? map_path : map_path.parent_path();
  const fs::path effective = fs::absolute(dir).parent_path() / "effective_pipeline.yaml";
  if (!fs::exists(effective)) return 0;
  try {
    const YAML::Node root = YAML::LoadFile(effective.string());
    return root["season_epoch"] ? ParseSeasonEpoch(root["season_epoch"].as<std::string>()) : 0;
  } catch (const std::exception& e) {
    throw std::runtime_error(fmt::format("{}: season_epoch: {}", effective.string(), e.what()));
  }
}

void ExportCsv(std::ostream& out, const CombMap& m, double epoch_unix_s) {
  out << "id,x_mm,y_mm,cov_xx_mm2,cov_xy_mm2,cov_yy_mm2,r_mm,class,confidence,entropy";
  for (const auto name : kObservationClassNames) out << ",p_" << name;
  out << ",last_observed_class,first_observed_days,first_observed_utc,last_seen_days,last_seen_utc,"
         "last_seen_scan,observations,detector_observations,views,confirmed\n";
  for (const Cell& c : m.cells) {
    const auto& cov = c.position_covariance_mm2;
    out << fmt::format("{},{:.4f},{:.4f},{:.6g},{:.6g},{:.6g},{:.4f},{},{:.4f},{:.4f}", c.id, c.position_mm.x(),
                       c.position_mm.y(), cov(0, 0), cov(0, 1), cov(1, 1), c.radius_mm, ToString(c.summary.predicted_class),
                       c.summary.confidence, c.summary.entropy_nats);
    for (const float p : c.class_probabilities) out << fmt::format(",{:.6g}", p);
    out << fmt::format(",{},{:.4f},{},{:.4f},{},{},{},{},{},{}\n", ToString(c.last_observed_class), c.first_observed_days,
                       SeasonTimeUtc(c.first_observed_days, epoch_unix_s), c.last_observed_days,
                       SeasonTimeUtc(c.last_observed_days, epoch_unix_s), c.last_seen_scan, c.observations,
                       c.detector_observations, c.views, int(c.confirmed));
  }
}

void ExportJson(std::ostream& out, const CombMap& m, double epoch_unix_s) {
  nlohmann::json j;
  j["side"] = m.side;
  j["time_days"] = m.time_days;
  j["time_utc"] = SeasonTimeUtc(m.time_days, epoch_unix_s);
  j["season_epoch_utc"] = FormatIsoUtc(epoch_unix_s);
  j["scans"] = m.scans;
  j["last_scan_id"] = m.last_scan_id;
  j["cells"] = nlohmann::json::array();
  for (const Cell& c : m.cells) {
    nlohmann::json probabilities;
    for (int k = 0; k < kNumObservationClasses; ++k) probabilities[std::string(kObservationClassNames[k])] = c.class_probabilities[k];
    const auto& cov = c.position_covariance_mm2;
    j["cells"].push_back({{"id", c.id},
                          {"x_mm", c.position_mm.x()},
                          {"y_mm", c.position_mm.y()},
                          {"covariance_mm2", {{cov(0, 0), cov(0, 1)}, {cov(1, 0), cov(1, 1)}}},
                          {"r_mm", c.radius_mm},
                          {"class", ToString(c.summary.predicted_class)},
                          {"confidence", c.summary.confidence},
                          {"entropy", c.summary.entropy_nats},
                          {"class_probabilities", probabilities},
                          {"last_observed_class", ToString(c.last_observed_class)},
                          {"first_observed_days", c.first_observed_days},
                          {"first_observed_utc", SeasonTimeUtc(c.first_observed_days, epoch_unix_s)},
                          {"last_seen_days", c.last_observed_days},
                          {"last_seen_utc", SeasonTimeUtc(c.last_observed_days, epoch_unix_s)},
                          {"last_seen_scan", c.last_seen_scan},
                          {"observations", c.observations},
                          {"detector_observations", c.detector_observations},
                          {"views", c.views},
                          {"confirmed", c.confirmed}});
  }
  j["edges"] = m.edges;
  out << j.dump(1) << "\n";
}

// The snapshots of a history directory up to `current` (by scans merged), oldest first; a
// single map file is its own history.
std::vector<MapSnapshotFile> HistoryUpTo(const fs::path& path, const MapSnapshotFile& current) {
  if (!fs::is_directory(path)) return {current};
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(path)) {
    const std::string name = e.path().filename().string();
    if (name.starts_with("scan_") && e.path().extension() == ".cmap") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  std::vector<MapSnapshotFile> history;
  for (const auto& f : files) {
    CombMap m = ReadMapFile(f);
    if (m.scans <= current.map.scans) history.push_back({f, std::move(m)});
  }
  return history;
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
  auto epoch = std::make_shared<std::string>();
  auto* exp = map->add_subcommand("export", "write a map's cells as CSV, JSON or SQLite (docs/map-data.md)");
  export_args->AddTo(exp);
  exp->add_option("--format", *format, "csv, json or sqlite (cells, observations per scan, beliefs, edges, scans)")
      ->check(CLI::IsMember({"csv", "json", "sqlite"}));
  exp->add_option("--out", *out_file, "output file (default: standard output; sqlite needs one)");
  AddSeasonEpochOption(exp, epoch.get(),
                      "the season's epoch, ISO-8601 UTC (default: season_epoch of the run's effective_pipeline.yaml, else "
                      "1970-01-01)");
  exp->callback([run, export_args, format, out_file, epoch] {
    if (*format == "sqlite" && out_file->empty()) throw CLI::ValidationError("--out", "--format sqlite needs --out FILE");
    *run = [export_args, format, out_file, epoch] {
      const auto [file, m] = export_args->Load();
      const double epoch_unix_s = SeasonEpochOf(export_args->path, *epoch);
      if (*format == "sqlite") {
        const MapSnapshotFile current{file, m};
        const auto history = HistoryUpTo(export_args->path, current);
        WriteMapSqlite(*out_file, history, current, epoch_unix_s);
        std::cerr << fmt::format("{} cells and {} scans of {} written to {}\n", m.cells.size(), history.size(),
                                 export_args->path, *out_file);
        return kExitOk;
      }
      std::ofstream f;
      if (!out_file->empty()) {
        f.open(*out_file);
        if (!f) throw std::runtime_error(fmt::format("cannot write '{}'", *out_file));
      }
      std::ostream& out = out_file->empty() ? std::cout : f;
      if (*format == "csv") ExportCsv(out, m, epoch_unix_s);
      else ExportJson(out, m, epoch_unix_s);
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
  auto spurious_csv = std::make_shared<std::string>();
  em->add_option("--spurious", *spurious_csv,
                 "write each spurious map cell (no true cell within the match distance) with its nearest true cell to this CSV");
  em->callback([run, eval_args, truth, anchor, spurious_csv] {
    *run = [eval_args, truth, anchor, spurious_csv] {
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
      const eval::MapMetrics metrics = eval::EvaluateMap(m, t, o);
      std::cout << eval::FormatMapMetrics(metrics);
      if (!spurious_csv->empty()) {
        eval::WriteSpuriousCellsCsv(*spurious_csv, metrics);
        std::cout << fmt::format("{} spurious cells written to {}\n", metrics.spurious.size(), *spurious_csv);
      }
      return kExitOk;
    };
  });
}

}  // namespace combmap::cli
