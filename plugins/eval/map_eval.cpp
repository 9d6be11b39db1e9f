#include "map_eval.hpp"

#include <fmt/format.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <utility>

#include "combmap/cell_truth.hpp"
#include "combmap/map_io.hpp"
#include "combmap/season_time.hpp"

namespace combmap::eval_stages {

StageInfo MapEval::Info() {
  return {.name = "eval.map",
          .summary = "scores the map after every scan against the simulator's ground truth",
          .yaml_example = R"(- id: score_map
  stage: eval.map
  inputs: {tile: gantry/tile, map: map/map, forecast: map/forecast})",
          .inputs = {kTile, kMap, kForecast},
          .outputs = {},
          .scan_ordered = true};
}

MapEval::MapEval(const Options& options, const StageContext& context)
    : options_(options), context_(context), journal_(context) {}

void MapEval::Process(const Inputs& in, Outputs& out) {
  (void)out;
  if (const Tile* tile = in.Get(kTile)) AddTruth(*tile);
  const CombMap* map = in.Get(kMap);
  const CombMap* forecast = in.Get(kForecast);
  if (!map && !forecast) return;
  if (restored_through_) journal_.RemoveAfter(*std::exchange(restored_through_, std::nullopt));
  if (map) {
    ScoreMap(*map, forecast);
    SaveScan(*map, forecast);
    WriteScores();
    SetRunMetrics();
  } else {
    // A forecast without its map (the map input unconnected): kept until a map scores it.
    pending_forecasts_.emplace_back(rows_.empty() ? forecast->time_days : rows_.back().time_days, *forecast);
  }
}

void MapEval::AddTruth(const Tile& tile) {
  if (!tile.ground_truth)
    throw std::invalid_argument(fmt::format("{} has no ground truth: eval.map needs simulated tiles (gantry.sim)",
                                            tile.key().ToString()));
  // The map is anchored at the odometry of the first scan's first tile (docs/map.md).
  if (!first_tile_error_mm_) first_tile_error_mm_ = tile.camera_position_mm - tile.ground_truth->true_camera_position_mm;
  for (const CellTruth& c : tile.ground_truth->cells) {
    auto& t = truth_[c.cell_id];
    t.cell_id = c.cell_id;
    t.centre_mm = c.centre_mm;
    t.observation = c.observation();
    t.ever_visible = t.ever_visible || combmap::InView(c);
    t.ever_visible_open = t.ever_visible_open || combmap::OpenInView(c);
    last_scan_in_view_[c.cell_id] = tile.scan_id;
  }
}

// In memory only: a resume replays this for every saved scan.
void MapEval::ScoreMap(const CombMap& map, const CombMap* forecast) {
  last_map_scan_ = map.last_scan_id;
  rows_.push_back(eval::EvaluateMap(map, TruthNow(map.last_scan_id), MetricsOptions()));
  ScoreDueForecasts(map);
  if (forecast) pending_forecasts_.emplace_back(rows_.back().time_days, *forecast);
}

void MapEval::SaveScan(const CombMap& map, const CombMap* forecast) const {
  journal_.Write(map.last_scan_id, "truth.json", TruthJson());
  journal_.Write(map.last_scan_id, "map.cmap", MapFileBytes(map));
  if (forecast) journal_.Write(map.last_scan_id, "forecast.cmap", MapFileBytes(*forecast));
  journal_.MarkDone(map.last_scan_id);
}

void MapEval::WriteScores() const {
  std::ofstream csv(context_.output_dir / "map_metrics.csv");
  csv << eval::MapMetricsCsvHeader() << "\n";
  for (const auto& r : rows_) csv << eval::MapMetricsCsvLine(r, context_.season_epoch_unix_s) << "\n";
  eval::WritePredictedCellsCsv(context_.output_dir / "predicted_cells.csv", rows_);
  if (!forecasts_.empty()) WriteForecastMetrics();
}

