// Dataset export (docs/datasets.md): one pass over the requested scans renders every tile once
// and feeds each requested dataset; the files are written at the end of each scan or of the run.
// The datasets themselves are in dataset_*.cpp (dataset_export.hpp).

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>

#include "combmap/options_yaml.hpp"
#include "combmap/sim/datasets.hpp"
#include "dataset_export.hpp"
#include "internal.hpp"

namespace combmap::sim {

namespace fs = std::filesystem;
using nlohmann::json;

namespace exporting {

bool Detectable(const CellTruth& c, const DatasetOptions& o) {
  return o.detection_cells == "all" ? combmap::InView(c) : combmap::OpenInView(c);
}

double Round(double v, double step) {
  const double inv = std::round(1 / step);
  return std::round(v * inv) / inv;
}

json Vec(const Eigen::Vector2d& v, double step) { return json::array({Round(v.x(), step), Round(v.y(), step)}); }

std::string TileName(std::int64_t scan, int tile) { return fmt::format("s{:04d}_t{:03d}.png", scan, tile); }
std::string CropName(std::int64_t cell, std::int64_t scan, int tile) { return fmt::format("c{}_s{:04d}_t{:03d}.png", cell, scan, tile); }

void WritePng(const fs::path& path, const cv::Mat& image) {
  if (!cv::imwrite(path.string(), image)) throw std::runtime_error("cannot write " + path.string());
}

void WriteTileImage(const fs::path& path, const cv::Mat& image, fs::path* first_copy) {
  // Never write through an old link of an earlier export into the same folder.
  std::error_code ec;
  fs::remove(path, ec);
  if (!first_copy->empty()) {
    fs::create_hard_link(*first_copy, path, ec);
    if (!ec) return;
  }
  WritePng(path, image);
  *first_copy = path;
}

std::ofstream OpenOut(const fs::path& path) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error("cannot write " + path.string());
  return out;
}

void WriteJson(const fs::path& path, const json& j) {
  auto out = OpenOut(path);
  out << j.dump() << "\n";
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

void WriteReadme(const fs::path& dir, const std::string& title, const std::string& body, const DatasetCounts& counts,
                 const std::string& command, const YAML::Node& options) {
  std::set<std::string> keys;
  for (const auto& m : counts.per_split)
    for (const auto& [k, v] : m) keys.insert(k);
  std::ostringstream r;
  r << "# " << title << "\n\n" << body << "\n\n## Counts\n\n| | train | val | test | total |\n|---|---|---|---|---|\n";
  for (const auto& k : keys) {
    r << "| " << k;
    for (const auto& m : counts.per_split) r << " | " << (m.count(k) ? m.at(k) : 0);
    r << " | " << counts.Total(k) << " |\n";
  }
  YAML::Emitter e;
  e << options;
  r << "\n## How it was made\n\n```\n" << command << "\n```\n\nEffective options (also in `options.yaml`):\n\n```yaml\n"
    << e.c_str() << "\n```\n";
  auto out = OpenOut(dir / "README.md");
  out << r.str();
  auto y = OpenOut(dir / "options.yaml");
  y << e.c_str() << "\n";
}

json CellsJson(const TileGroundTruth& truth, const DatasetOptions& o) {
  json cells = json::array();
  for (const auto& c : truth.cells) {
    if (!Detectable(c, o)) continue;
    cells.push_back({{"cell_id", c.cell_id},
                     {"centre_px", Vec(c.centre_px, 1e-3)},
                     {"radius_px", Round(c.radius_px, 1e-3)},
                     {"class", c.visibility == CellVisibility::kFullyVisible ? "fully_visible" : "partially_occluded"}});
  }
  return cells;
}

GroupSplit::GroupSplit(std::vector<std::pair<std::uint64_t, double>> groups, const std::vector<double>& shares,
                       std::uint64_t seed)
    : shares_(shares), seed_(seed) {
  std::sort(groups.begin(), groups.end(), [&](const auto& a, const auto& b) {
    const auto ha = Hash(a.first), hb = Hash(b.first);
    return ha != hb ? ha < hb : a.first < b.first;
  });
  double total = 0;
  for (const auto& g : groups) total += g.second;
  double cum = 0;
  for (const auto& [key, w] : groups) {
    split_[key] = SplitOf((cum + w / 2) / std::max(total, 1e-12));
    cum += w;
  }
}

int GroupSplit::operator()(std::uint64_t key) const {
  if (auto it = split_.find(key); it != split_.end()) return it->second;
  return SplitOf(static_cast<double>(Hash(key) >> 11) * 0x1.0p-53);
}

std::uint64_t GroupSplit::Hash(std::uint64_t key) const { return detail::StreamSeed({seed_, key}); }
int GroupSplit::SplitOf(double u) const { return u < shares_[0] ? 0 : u < shares_[0] + shares_[1] ? 1 : 2; }

namespace {

std::uint64_t RegionKey(const Eigen::Vector2d& p, double region_mm, std::int64_t cell_id) {
  if (region_mm <= 0) return static_cast<std::uint64_t>(cell_id);
  const auto ix = static_cast<std::int64_t>(std::floor(p.x() / region_mm)) + (1 << 20);
  const auto iy = static_cast<std::int64_t>(std::floor(p.y() / region_mm)) + (1 << 20);
  return (static_cast<std::uint64_t>(ix) << 32) | static_cast<std::uint64_t>(iy);
}

// Never more than the cores oneTBB may use (it warns on each larger arena and uses those anyway).
int ThreadsOf(const DatasetOptions& d) {
  const int cores = tbb::info::default_concurrency();
  return d.threads > 0 ? std::min(d.threads, cores) : cores;
}

}  // namespace

ExportPlan::ExportPlan(const ExportOptions& o, const fs::path& root, std::string command_line)
    : options(o), dataset(o.dataset), sim(o.sim), command(std::move(command_line)), threads(ThreadsOf(o.dataset)),
      root_(root), arena_(threads) {
  seed = detail::StreamSeed({static_cast<std::uint64_t>(o.sim.seed), static_cast<std::uint64_t>(dataset.dataset_seed)});
  PlanScans();
  PlanSplits();
}

// Scans in the window, the other odometry profile's positions, tiles per scan.
void ExportPlan::PlanScans() {
  for (const auto& p : sim.PlanScans()) {
    if (p.side != dataset.side || p.time_days < dataset.first_day || p.time_days >= dataset.first_day + dataset.days) continue;
    if (dataset.max_scans > 0 && static_cast<int>(scans.size()) >= dataset.max_scans) break;
    scans.push_back(p);
  }
  // The odometry profiles only change the odometry: times, tiles and images stay the same
  // (separate random streams), so the other profile's positions can be taken from its plans.
  for (int k = 0; k < 2; ++k) {
    SimulatorOptions alt = options.sim;
    alt.odometry.odometry_profile = k == 0 ? "2023" : "fixed";
    for (auto& p : detail::MakePlans(alt))
      if (p.side == dataset.side) profile_plans[k][p.scan_id] = std::move(p);
  }
  grid = sim.Grid(dataset.side);
  n_tiles = static_cast<int>(grid.tiles.size());
  if (dataset.max_tiles_per_scan > 0) n_tiles = std::min(n_tiles, dataset.max_tiles_per_scan);
}

// Tiles and scans split with equal weights; comb regions weighted by the cells the exported
// tiles can see.
void ExportPlan::PlanSplits() {
  std::vector<std::pair<std::uint64_t, double>> tile_groups, scan_groups;
  for (int j = 0; j < n_tiles; ++j) tile_groups.push_back({static_cast<std::uint64_t>(j), 1.0});
  for (const auto& p : scans) scan_groups.push_back({static_cast<std::uint64_t>(p.scan_id), 1.0});
  const double half_w = 0.5 * options.sim.render.image_width_px * options.sim.render.scale_mm_per_px;
  const double half_h = 0.5 * options.sim.render.image_height_px * options.sim.render.scale_mm_per_px;
  std::set<int> seen;
  const Comb& comb = sim.comb(dataset.side);
  for (int j = 0; j < n_tiles; ++j) {
    const auto& c = grid.tiles[j].true_position_mm;
    for (int i : comb.CellsIn({c.x() - half_w, c.y() - half_h, c.x() + half_w, c.y() + half_h}, 0)) seen.insert(i);
  }
  std::map<std::uint64_t, double> region_weight;
  for (int i : seen) region_weight[RegionKey(comb.cells[i].centre_mm, dataset.split_region_mm, comb.cells[i].id)] += 1;
  split_tiles.emplace(tile_groups, dataset.split, detail::StreamSeed({seed, kTagSplitTiles}));
  split_scans.emplace(scan_groups, dataset.split, detail::StreamSeed({seed, kTagSplitScans}));
  split_regions.emplace(std::vector<std::pair<std::uint64_t, double>>(region_weight.begin(), region_weight.end()),
                        dataset.split, detail::StreamSeed({seed, kTagSplitRegions}));
}

int ExportPlan::CellSplit(const CellTruth& c) const {
  return (*split_regions)(RegionKey(c.centre_mm, dataset.split_region_mm, c.cell_id));
}

std::string ExportPlan::Made() const {
  std::string scan_list;
  for (const auto& p : scans) scan_list += fmt::format("{}{} (t = {:.3f} d)", scan_list.empty() ? "" : ", ", p.scan_id, p.time_days);
  const auto& render = options.sim.render;
  return fmt::format("Made by `combmap dataset export` from the hive simulator (docs/simulator.md, docs/datasets.md): side {}, "
                     "{} scan(s) {}; {} of the {} tiles of each scan ({} x {} px at {} mm/px), missing tiles skipped. "
                     "Splits train/val/test = {}/{}/{}, seeded by the simulator seed {} and dataset_seed {}.",
                     dataset.side, scans.size(), scan_list, n_tiles, grid.tiles.size(), render.image_width_px,
                     render.image_height_px, render.scale_mm_per_px, dataset.split[0], dataset.split[1], dataset.split[2],
                     options.sim.seed, dataset.dataset_seed);
}

namespace {

// The export: plan, one writer per requested kind, every scan rendered once and handed to each,
// then each writes its tables.
class Exporter {
 public:
  Exporter(const ExportOptions& o, const std::vector<DatasetKind>& kinds, const fs::path& out, std::string command)
      : start_(std::chrono::steady_clock::now()), plan_(o, out, std::move(command)) {
    const std::set<DatasetKind> wanted(kinds.begin(), kinds.end());
    for (DatasetKind kind : wanted) writers_.push_back(MakeWriter(kind, &summary_.counts[kind]));
  }

  ExportSummary Run() {
    for (auto& w : writers_) w->MakeDirectories();
    for (std::size_t i = 0; i < plan_.scans.size(); ++i) ExportScan(i);
    const YAML::Node options = DumpExportOptions(plan_.options);
    for (auto& w : writers_) w->Finish(options);
    summary_.scans = static_cast<int>(plan_.scans.size());
    summary_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    return summary_;
  }

 private:
  std::unique_ptr<DatasetWriter> MakeWriter(DatasetKind kind, DatasetCounts* counts) const {
    switch (kind) {
      case DatasetKind::kDetection: return MakeDetectionWriter(plan_, counts);
      case DatasetKind::kClassification: return MakeClassificationWriter(plan_, counts);
      case DatasetKind::kTriplets: return MakeTripletWriter(plan_, counts);
      case DatasetKind::kTilePairs: return MakeTilePairWriter(plan_, counts);
      case DatasetKind::kMapPairs: return MakeMapPairWriter(plan_, counts);
    }
    throw std::logic_error("unknown dataset kind");
  }

  // Renders the scan's tiles (missing ones skipped) in parallel, each writer storing the images
  // it keeps as they come, then gives the scan to every writer.
  void ExportScan(std::size_t si) {
    RenderedScan scan;
    scan.index = si;
    scan.plan = &plan_.scans[si];
    std::vector<int> tiles;
    for (int j = 0; j < plan_.n_tiles; ++j)
      if (!scan.plan->tiles[j].missing) tiles.push_back(j);
    scan.tiles.resize(tiles.size());
    plan_.ParallelFor(static_cast<int>(tiles.size()), [&](int k) {
      Tile& t = scan.tiles[k];
      t = plan_.sim.RenderTile(*scan.plan, tiles[k]);
      fs::path first_copy;
      for (const auto& w : writers_) w->WriteTile(si, t, &first_copy);
    });
    summary_.tiles_rendered += static_cast<std::int64_t>(tiles.size());
    for (auto& w : writers_) w->AddScan(scan);
  }

  std::chrono::steady_clock::time_point start_;  // the planning counts in the export's time
  ExportPlan plan_;
  std::vector<std::unique_ptr<DatasetWriter>> writers_;
  ExportSummary summary_;
};

}  // namespace
}  // namespace exporting

ExportSummary ExportDatasets(const ExportOptions& options, const std::vector<DatasetKind>& kinds, const fs::path& out_dir,
                             const std::string& command) {
  Diagnostics d;
  CheckExportOptions(options, &d);
  d.ThrowIfAny("invalid dataset export options");
  exporting::Exporter e(options, kinds, out_dir, command);
  return e.Run();
}

}  // namespace combmap::sim
