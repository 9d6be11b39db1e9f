// Dataset export (docs/datasets.md): one pass over the requested scans renders every tile once
// and feeds each requested dataset; the files are written at the end of each scan or of the run.

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <exception>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <thread>
#include <unordered_map>

#include "combmap/cell_truth.hpp"
#include "combmap/options_yaml.hpp"
#include "combmap/sim/datasets.hpp"
#include "combmap/sim/simulator.hpp"
#include "internal.hpp"

namespace combmap::sim {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr std::array<std::string_view, 9> kContentNames = {"empty",        "egg",          "worker_larva",
                                                           "drone_larva",  "worker_capped", "drone_capped",
                                                           "pollen",       "nectar",        "honey"};
constexpr std::array<std::string_view, 4> kVisibilityNames = {"fully_visible", "partially_occluded", "hidden_by_bee",
                                                              "capped"};  // the last no longer set (combmap/cell_truth.hpp)
std::string_view ContentName(TrueCellContent c) { return kContentNames[static_cast<int>(c)]; }
std::string_view VisibilityName(CellVisibility v) { return kVisibilityNames[static_cast<int>(v)]; }
// A cell a detector is asked to find: in view, and open unless capped cells count (detection_cells).
bool Detectable(const CellTruth& c, const DatasetOptions& o) { return o.detection_cells == "all" ? combmap::InView(c) : combmap::OpenInView(c); }

// Stream tags of the export's own random choices (mixed with both seeds).
enum : std::uint64_t { kTagSplitTiles = 101, kTagSplitRegions, kTagSplitScans, kTagTriplets };

// Rounds to a decimal step (1e-4 ...); dividing by the integer inverse gives the double nearest
// to the decimal, so the JSON shows short numbers.
double Round(double v, double step) {
  const double inv = std::round(1 / step);
  return std::round(v * inv) / inv;
}

// Runs body(i) for i in [0, n) on `threads` threads; rethrows the first exception.
template <class F>
void ParallelFor(int n, int threads, F&& body) {
  const int t = std::max(1, std::min(threads, n));
  std::atomic<int> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto work = [&] {
    for (int i; (i = next++) < n;) {
      try {
        body(i);
      } catch (...) {
        std::lock_guard lock(error_mutex);
        if (!error) error = std::current_exception();
        next = n;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int k = 1; k < t; ++k) pool.emplace_back(work);
  work();
  for (auto& th : pool) th.join();
  if (error) std::rethrow_exception(error);
}

void WritePng(const fs::path& path, const cv::Mat& image) {
  if (!cv::imwrite(path.string(), image)) throw std::runtime_error("cannot write " + path.string());
}

// Writes the full tile image at `path`, or hard-links it to a copy written before (the same tile
// in another dataset of this run), which keeps `--kind all` from storing full tiles three times.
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

// The square of side_px around centre_px, black outside the image, resized to out_px.
cv::Mat Crop(const cv::Mat& image, const Eigen::Vector2d& centre_px, double side_px, int out_px) {
  const int s = std::max(1, static_cast<int>(std::lround(side_px)));
  const int x0 = static_cast<int>(std::lround(centre_px.x() - s / 2.0)), y0 = static_cast<int>(std::lround(centre_px.y() - s / 2.0));
  cv::Mat patch(s, s, CV_8U, cv::Scalar(0));
  const cv::Rect src = cv::Rect(x0, y0, s, s) & cv::Rect(0, 0, image.cols, image.rows);
  if (src.area() > 0) image(src).copyTo(patch(cv::Rect(src.x - x0, src.y - y0, src.width, src.height)));
  cv::Mat out;
  cv::resize(patch, out, cv::Size(out_px, out_px), 0, 0, s > out_px ? cv::INTER_AREA : cv::INTER_LINEAR);
  return out;
}

// Grouped splits: groups are ordered by a seeded hash and cut where their cumulative weight
// crosses the split shares, so the shares hold by weight (cells, tiles, scans) and a group's split
// does not depend on which other groups exist beyond the cut positions.
class GroupSplit {
 public:
  GroupSplit(std::vector<std::pair<std::uint64_t, double>> groups, const std::vector<double>& shares, std::uint64_t seed)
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
  // Groups not known up front (a cell outside the precomputed views) get a split by hash alone.
  int operator()(std::uint64_t key) const {
    if (auto it = split_.find(key); it != split_.end()) return it->second;
    return SplitOf(static_cast<double>(Hash(key) >> 11) * 0x1.0p-53);
  }

 private:
  std::uint64_t Hash(std::uint64_t key) const { return detail::StreamSeed({seed_, key}); }
  int SplitOf(double u) const { return u < shares_[0] ? 0 : u < shares_[0] + shares_[1] ? 1 : 2; }
  std::vector<double> shares_;
  std::uint64_t seed_;
  std::unordered_map<std::uint64_t, int> split_;
};

std::uint64_t RegionKey(const Eigen::Vector2d& p, double region_mm, std::int64_t cell_id) {
  if (region_mm <= 0) return static_cast<std::uint64_t>(cell_id);
  const auto ix = static_cast<std::int64_t>(std::floor(p.x() / region_mm)) + (1 << 20);
  const auto iy = static_cast<std::int64_t>(std::floor(p.y() / region_mm)) + (1 << 20);
  return (static_cast<std::uint64_t>(ix) << 32) | static_cast<std::uint64_t>(iy);
}

std::string TileName(std::int64_t scan, int tile) { return fmt::format("s{:04d}_t{:03d}.png", scan, tile); }
std::string CropName(std::int64_t cell, std::int64_t scan, int tile) { return fmt::format("c{}_s{:04d}_t{:03d}.png", cell, scan, tile); }

json Vec(const Eigen::Vector2d& v, double step) { return json::array({Round(v.x(), step), Round(v.y(), step)}); }

// One crop of a cell (classification or triplet pool).
struct Observation {
  std::int64_t cell_id = 0;
  std::int64_t scan_id = 0;
  int tile_index = 0;
  double time_days = 0;
  CellTruth truth;
  int split = 0;
  std::string file;  // relative to the dataset folder
};

// A tile pair of one kind, with both odometry profiles' positions.
struct TilePair {
  std::string direction;  // horizontal, vertical, temporal
  const PlannedTile* a = nullptr;  // in the main plan
  const PlannedTile* b = nullptr;
  std::int64_t scan_a = 0, scan_b = 0;
  std::array<Eigen::Vector2d, 2> odom_a, odom_b;  // [0] 2023, [1] fixed
  std::shared_ptr<const TileGroundTruth> truth_a, truth_b;
  int split = 0;
};

struct Paths {
  fs::path root;
  fs::path Of(DatasetKind k) const { return root / std::string(ToString(k)); }
};

// README.md: what the dataset is, how it was made, the counts and the effective options.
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

class Exporter {
 public:
  Exporter(const ExportOptions& o, const std::vector<DatasetKind>& kinds, const fs::path& out, std::string command)
      : o_(o), d_(o.dataset), sim_(o.sim), paths_{out}, command_(std::move(command)) {
    for (auto k : kinds) want_.insert(k);
    seed_ = detail::StreamSeed({static_cast<std::uint64_t>(o.sim.seed), static_cast<std::uint64_t>(d_.dataset_seed)});
    threads_ = d_.threads > 0 ? d_.threads : std::max(1u, std::thread::hardware_concurrency());
  }

  ExportSummary Run() {
    const auto t0 = std::chrono::steady_clock::now();
    Plan();
    MakeDirectories();
    for (std::size_t i = 0; i < scans_.size(); ++i) DoScan(i);
    Finish();
    summary_.scans = static_cast<int>(scans_.size());
    summary_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return summary_;
  }

 private:
  bool Want(DatasetKind k) const { return want_.count(k) > 0; }

  // Scans in the window, tiles per scan, splits.
  void Plan() {
    const auto all = sim_.PlanScans();
    for (const auto& p : all) {
      if (p.side != d_.side || p.time_days < d_.first_day || p.time_days >= d_.first_day + d_.days) continue;
      if (d_.max_scans > 0 && static_cast<int>(scans_.size()) >= d_.max_scans) break;
      scans_.push_back(p);
    }
    // The odometry profiles only change the odometry: times, tiles and images stay the same
    // (separate random streams), so the other profile's positions can be taken from its plans.
    for (int k = 0; k < 2; ++k) {
      SimulatorOptions alt = o_.sim;
      alt.odometry.odometry_profile = k == 0 ? "2023" : "fixed";
      for (auto& p : detail::MakePlans(alt))
        if (p.side == d_.side) profile_plans_[k][p.scan_id] = std::move(p);
    }
    grid_ = sim_.Grid(d_.side);
    n_tiles_ = static_cast<int>(grid_.tiles.size());
    if (d_.max_tiles_per_scan > 0) n_tiles_ = std::min(n_tiles_, d_.max_tiles_per_scan);

    std::vector<std::pair<std::uint64_t, double>> tile_groups, scan_groups;
    for (int j = 0; j < n_tiles_; ++j) tile_groups.push_back({static_cast<std::uint64_t>(j), 1.0});
    for (const auto& p : scans_) scan_groups.push_back({static_cast<std::uint64_t>(p.scan_id), 1.0});
    // Regions weighted by the cells the exported tiles can see.
    const double half_w = 0.5 * o_.sim.render.image_width_px * o_.sim.render.scale_mm_per_px;
    const double half_h = 0.5 * o_.sim.render.image_height_px * o_.sim.render.scale_mm_per_px;
    std::set<int> seen;
    const Comb& comb = sim_.comb(d_.side);
    for (int j = 0; j < n_tiles_; ++j) {
      const auto& c = grid_.tiles[j].true_position_mm;
      for (int i : comb.CellsIn({c.x() - half_w, c.y() - half_h, c.x() + half_w, c.y() + half_h}, 0)) seen.insert(i);
    }
    std::map<std::uint64_t, double> region_weight;
    for (int i : seen) region_weight[RegionKey(comb.cells[i].centre_mm, d_.split_region_mm, comb.cells[i].id)] += 1;
    split_tiles_.emplace(tile_groups, d_.split, detail::StreamSeed({seed_, kTagSplitTiles}));
    split_scans_.emplace(scan_groups, d_.split, detail::StreamSeed({seed_, kTagSplitScans}));
    split_regions_.emplace(std::vector<std::pair<std::uint64_t, double>>(region_weight.begin(), region_weight.end()), d_.split,
                           detail::StreamSeed({seed_, kTagSplitRegions}));
  }

  int CellSplit(const CellTruth& c) const { return (*split_regions_)(RegionKey(c.centre_mm, d_.split_region_mm, c.cell_id)); }

  void MakeDirectories() {
    for (auto k : want_) fs::create_directories(paths_.Of(k));
    for (const auto& s : kSplitNames) {
      const std::string split(s);
      if (Want(DatasetKind::kDetection)) fs::create_directories(paths_.Of(DatasetKind::kDetection) / "images" / split);
      if (Want(DatasetKind::kClassification)) fs::create_directories(paths_.Of(DatasetKind::kClassification) / split / "crops");
      if (Want(DatasetKind::kTriplets)) fs::create_directories(paths_.Of(DatasetKind::kTriplets) / split / "crops");
    }
    if (Want(DatasetKind::kDetection)) fs::create_directories(paths_.Of(DatasetKind::kDetection) / "annotations");
    if (Want(DatasetKind::kTilePairs)) {
      fs::create_directories(paths_.Of(DatasetKind::kTilePairs) / "images");
      for (const char* set : {"IS1", "IS2", "IP1", "IP2"}) fs::create_directories(paths_.Of(DatasetKind::kTilePairs) / set);
    }
    if (Want(DatasetKind::kMapPairs)) fs::create_directories(paths_.Of(DatasetKind::kMapPairs) / "images");
    for (auto& c : coco_) {
      c = json{{"info", {{"description", "combmap_sim cell detection"}, {"version", "1"}}},
               {"licenses", json::array()},
               {"images", json::array()},
               {"annotations", json::array()},
               {"categories", json::array({{{"id", 1}, {"name", "fully_visible"}, {"supercategory", "cell"}},
                                           {{"id", 2}, {"name", "partially_occluded"}, {"supercategory", "cell"}}})}};
    }
  }

  // Which tiles of scan i the tile-pair and map-pair datasets need at full resolution.
  bool MapScan(std::size_t i) const { return static_cast<int>(i) >= d_.map_initial_scans; }

  void DoScan(std::size_t si) {
    const ScanPlan& plan = scans_[si];
    std::vector<int> tiles;
    for (int j = 0; j < n_tiles_; ++j)
      if (!plan.tiles[j].missing) tiles.push_back(j);
    const int n = static_cast<int>(tiles.size());
    std::vector<Tile> rendered(n);
    const bool pairs = Want(DatasetKind::kTilePairs), maps = Want(DatasetKind::kMapPairs) && MapScan(si);
    const bool det = Want(DatasetKind::kDetection);
    ParallelFor(n, threads_, [&](int k) {
      Tile& t = rendered[k];
      t = sim_.RenderTile(plan, tiles[k]);
      const std::string name = TileName(plan.scan_id, t.tile_index);
      fs::path first;
      if (det) {
        const fs::path p = paths_.Of(DatasetKind::kDetection) / "images" / std::string(kSplitNames[(*split_tiles_)(t.tile_index)]) / name;
        if (d_.detection_image_scale == 1) {
          WriteTileImage(p, t.image, &first);
        } else {
          cv::Mat small;
          cv::resize(t.image, small, ScaledSize(t.image), 0, 0, cv::INTER_AREA);
          WritePng(p, small);
        }
      }
      if (pairs) WriteTileImage(paths_.Of(DatasetKind::kTilePairs) / "images" / name, t.image, &first);
      if (maps) WriteTileImage(paths_.Of(DatasetKind::kMapPairs) / "images" / name, t.image, &first);
    });
    summary_.tiles_rendered += n;
    if (det) AddDetection(plan, rendered);
    if (pairs) AddTilePairs(si, rendered);
    if (maps) AddMapPairs(plan, rendered);
    if (Want(DatasetKind::kClassification)) AddCrops(plan, rendered, d_.views_per_scan, d_.classification_crop_mm, DatasetKind::kClassification, &class_obs_);
    if (Want(DatasetKind::kTriplets)) AddCrops(plan, rendered, 1, d_.triplet_crop_mm, DatasetKind::kTriplets, &triplet_obs_);
  }

  cv::Size ScaledSize(const cv::Mat& image) const {
    return {std::max(1, static_cast<int>(std::lround(image.cols * d_.detection_image_scale))),
            std::max(1, static_cast<int>(std::lround(image.rows * d_.detection_image_scale)))};
  }

  void AddDetection(const ScanPlan& plan, const std::vector<Tile>& tiles) {
    auto& counts = summary_.counts[DatasetKind::kDetection];
    for (const Tile& t : tiles) {
      const int split = (*split_tiles_)(t.tile_index);
      const cv::Size size = d_.detection_image_scale == 1 ? t.image.size() : ScaledSize(t.image);
      const double sx = static_cast<double>(size.width) / t.image.cols, sy = static_cast<double>(size.height) / t.image.rows;
      const std::int64_t image_id = ++image_ids_;
      const auto& truth = *t.ground_truth;
      coco_[split]["images"].push_back({{"id", image_id},
                                        {"file_name", fmt::format("images/{}/{}", kSplitNames[split], TileName(plan.scan_id, t.tile_index))},
                                        {"width", size.width},
                                        {"height", size.height},
                                        {"scan_id", plan.scan_id},
                                        {"side", plan.side},
                                        {"tile_index", t.tile_index},
                                        {"time_days", Round(t.time_days, 1e-6)},
                                        {"odometry_position_mm", Vec(t.camera_position_mm, 1e-4)},
                                        {"true_position_mm", Vec(truth.true_camera_position_mm, 1e-4)},
                                        {"scale_mm_per_px", t.scale_mm_per_px / sx}});
      ++counts.per_split[split]["images"];
      for (const auto& c : truth.cells) {
        if (!Detectable(c, d_)) continue;
        // Box = centre +- radius, clipped to the image (border cells are partially occluded).
        const double x0 = std::max(0.0, c.centre_px.x() - c.radius_px) * sx;
        const double y0 = std::max(0.0, c.centre_px.y() - c.radius_px) * sy;
        const double x1 = std::min<double>(t.image.cols, c.centre_px.x() + c.radius_px) * sx;
        const double y1 = std::min<double>(t.image.rows, c.centre_px.y() + c.radius_px) * sy;
        const double w = Round(x1 - x0, 1e-2), h = Round(y1 - y0, 1e-2);
        const int category = c.visibility == CellVisibility::kFullyVisible ? 1 : 2;
        coco_[split]["annotations"].push_back({{"id", ++annotation_ids_},
                                               {"image_id", image_id},
                                               {"category_id", category},
                                               {"bbox", json::array({Round(x0, 1e-2), Round(y0, 1e-2), w, h})},
                                               {"area", Round(w * h, 1e-2)},
                                               {"iscrowd", 0},
                                               {"cell_id", c.cell_id}});
        ++counts.per_split[split][category == 1 ? "fully_visible" : "partially_occluded"];
      }
    }
  }

  // Horizontal and vertical neighbours within the scan, and optionally the same tile in the
  // previous exported scan (where the per-scan odometry offsets do not cancel).
  void AddTilePairs(std::size_t si, const std::vector<Tile>& tiles) {
    const ScanPlan& plan = scans_[si];
    std::map<std::pair<int, int>, const Tile*> at;
    std::map<int, const Tile*> by_index;
    for (const Tile& t : tiles) {
      at[{t.grid_row, t.grid_col}] = &t;
      by_index[t.tile_index] = &t;
    }
    auto add = [&](const char* direction, std::int64_t scan_a, const PlannedTile& a, std::shared_ptr<const TileGroundTruth> ta,
                   const PlannedTile& b, std::shared_ptr<const TileGroundTruth> tb) {
      TilePair p;
      p.direction = direction;
      p.a = &a;
      p.b = &b;
      p.scan_a = scan_a;
      p.scan_b = plan.scan_id;
      for (int k = 0; k < 2; ++k) {
        p.odom_a[k] = profile_plans_[k].at(scan_a).tiles[a.tile_index].odometry_position_mm;
        p.odom_b[k] = profile_plans_[k].at(plan.scan_id).tiles[b.tile_index].odometry_position_mm;
      }
      p.truth_a = std::move(ta);
      p.truth_b = std::move(tb);
      p.split = (*split_scans_)(static_cast<std::uint64_t>(scan_a));
      pairs_.push_back(std::move(p));
    };
    for (const Tile& t : tiles) {
      const PlannedTile& a = plan.tiles[t.tile_index];
      for (const auto& [dr, dc, name] : {std::tuple{0, 1, "horizontal"}, std::tuple{1, 0, "vertical"}}) {
        auto it = at.find({t.grid_row + dr, t.grid_col + dc});
        if (it == at.end()) continue;
        add(name, plan.scan_id, a, t.ground_truth, plan.tiles[it->second->tile_index], it->second->ground_truth);
      }
    }
    if (d_.temporal_pairs && si > 0) {
      const ScanPlan& prev = scans_[si - 1];
      for (const auto& [j, truth] : previous_truth_) {
        auto it = by_index.find(j);
        if (it == by_index.end()) continue;
        add("temporal", prev.scan_id, prev.tiles[j], truth, plan.tiles[j], it->second->ground_truth);
      }
    }
    previous_truth_.clear();
    for (const Tile& t : tiles) previous_truth_[t.tile_index] = t.ground_truth;
  }

  void AddMapPairs(const ScanPlan& plan, const std::vector<Tile>& tiles) {
    for (const Tile& t : tiles) {
      MapPair m;
      m.scan = plan.scan_id;
      m.tile = &plan.tiles[t.tile_index];
      m.truth = t.ground_truth;
      m.split = (*split_scans_)(static_cast<std::uint64_t>(plan.scan_id));
      map_pairs_.push_back(std::move(m));
    }
  }

  // Crops of every cell not hidden by a bee, the most central views of each scan first.
  void AddCrops(const ScanPlan& plan, const std::vector<Tile>& tiles, int views, double crop_mm, DatasetKind kind,
                std::vector<Observation>* out) {
    struct View { int tile; const CellTruth* c; double off_centre; };
    std::map<std::int64_t, std::vector<View>> by_cell;
    for (int k = 0; k < static_cast<int>(tiles.size()); ++k) {
      const Tile& t = tiles[k];
      for (const auto& c : t.ground_truth->cells) {
        if (c.visibility == CellVisibility::kHiddenByBee) continue;
        const double off = std::max(std::abs(c.centre_px.x() / t.image.cols - 0.5), std::abs(c.centre_px.y() / t.image.rows - 0.5));
        by_cell[c.cell_id].push_back({k, &c, off});
      }
    }
    const std::size_t first = out->size();
    for (auto& [id, list] : by_cell) {
      std::sort(list.begin(), list.end(), [&](const View& a, const View& b) {
        return a.off_centre != b.off_centre ? a.off_centre < b.off_centre : tiles[a.tile].tile_index < tiles[b.tile].tile_index;
      });
      if (views > 0 && static_cast<int>(list.size()) > views) list.resize(views);
      for (const View& v : list) {
        Observation ob;
        ob.cell_id = id;
        ob.scan_id = plan.scan_id;
        ob.tile_index = tiles[v.tile].tile_index;
        ob.time_days = tiles[v.tile].time_days;
        ob.truth = *v.c;
        ob.split = CellSplit(*v.c);
        ob.file = fmt::format("{}/crops/{}", kSplitNames[ob.split], CropName(id, plan.scan_id, ob.tile_index));
        out->push_back(std::move(ob));
      }
    }
    std::map<int, int> tile_slot;
    for (int k = 0; k < static_cast<int>(tiles.size()); ++k) tile_slot[tiles[k].tile_index] = k;
    const fs::path dir = paths_.Of(kind);
    ParallelFor(static_cast<int>(out->size() - first), threads_, [&](int i) {
      const Observation& ob = (*out)[first + i];
      const Tile& t = tiles[tile_slot.at(ob.tile_index)];
      WritePng(dir / ob.file, Crop(t.image, ob.truth.centre_px, crop_mm / t.scale_mm_per_px, d_.crop_output_px));
    });
  }

  void Finish() {
    const YAML::Node options = DumpExportOptions(o_);
    if (Want(DatasetKind::kDetection)) FinishDetection(options);
    if (Want(DatasetKind::kClassification)) FinishClassification(options);
    if (Want(DatasetKind::kTriplets)) FinishTriplets(options);
    if (Want(DatasetKind::kTilePairs)) FinishTilePairs(options);
    if (Want(DatasetKind::kMapPairs)) FinishMapPairs(options);
  }

  std::string ScanList() const {
    std::string s;
    for (const auto& p : scans_) s += fmt::format("{}{} (t = {:.3f} d)", s.empty() ? "" : ", ", p.scan_id, p.time_days);
    return s;
  }

  std::string Made() const {
    return fmt::format("Made by `combmap dataset export` from the hive simulator (docs/simulator.md, docs/datasets.md): side {}, "
                       "{} scan(s) {}; {} of the {} tiles of each scan ({} x {} px at {} mm/px), missing tiles skipped. "
                       "Splits train/val/test = {}/{}/{}, seeded by the simulator seed {} and dataset_seed {}.",
                       d_.side, scans_.size(), ScanList(), n_tiles_, grid_.tiles.size(), o_.sim.render.image_width_px,
                       o_.sim.render.image_height_px, o_.sim.render.scale_mm_per_px, d_.split[0], d_.split[1], d_.split[2],
                       o_.sim.seed, d_.dataset_seed);
  }

  void FinishDetection(const YAML::Node& options) {
    const fs::path dir = paths_.Of(DatasetKind::kDetection);
    for (int s = 0; s < 3; ++s) WriteJson(dir / "annotations" / fmt::format("{}.json", kSplitNames[s]), coco_[s]);
    WriteReadme(dir, "Cell detection (COCO)",
                "Tile images (`images/<split>/s<scan>_t<tile>.png`, 8-bit grey, resized by `detection_image_scale`) with COCO "
                "annotations per split (`annotations/<split>.json`). " +
                    std::string(d_.detection_cells == "all"
                                    ? "Every cell in view is annotated, open or capped (`detection_cells: all`, issue 14)"
                                    : "Only open cells are annotated (`detection_cells: open`, docs/method.md §4.1)") +
                    ": category 1 `fully_visible`, 2 `partially_occluded` (a bee covers part of the opening or capping, or the "
                    "image border cuts it); cells whose centre is under a bee are not. `bbox` = [x, y, w, h] px of centre +- radius, clipped to "
                "the image; `file_name` is relative to this folder. Images carry scan_id, tile_index, time_days, odometry and "
                "true positions; annotations carry cell_id.\n\nSplit by tile index: every scan of a grid position is in one "
                "split, so the same view of the comb (on another day) never crosses splits. Neighbouring tiles overlap by "
                "`tile_overlap`, so overlap regions can still be seen from two splits.\n\n" + Made(),
                summary_.counts[DatasetKind::kDetection], command_, options);
  }

  void FinishClassification(const YAML::Node& options) {
    const fs::path dir = paths_.Of(DatasetKind::kClassification);
    auto& counts = summary_.counts[DatasetKind::kClassification];
    std::sort(class_obs_.begin(), class_obs_.end(), [](const Observation& a, const Observation& b) {
      return std::tie(a.cell_id, a.time_days, a.tile_index) < std::tie(b.cell_id, b.time_days, b.tile_index);
    });
    std::array<std::ofstream, 3> csv;
    std::array<std::set<std::int64_t>, 3> sequences;
    for (int s = 0; s < 3; ++s) {
      csv[s] = OpenOut(dir / std::string(kSplitNames[s]) / "labels.csv");
      csv[s] << "file,cell_id,sequence_id,scan,tile_index,time_days,class,content,day_in_stage,visibility,drone_cell\n";
    }
    for (const auto& ob : class_obs_) {
      const auto& c = ob.truth;
      const std::string cls(ToString(c.observation()));
      csv[ob.split] << fmt::format("{},{},{},{},{},{:.6f},{},{},{},{},{}\n", ob.file, ob.cell_id,
                                   static_cast<std::int64_t>(d_.side) * 1000000000 + ob.cell_id, ob.scan_id, ob.tile_index,
                                   ob.time_days, cls, ContentName(c.content), c.day_in_stage, VisibilityName(c.visibility),
                                   c.drone_cell ? 1 : 0);
      ++counts.per_split[ob.split][cls];
      ++counts.per_split[ob.split]["crops"];
      sequences[ob.split].insert(ob.cell_id);
    }
    for (int s = 0; s < 3; ++s) counts.per_split[s]["sequences (cells)"] = static_cast<std::int64_t>(sequences[s].size());
    WriteReadme(dir, "Cell content classification crops",
                fmt::format("{0} x {0} px grey crops (`<split>/crops/c<cell>_s<scan>_t<tile>.png`) of {1} mm around the true "
                            "cell centre, black outside the tile, of every cell not hidden by a bee: fully visible, partially "
                            "occluded and capped (capped brood, honey). Per scan {2} of a cell, the most central first. Labels "
                            "per split in `<split>/labels.csv`: file (relative to this folder), cell_id, sequence_id (= side * "
                            "1e9 + cell_id), scan, tile_index, time_days, class (observation class, docs/method.md §4.6), content (true "
                            "content), day_in_stage, visibility, drone_cell. Rows are grouped as one sequence per cell, sorted "
                            "by time.\n\nSplit by comb region: square regions of `split_region_mm` = {3} mm (0 = by cell) are "
                            "assigned to splits, weighted by their cells; a cell never appears in two splits, and neighbours "
                            "seen in a crop's margin mostly share its split.\n\n{4}",
                            d_.crop_output_px, d_.classification_crop_mm,
                            d_.views_per_scan == 0 ? std::string("every view") : fmt::format("{} view(s)", d_.views_per_scan),
                            d_.split_region_mm, Made()),
                counts, command_, options);
  }

  void FinishTriplets(const YAML::Node& options) {
    const fs::path dir = paths_.Of(DatasetKind::kTriplets);
    auto& counts = summary_.counts[DatasetKind::kTriplets];
    const Comb& comb = sim_.comb(d_.side);
    for (int s = 0; s < 3; ++s) {
      // Observations of this split: per cell sorted by scan, and per scan the cells seen.
      std::map<std::int64_t, std::vector<const Observation*>> by_cell;
      std::map<std::int64_t, std::vector<std::int64_t>> cells_of_scan;
      for (const auto& ob : triplet_obs_) {
        if (ob.split != s) continue;
        by_cell[ob.cell_id].push_back(&ob);
        cells_of_scan[ob.scan_id].push_back(ob.cell_id);
      }
      for (auto& [id, v] : by_cell) std::sort(v.begin(), v.end(), [](auto* a, auto* b) { return a->scan_id < b->scan_id; });
      for (auto& [scan, v] : cells_of_scan) std::sort(v.begin(), v.end());
      auto at_scan = [&](std::int64_t cell, std::int64_t scan) -> const Observation* {
        const auto& v = by_cell.at(cell);
        auto it = std::find_if(v.begin(), v.end(), [&](auto* o) { return o->scan_id == scan; });
        return it == v.end() ? nullptr : *it;
      };
      auto closest_in_time = [&](std::int64_t cell, double t) {
        const auto& v = by_cell.at(cell);
        return *std::min_element(v.begin(), v.end(), [&](auto* a, auto* b) { return std::abs(a->time_days - t) < std::abs(b->time_days - t); });
      };
      detail::Rng rng(detail::StreamSeed({seed_, kTagTriplets, static_cast<std::uint64_t>(s)}));
      auto csv = OpenOut(dir / std::string(kSplitNames[s]) / "triplets.csv");
      csv << "triplet_id,anchor,positive,negative,anchor_cell_id,negative_cell_id,anchor_scan,positive_scan,negative_scan,"
             "anchor_time_days,positive_time_days,negative_time_days,hard_negative,negative_distance_mm\n";
      std::int64_t t = 0;
      for (const auto& [id, obs] : by_cell) {
        const int m = static_cast<int>(obs.size());
        if (m < 2) continue;
        const int ci = comb.IndexOf(id);
        const Cell& cell = comb.cells[ci];
        // Lattice neighbours (docs/method.md §3: closer than 1.5 cell diameters) in this split.
        const double spacing = cell.drone ? o_.sim.comb.drone_cell_spacing_mm : o_.sim.comb.cell_spacing_mm;
        const double reach = 1.5 * spacing;
        std::vector<std::int64_t> neighbours;
        for (int j : comb.CellsIn({cell.centre_mm.x() - reach, cell.centre_mm.y() - reach, cell.centre_mm.x() + reach,
                                   cell.centre_mm.y() + reach}, 0)) {
          const Cell& nb = comb.cells[j];
          if (nb.id != id && (nb.centre_mm - cell.centre_mm).norm() < reach && by_cell.count(nb.id)) neighbours.push_back(nb.id);
        }
        for (const auto& [ia, ip] : AnchorPositivePairs(m, rng)) {
          const Observation* a = obs[ia];
          const Observation* p = obs[ip];
          // Exactly hard_negative_share of the triplets ask for a neighbour, spread evenly.
          bool hard = std::floor((t + 1) * d_.hard_negative_share) > std::floor(t * d_.hard_negative_share);
          const Observation* n = nullptr;
          if (hard && !neighbours.empty()) {
            // Prefer the neighbour as seen in the positive's scan: same bees and light, only the cell differs.
            std::vector<const Observation*> same_scan;
            for (auto nb : neighbours)
              if (auto* o = at_scan(nb, p->scan_id)) same_scan.push_back(o);
            if (!same_scan.empty()) n = same_scan[rng.UniformInt(static_cast<int>(same_scan.size()))];
            else n = closest_in_time(neighbours[rng.UniformInt(static_cast<int>(neighbours.size()))], p->time_days);
          }
          if (!n) {
            hard = false;
            const auto& pool = cells_of_scan[p->scan_id];
            for (int tries = 0; tries < 16 && !n; ++tries) {
              const auto other = pool[rng.UniformInt(static_cast<int>(pool.size()))];
              if (other == id || std::find(neighbours.begin(), neighbours.end(), other) != neighbours.end()) continue;
              n = at_scan(other, p->scan_id);
            }
          }
          if (!n) continue;  // the split holds no other cell in that scan
          csv << fmt::format("{},{},{},{},{},{},{},{},{},{:.6f},{:.6f},{:.6f},{},{:.4f}\n", t, a->file, p->file, n->file, id,
                             n->cell_id, a->scan_id, p->scan_id, n->scan_id, a->time_days, p->time_days, n->time_days, hard ? 1 : 0,
                             (n->truth.centre_mm - a->truth.centre_mm).norm());
          ++t;
          ++counts.per_split[s]["triplets"];
          ++counts.per_split[s][hard ? "hard negatives" : "other negatives"];
        }
      }
      counts.per_split[s]["crops"] = 0;
      for (const auto& [id, v] : by_cell) counts.per_split[s]["crops"] += static_cast<std::int64_t>(v.size());
      counts.per_split[s]["cells"] = static_cast<std::int64_t>(by_cell.size());
    }
    WriteReadme(dir, "Descriptor triplets",
                fmt::format("Triplets for the cell descriptor (docs/method.md §4.3): anchor and positive are the same cell at two "
                            "different scans, the negative another cell. {0} x {0} px crops of {1} mm (the cell with its "
                            "neighbourhood) around the true centre, black outside the tile, one per cell and scan (the most "
                            "central view), of every cell not hidden by a bee, in `<split>/crops/`. `<split>/triplets.csv`: "
                            "triplet_id, anchor, positive, negative (files relative to this folder), anchor_cell_id, "
                            "negative_cell_id, the three scans and times, hard_negative, negative_distance_mm. Up to {2} "
                            "triplets per anchor cell; a share {3} of them ask for a hard negative, a lattice neighbour (closer "
                            "than 1.5 cell spacings) seen in the positive's scan where possible; when a cell has no neighbour "
                            "in its split the negative is a random cell of the positive's scan (hard_negative 0).\n\nSplit by "
                            "comb region like the classification crops (`split_region_mm` = {4} mm): anchor, positive and "
                            "negative always come from the same split.\n\n{5}",
                            d_.crop_output_px, d_.triplet_crop_mm, d_.triplets_per_cell, d_.hard_negative_share,
                            d_.split_region_mm, Made()),
                counts, command_, options);
  }

  // Distinct (anchor, positive) index pairs of a cell seen m >= 2 times.
  std::vector<std::pair<int, int>> AnchorPositivePairs(int m, detail::Rng& rng) const {
    const int want = d_.triplets_per_cell;
    std::vector<std::pair<int, int>> out;
    if (m * (m - 1) <= 4 * want) {
      for (int a = 0; a < m; ++a)
        for (int p = 0; p < m; ++p)
          if (a != p) out.push_back({a, p});
      for (int i = static_cast<int>(out.size()) - 1; i > 0; --i) std::swap(out[i], out[rng.UniformInt(i + 1)]);
      if (static_cast<int>(out.size()) > want) out.resize(want);
      return out;
    }
    std::set<std::pair<int, int>> used;
    while (static_cast<int>(out.size()) < want) {
      const int a = rng.UniformInt(m);
      const int p = (a + 1 + rng.UniformInt(m - 1)) % m;
      if (used.insert({a, p}).second) out.push_back({a, p});
    }
    return out;
  }

  void FinishTilePairs(const YAML::Node& options) {
    const fs::path dir = paths_.Of(DatasetKind::kTilePairs);
    auto& counts = summary_.counts[DatasetKind::kTilePairs];
    const double scale = o_.sim.render.scale_mm_per_px;
    std::array<std::array<std::ofstream, 3>, 2> csv;
    // IP files are streamed pair by pair: with full tiles they hold millions of cells.
    std::array<std::array<std::ofstream, 3>, 2> ip;
    std::array<std::array<bool, 3>, 2> ip_first{};
    const std::array<const char*, 2> is_names = {"IS1", "IS2"}, ip_names = {"IP1", "IP2"}, profiles = {"2023", "fixed"};
    const std::array<double, 2> o_dev = {d_.ip1_o_dev_mm, d_.ip2_o_dev_mm};
    for (int k = 0; k < 2; ++k)
      for (int s = 0; s < 3; ++s) {
        csv[k][s] = OpenOut(dir / is_names[k] / fmt::format("{}.csv", kSplitNames[s]));
        csv[k][s] << "pair_id,direction,scan_a,scan_b,side,time_a_days,time_b_days,tile_a,tile_b,image_a,image_b,"
                     "odometry_a_x_mm,odometry_a_y_mm,odometry_b_x_mm,odometry_b_y_mm,true_a_x_mm,true_a_y_mm,true_b_x_mm,"
                     "true_b_y_mm,true_translation_x_mm,true_translation_y_mm,true_translation_x_px,true_translation_y_px,"
                     "odometry_translation_x_mm,odometry_translation_y_mm,odometry_error_mm,scale_mm_per_px\n";
        ip[k][s] = OpenOut(dir / ip_names[k] / fmt::format("{}.json", kSplitNames[s]));
        const std::string head = json{{"set", ip_names[k]}, {"odometry_profile", profiles[k]}, {"o_dev_mm", o_dev[k]}}.dump();
        ip[k][s] << head.substr(0, head.size() - 1) << ",\"pairs\":[";
        ip_first[k][s] = true;
      }
    std::array<std::array<std::vector<double>, 3>, 2> errors;
    for (std::size_t i = 0; i < pairs_.size(); ++i) {
      const TilePair& p = pairs_[i];
      const Eigen::Vector2d true_t = p.b->true_position_mm - p.a->true_position_mm;
      const std::string image_a = "images/" + TileName(p.scan_a, p.a->tile_index), image_b = "images/" + TileName(p.scan_b, p.b->tile_index);
      for (int k = 0; k < 2; ++k) {
        const Eigen::Vector2d odom_t = p.odom_b[k] - p.odom_a[k];
        const double err = (odom_t - true_t).norm();
        errors[k][p.split].push_back(err);
        csv[k][p.split] << fmt::format(
            "{},{},{},{},{},{:.6f},{:.6f},{},{},{},{},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.3f},"
            "{:.3f},{:.4f},{:.4f},{:.4f},{}\n",
            i, p.direction, p.scan_a, p.scan_b, d_.side, p.a->time_days, p.b->time_days, p.a->tile_index, p.b->tile_index, image_a,
            image_b, p.odom_a[k].x(), p.odom_a[k].y(), p.odom_b[k].x(), p.odom_b[k].y(), p.a->true_position_mm.x(),
            p.a->true_position_mm.y(), p.b->true_position_mm.x(), p.b->true_position_mm.y(), true_t.x(), true_t.y(),
            true_t.x() / scale, true_t.y() / scale, odom_t.x(), odom_t.y(), err, scale);
        // The ids detectable in both tiles: a correspondence is correct when it joins the same id.
        std::set<std::int64_t> ids_a, shared;
        for (const auto& c : p.truth_a->cells)
          if (Detectable(c, d_)) ids_a.insert(c.cell_id);
        for (const auto& c : p.truth_b->cells)
          if (Detectable(c, d_) && ids_a.count(c.cell_id)) shared.insert(c.cell_id);
        ip[k][p.split] << (ip_first[k][p.split] ? "" : ",");
        ip_first[k][p.split] = false;
        ip[k][p.split] << json{{"pair_id", i},
                                           {"direction", p.direction},
                                           {"image_a", image_a},
                                           {"image_b", image_b},
                                           {"scale_mm_per_px", scale},
                                           {"odometry_a_mm", Vec(p.odom_a[k], 1e-4)},
                                           {"odometry_b_mm", Vec(p.odom_b[k], 1e-4)},
                                           {"true_a_mm", Vec(p.a->true_position_mm, 1e-4)},
                                           {"true_b_mm", Vec(p.b->true_position_mm, 1e-4)},
                                           {"true_translation_px", Vec(true_t / scale, 1e-3)},
                                           {"odometry_error_mm", Round(err, 1e-4)},
                                           {"within_o_dev", err <= o_dev[k]},
                                           {"cells_a", CellsJson(*p.truth_a, d_)},
                                           {"cells_b", CellsJson(*p.truth_b, d_)},
                                           {"shared_cell_ids", shared}}.dump();
        if (k == 0) ++counts.per_split[p.split][p.direction];
        auto& within = counts.per_split[p.split][fmt::format("{} within O_dev {} mm", ip_names[k], o_dev[k])];
        if (err <= o_dev[k]) ++within;
      }
    }
    for (int k = 0; k < 2; ++k)
      for (int s = 0; s < 3; ++s) {
        ip[k][s] << "]}\n";
        if (!ip[k][s]) throw std::runtime_error(fmt::format("cannot write {}/{}/{}.json", dir.string(), ip_names[k], kSplitNames[s]));
      }
    std::string stats;
    for (int k = 0; k < 2; ++k) {
      std::vector<double> all;
      for (const auto& e : errors[k]) all.insert(all.end(), e.begin(), e.end());
      std::sort(all.begin(), all.end());
      if (all.empty()) continue;
      double mean = 0;
      for (double e : all) mean += e;
      mean /= static_cast<double>(all.size());
      stats += fmt::format("\n- {} ({} odometry): |odometry translation - true translation| mean {:.3f} mm, 97.5 % under {:.3f} mm, "
                           "max {:.3f} mm.",
                           is_names[k], profiles[k], mean, all[std::min(all.size() - 1, static_cast<std::size_t>(0.975 * (all.size() - 1) + 0.5))],
                           all.back());
    }
    WriteReadme(dir, "Tile pairs (IS1/IS2, IP1/IP2)",
                "Pairs of tiles of one scan that are horizontal or vertical grid neighbours, plus (`temporal_pairs`) each tile "
                "with the same tile of the previous exported scan. Images once in `images/s<scan>_t<tile>.png`. The same pairs "
                "are written under both odometry profiles: `IS1/<split>.csv` with the \"2023\" (bad) odometry, `IS2/<split>.csv` "
                "with the \"fixed\" one; images and true positions are identical, only the odometry differs. Columns: "
                "pair_id, direction, scans, times, tiles, images (relative to this folder), odometry and true camera positions "
                "of a and b (mm), the true translation b - a (mm and px: a point at pixel u in a is at u - t_px in b), the "
                "odometry translation, odometry_error_mm = |odometry translation - true translation|, scale.\n\n`IP1/<split>.json` "
                "(2023 odometry, O_dev = `ip1_o_dev_mm`) and `IP2/<split>.json` (fixed, `ip2_o_dev_mm`) hold the same pairs with "
                "the detections' ground truth: cells_a / cells_b (cell_id, centre_px, radius_px, detection class; open cells "
                "only), shared_cell_ids (a correspondence is correct when it joins the same id) and within_o_dev.\n\nWithin one "
                "scan the per-scan odometry offset cancels, so neighbour pairs differ between the profiles by the per-tile "
                "noise (0.6 mm per axis for \"2023\", 0.1 mm for \"fixed\", as in the thesis's IS1 and IS2); the temporal pairs "
                "also carry the difference of two scans' offsets." + stats + "\n\nSplit by scan (a pair goes with its first scan), "
                "so each scan's odometry offset belongs to one split.\n\n" + Made(),
                counts, command_, options);
  }

  struct MapPair {
    std::int64_t scan = 0;
    const PlannedTile* tile = nullptr;
    std::shared_ptr<const TileGroundTruth> truth;
    int split = 0;
  };

  void FinishMapPairs(const YAML::Node& options) {
    const fs::path dir = paths_.Of(DatasetKind::kMapPairs);
    auto& counts = summary_.counts[DatasetKind::kMapPairs];
    const Comb& comb = sim_.comb(d_.side);
    {
      auto map = OpenOut(dir / "map.csv");
      map << "cell_id,centre_x_mm,centre_y_mm,radius_mm,drone_cell,comb\n";
      for (const Cell& c : comb.cells)
        map << fmt::format("{},{:.4f},{:.4f},{:.4f},{},{}\n", c.id, c.centre_mm.x(), c.centre_mm.y(), c.radius_mm, c.drone ? 1 : 0, c.comb_index);
    }
    std::array<std::ofstream, 3> csv;
    std::array<json, 3> js;
    for (int s = 0; s < 3; ++s) {
      csv[s] = OpenOut(dir / fmt::format("{}.csv", kSplitNames[s]));
      csv[s] << "pair_id,image,scan,side,time_days,tile_index,odometry_x_mm,odometry_y_mm,true_x_mm,true_y_mm,odometry_error_mm,"
                "scale_mm_per_px,visible_cells,visible_cell_ids\n";
      js[s] = {{"map", "map.csv"}, {"pairs", json::array()}};
    }
    const double scale = o_.sim.render.scale_mm_per_px;
    for (std::size_t i = 0; i < map_pairs_.size(); ++i) {
      const MapPair& m = map_pairs_[i];
      std::string ids;
      int n = 0;
      for (const auto& c : m.truth->cells) {
        if (!Detectable(c, d_)) continue;
        ids += fmt::format("{}{}", n++ ? " " : "", c.cell_id);
      }
      const std::string image = "images/" + TileName(m.scan, m.tile->tile_index);
      const double err = (m.tile->odometry_position_mm - m.tile->true_position_mm).norm();
      csv[m.split] << fmt::format("{},{},{},{},{:.6f},{},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{},{},{}\n", i, image, m.scan, d_.side,
                                  m.tile->time_days, m.tile->tile_index, m.tile->odometry_position_mm.x(),
                                  m.tile->odometry_position_mm.y(), m.tile->true_position_mm.x(), m.tile->true_position_mm.y(), err,
                                  scale, n, ids);
      js[m.split]["pairs"].push_back({{"pair_id", i},
                                      {"image", image},
                                      {"scan", m.scan},
                                      {"tile_index", m.tile->tile_index},
                                      {"odometry_mm", Vec(m.tile->odometry_position_mm, 1e-4)},
                                      {"true_mm", Vec(m.tile->true_position_mm, 1e-4)},
                                      {"scale_mm_per_px", scale},
                                      {"cells", CellsJson(*m.truth, d_)}});
      ++counts.per_split[m.split]["pairs"];
      counts.per_split[m.split]["visible cells"] += n;
    }
    for (int s = 0; s < 3; ++s) WriteJson(dir / fmt::format("{}.json", kSplitNames[s]), js[s]);
    const std::string none = map_pairs_.empty() ? fmt::format("**No pairs:** the window holds {} scan(s), not more than "
                                                              "`map_initial_scans`.\n\n", scans_.size())
                                                : std::string();
    WriteReadme(dir, "Image-to-map pairs", none +
                fmt::format("For every tile of the exported scans after the first `map_initial_scans` = {} (they build the "
                            "initial map, docs/method.md §4): the tile image (`images/`), its odometry ({} profile) and true camera "
                            "position, and the ids of its open (detectable) cells, against the true map of the side, "
                            "`map.csv` (every lattice cell: cell_id, centre_x_mm, centre_y_mm, radius_mm, drone_cell, comb; the "
                            "lattice does not change over time). `<split>.csv`: pair_id, image (relative to this folder), scan, "
                            "side, time_days, tile_index, odometry and true position (mm), odometry_error_mm, scale, "
                            "visible_cells and visible_cell_ids (space separated). `<split>.json` has the same pairs with each "
                            "open cell's centre_px, radius_px and detection class.\n\nSplit by scan.\n\n{}",
                            d_.map_initial_scans, o_.sim.odometry.odometry_profile, Made()),
                counts, command_, options);
  }

  const ExportOptions& o_;
  const DatasetOptions& d_;
  HiveSimulator sim_;
  Paths paths_;
  std::string command_;
  std::set<DatasetKind> want_;
  std::uint64_t seed_ = 0;
  int threads_ = 1;
  std::vector<ScanPlan> scans_;
  std::array<std::map<std::int64_t, ScanPlan>, 2> profile_plans_;  // [0] 2023, [1] fixed, by scan id
  TileGrid grid_;
  int n_tiles_ = 0;
  std::optional<GroupSplit> split_tiles_, split_scans_, split_regions_;
  std::array<json, 3> coco_;
  std::int64_t image_ids_ = 0, annotation_ids_ = 0;
  std::vector<Observation> class_obs_, triplet_obs_;
  std::vector<TilePair> pairs_;
  std::map<int, std::shared_ptr<const TileGroundTruth>> previous_truth_;
  std::vector<MapPair> map_pairs_;
  ExportSummary summary_;
};

}  // namespace

ExportSummary ExportDatasets(const ExportOptions& options, const std::vector<DatasetKind>& kinds, const fs::path& out_dir,
                             const std::string& command) {
  Diagnostics d;
  CheckExportOptions(options, &d);
  d.ThrowIfAny("invalid dataset export options");
  Exporter e(options, kinds, out_dir, command);
  return e.Run();
}

cv::Mat CropSquare(const cv::Mat& image, const Eigen::Vector2d& centre_px, double side_px, int out_px) {
  return Crop(image, centre_px, side_px, out_px);
}

}  // namespace combmap::sim