void MapEval::SetRunMetrics() {
  auto* rec = context_.metrics;
  if (!rows_.empty()) {
    const auto& m = rows_.back();
    rec->Set("coverage", 100 * m.coverage(), "%", "cells ever in view (open or capped, not under a bee) that are in the map");
    rec->Set("open_coverage", 100 * m.open_coverage(), "%", "cells ever seen open that are in the map (the thesis's coverage)");
    rec->Set("capped_accuracy", 100 * m.capped_accuracy(), "%", "class accuracy of matched cells that are capped brood or honey now");
    for (int k = 0; k < kNumObservationClasses; ++k)
      if (const auto e = m.count_error(k))
        rec->Set(fmt::format("count_error.{}", kObservationClassNames[k]), 100 * *e, "%",
                 "|expected - true| / true count of the class in the latest scan's view");
    rec->Set("spurious", 100 * m.spurious_share(), "%", "map cells matching no true cell");
    rec->Set("median_error_mm", m.median_error_mm, "mm", "median position error of matched cells");
    rec->Set("p95_error_mm", m.p95_error_mm, "mm", "95th-percentile position error");
    rec->Set("recent_accuracy", 100 * m.recent_accuracy(), "%", "class accuracy of cells observed in the last 2 days");
    rec->Set("predicted_accuracy", 100 * m.predicted_accuracy(), "%", "class accuracy of cells not observed for longer");
  }
  if (!forecasts_.empty())
    rec->Set("forecast_accuracy", 100 * ForecastAccuracy(), "%",
             "class accuracy of the forecasts, scored at the scan that reached their time");
}

// Exact (doubles as JSON keep every bit), so that the replayed truth scores as the original did.
std::string MapEval::TruthJson() const {
  nlohmann::json j;
  j["first_tile_error_mm"] = first_tile_error_mm_ ? nlohmann::json::array({first_tile_error_mm_->x(), first_tile_error_mm_->y()})
                                                  : nlohmann::json(nullptr);
  auto& cells = j["cells"] = nlohmann::json::array();
  for (const auto& [id, t] : truth_)
    cells.push_back({id, t.centre_mm.x(), t.centre_mm.y(), static_cast<int>(t.observation), t.ever_visible,
                     last_scan_in_view_.at(id), t.ever_visible_open});
  return j.dump();
}

void MapEval::RestoreTruth(const std::string& text) {
  const auto j = nlohmann::json::parse(text);
  first_tile_error_mm_.reset();
  if (j.at("first_tile_error_mm").is_array())
    first_tile_error_mm_ = Eigen::Vector2d(j["first_tile_error_mm"][0].get<double>(), j["first_tile_error_mm"][1].get<double>());
  truth_.clear();
  last_scan_in_view_.clear();
  for (const auto& c : j.at("cells")) {
    const auto id = c.at(0).get<std::int64_t>();
    auto& t = truth_[id];
    t.cell_id = id;
    t.centre_mm = {c.at(1).get<double>(), c.at(2).get<double>()};
    t.observation = static_cast<ObservationClass>(c.at(3).get<int>());
    t.ever_visible = c.at(4).get<bool>();
    last_scan_in_view_[id] = c.at(5).get<std::int64_t>();
    // Saved before capped cells were cells: every visible cell had been open.
    t.ever_visible_open = c.size() > 6 ? c.at(6).get<bool>() : t.ever_visible;
  }
}

std::optional<std::int64_t> MapEval::CheckpointedScan() const {
  const auto scans = journal_.SavedScans();
  if (scans.empty()) return std::nullopt;
  return scans.back();
}

// Replays every saved scan up to `scan_id` in memory; nothing is written until the next scan.
void MapEval::RestoreCheckpoint(std::int64_t scan_id) {
  for (const std::int64_t scan : journal_.SavedScans()) {
    if (scan > scan_id) break;
    const std::string label = (journal_.dir() / fmt::format("scan_{:06d}", scan)).string();
    try {
      RestoreTruth(journal_.Read(scan, "truth.json").value());
      const CombMap map = ParseMapFile(journal_.Read(scan, "map.cmap").value(), label + ".map.cmap");
      const auto forecast_bytes = journal_.Read(scan, "forecast.cmap");
      const std::optional<CombMap> forecast =
          forecast_bytes ? std::optional<CombMap>(ParseMapFile(*forecast_bytes, label + ".forecast.cmap")) : std::nullopt;
      ScoreMap(map, forecast ? &*forecast : nullptr);
    } catch (const std::bad_optional_access&) {
      throw std::runtime_error(fmt::format("'{}': a part of the saved scan is missing", label));
    } catch (const nlohmann::json::exception& e) {
      throw std::runtime_error(fmt::format("'{}.truth.json' is malformed: {}", label, e.what()));
    }
  }
  restored_through_ = scan_id;
  SetRunMetrics();
}

eval::MapMetricsOptions MapEval::MetricsOptions() const {
  eval::MapMetricsOptions o;
  o.match_distance_mm = options_.match_distance_mm;
  o.recent_days = options_.recent_days;
  o.prior_offset_mm = first_tile_error_mm_;
  return o;
}

// A forecast is due at the first scan at most 0.6 days before its time: the filter predicts in
// whole days, and at two scans a day (starts jittered by an hour or so) a scan is that close.
void MapEval::ScoreDueForecasts(const CombMap& map) {
  constexpr double kEarlyDays = 0.6;
  const auto truth = TruthNow(map.last_scan_id);
  std::erase_if(pending_forecasts_, [&](const auto& made_and_forecast) {
    const auto& [made, forecast] = made_and_forecast;
    if (map.time_days + kEarlyDays < forecast.time_days) return false;
    forecasts_.push_back({made, forecast.time_days, map.time_days, eval::EvaluateMap(forecast, truth, MetricsOptions())});
    return true;
  });
}

double MapEval::ForecastAccuracy() const {
  std::int64_t cells = 0, correct = 0;
  for (const auto& f : forecasts_) cells += f.metrics.predicted_cells, correct += f.metrics.predicted_correct;
  return cells ? static_cast<double>(correct) / cells : 0.0;
}

void MapEval::WriteForecastMetrics() const {
  std::ofstream csv(context_.output_dir / "forecast_metrics.csv");
  csv << "made_days,target_days,scored_days,cells,correct,accuracy,made_utc,target_utc,scored_utc\n";
  const double epoch = context_.season_epoch_unix_s;
  for (const auto& f : forecasts_)
    csv << fmt::format("{:.4f},{:.4f},{:.4f},{},{},{:.4f},{},{},{}\n", f.made_days, f.target_days, f.scored_days,
                       f.metrics.predicted_cells, f.metrics.predicted_correct, f.metrics.predicted_accuracy(),
                       SeasonTimeUtc(f.made_days, epoch), SeasonTimeUtc(f.target_days, epoch), SeasonTimeUtc(f.scored_days, epoch));
}

std::vector<eval::TrueCellState> MapEval::TruthNow(std::int64_t scan_id) const {
  std::vector<eval::TrueCellState> out;
  out.reserve(truth_.size());
  for (const auto& [id, t] : truth_) {
    auto copy = t;
    copy.in_view_now = last_scan_in_view_.at(id) == scan_id;
    out.push_back(copy);
  }
  return out;
}

void MapEval::EndOfStream(Outputs& out) {
  (void)out;
  if (restored_through_) journal_.RemoveAfter(*std::exchange(restored_through_, std::nullopt));
  if (!rows_.empty()) WriteScores();  // a resume after the last scan has written nothing yet
  eval::WriteTruthCsv(context_.output_dir / "true_cells.csv", TruthNow(last_map_scan_));
  if (first_tile_error_mm_) eval::WriteMapAnchorCsv(context_.output_dir / eval::kMapAnchorFileName, *first_tile_error_mm_);
  if (rows_.empty()) return;
  std::ofstream txt(context_.output_dir / "map_metrics.txt");
  txt << eval::FormatMapMetrics(rows_.back());
  if (!forecasts_.empty())
    txt << fmt::format("  class accuracy, forecasts   {:>6.1f} %  ({} forecast maps, scored when the scans reached them)\n",
                       100 * ForecastAccuracy(), forecasts_.size());
}

}  // namespace combmap::eval_stages
