// The tile-pair datasets (docs/datasets.md "Tile pairs"): neighbouring and consecutive tiles with
// both odometry profiles' positions, as tables (IS1/IS2) and with the cells' ground truth (IP1/IP2).

#include <fmt/format.h>

#include <algorithm>
#include <set>

#include "dataset_export.hpp"

namespace combmap::sim::exporting {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr std::array<const char*, 2> kIsNames = {"IS1", "IS2"}, kIpNames = {"IP1", "IP2"}, kProfiles = {"2023", "fixed"};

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

// The open files of IS1/IS2 (CSV) and IP1/IP2 (JSON, streamed pair by pair: with full tiles they
// hold millions of cells), per profile and split.
struct PairTables {
  std::array<std::array<std::ofstream, 3>, 2> is, ip;
  std::array<std::array<bool, 3>, 2> ip_first{};
};

class TilePairWriter : public DatasetWriter {
 public:
  using DatasetWriter::DatasetWriter;

  void MakeDirectories() override {
    fs::create_directories(Dir() / "images");
    for (const char* set : {"IS1", "IS2", "IP1", "IP2"}) fs::create_directories(Dir() / set);
  }

  void WriteTile(std::size_t scan_index, const Tile& t, fs::path* first_copy) const override {
    WriteTileImage(Dir() / "images" / TileName(plan_.scans[scan_index].scan_id, t.tile_index), t.image, first_copy);
  }

  // Horizontal and vertical neighbours within the scan, and optionally the same tile in the
  // previous exported scan (where the per-scan odometry offsets do not cancel).
  void AddScan(const RenderedScan& scan) override {
    const ScanPlan& plan = *scan.plan;
    std::map<std::pair<int, int>, const Tile*> at;
    std::map<int, const Tile*> by_index;
    for (const Tile& t : scan.tiles) {
      at[{t.grid_row, t.grid_col}] = &t;
      by_index[t.tile_index] = &t;
    }
    for (const Tile& t : scan.tiles) {
      for (const auto& [dr, dc, name] : {std::tuple{0, 1, "horizontal"}, std::tuple{1, 0, "vertical"}}) {
        auto it = at.find({t.grid_row + dr, t.grid_col + dc});
        if (it == at.end()) continue;
        AddPair(name, plan.scan_id, plan.tiles[t.tile_index], t.ground_truth, plan, plan.tiles[it->second->tile_index],
                it->second->ground_truth);
      }
    }
    if (d_.temporal_pairs && scan.index > 0) {
      const ScanPlan& prev = plan_.scans[scan.index - 1];
      for (const auto& [j, truth] : previous_truth_) {
        auto it = by_index.find(j);
        if (it == by_index.end()) continue;
        AddPair("temporal", prev.scan_id, prev.tiles[j], truth, plan, plan.tiles[j], it->second->ground_truth);
      }
    }
    previous_truth_.clear();
    for (const Tile& t : scan.tiles) previous_truth_[t.tile_index] = t.ground_truth;
  }

  void Finish(const YAML::Node& options) override {
    PairTables tables = OpenTables();
    std::array<std::vector<double>, 2> errors;  // |odometry - true translation| per profile
    for (std::size_t i = 0; i < pairs_.size(); ++i)
      for (int k = 0; k < 2; ++k) errors[k].push_back(WritePair(i, k, &tables));
    CloseTables(&tables);
    WriteReadme(Dir(), "Tile pairs (IS1/IS2, IP1/IP2)", ReadmeBody(&errors), counts_, plan_.command, options);
  }

 private:
  fs::path Dir() const { return plan_.Dir(DatasetKind::kTilePairs); }
  std::array<double, 2> DevMm() const { return {d_.ip1_o_dev_mm, d_.ip2_o_dev_mm}; }

  void AddPair(const char* direction, std::int64_t scan_a, const PlannedTile& a, std::shared_ptr<const TileGroundTruth> ta,
               const ScanPlan& scan_b, const PlannedTile& b, std::shared_ptr<const TileGroundTruth> tb) {
    TilePair p;
    p.direction = direction;
    p.a = &a;
    p.b = &b;
    p.scan_a = scan_a;
    p.scan_b = scan_b.scan_id;
    for (int k = 0; k < 2; ++k) {
      p.odom_a[k] = plan_.profile_plans[k].at(scan_a).tiles[a.tile_index].odometry_position_mm;
      p.odom_b[k] = plan_.profile_plans[k].at(scan_b.scan_id).tiles[b.tile_index].odometry_position_mm;
    }
    p.truth_a = std::move(ta);
    p.truth_b = std::move(tb);
    p.split = (*plan_.split_scans)(static_cast<std::uint64_t>(scan_a));
    pairs_.push_back(std::move(p));
  }

  PairTables OpenTables() const {
    PairTables t;
    for (int k = 0; k < 2; ++k)
      for (int s = 0; s < 3; ++s) {
        t.is[k][s] = OpenOut(Dir() / kIsNames[k] / fmt::format("{}.csv", kSplitNames[s]));
        t.is[k][s] << "pair_id,direction,scan_a,scan_b,side,time_a_days,time_b_days,tile_a,tile_b,image_a,image_b,"
                      "odometry_a_x_mm,odometry_a_y_mm,odometry_b_x_mm,odometry_b_y_mm,true_a_x_mm,true_a_y_mm,true_b_x_mm,"
                      "true_b_y_mm,true_translation_x_mm,true_translation_y_mm,true_translation_x_px,true_translation_y_px,"
                      "odometry_translation_x_mm,odometry_translation_y_mm,odometry_error_mm,scale_mm_per_px\n";
        t.ip[k][s] = OpenOut(Dir() / kIpNames[k] / fmt::format("{}.json", kSplitNames[s]));
        const std::string head = json{{"set", kIpNames[k]}, {"odometry_profile", kProfiles[k]}, {"o_dev_mm", DevMm()[k]}}.dump();
        t.ip[k][s] << head.substr(0, head.size() - 1) << ",\"pairs\":[";
        t.ip_first[k][s] = true;
      }
    return t;
  }

  void CloseTables(PairTables* t) const {
    for (int k = 0; k < 2; ++k)
      for (int s = 0; s < 3; ++s) {
        t->ip[k][s] << "]}\n";
        if (!t->ip[k][s])
          throw std::runtime_error(fmt::format("cannot write {}/{}/{}.json", Dir().string(), kIpNames[k], kSplitNames[s]));
      }
  }

  // Pair i under odometry profile k: its IS row, its IP entry and its counts. Returns the
  // odometry error (mm).
  double WritePair(std::size_t i, int k, PairTables* tables) {
    const TilePair& p = pairs_[i];
    const double scale = plan_.options.sim.render.scale_mm_per_px;
    const double o_dev = DevMm()[k];
    const Eigen::Vector2d true_t = p.b->true_position_mm - p.a->true_position_mm;
    const Eigen::Vector2d odom_t = p.odom_b[k] - p.odom_a[k];
    const double err = (odom_t - true_t).norm();
    const std::string image_a = "images/" + TileName(p.scan_a, p.a->tile_index), image_b = "images/" + TileName(p.scan_b, p.b->tile_index);
    tables->is[k][p.split] << fmt::format(
        "{},{},{},{},{},{:.6f},{:.6f},{},{},{},{},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.3f},"
        "{:.3f},{:.4f},{:.4f},{:.4f},{}\n",
        i, p.direction, p.scan_a, p.scan_b, d_.side, p.a->time_days, p.b->time_days, p.a->tile_index, p.b->tile_index, image_a,
        image_b, p.odom_a[k].x(), p.odom_a[k].y(), p.odom_b[k].x(), p.odom_b[k].y(), p.a->true_position_mm.x(),
        p.a->true_position_mm.y(), p.b->true_position_mm.x(), p.b->true_position_mm.y(), true_t.x(), true_t.y(),
        true_t.x() / scale, true_t.y() / scale, odom_t.x(), odom_t.y(), err, scale);
    auto& ip = tables->ip[k][p.split];
    ip << (tables->ip_first[k][p.split] ? "" : ",");
    tables->ip_first[k][p.split] = false;
    ip << json{{"pair_id", i},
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
               {"within_o_dev", err <= o_dev},
               {"cells_a", CellsJson(*p.truth_a, d_)},
               {"cells_b", CellsJson(*p.truth_b, d_)},
               {"shared_cell_ids", SharedCellIds(p)}}.dump();
    if (k == 0) ++counts_.per_split[p.split][p.direction];
    auto& within = counts_.per_split[p.split][fmt::format("{} within O_dev {} mm", kIpNames[k], o_dev)];
    if (err <= o_dev) ++within;
    return err;
  }

  // The ids detectable in both tiles: a correspondence is correct when it joins the same id.
  std::set<std::int64_t> SharedCellIds(const TilePair& p) const {
    std::set<std::int64_t> ids_a, shared;
    for (const auto& c : p.truth_a->cells)
      if (Detectable(c, d_)) ids_a.insert(c.cell_id);
    for (const auto& c : p.truth_b->cells)
      if (Detectable(c, d_) && ids_a.count(c.cell_id)) shared.insert(c.cell_id);
    return shared;
  }

  // Mean, 97.5th percentile and maximum odometry error per profile, one README line each.
  static std::string ErrorStats(std::array<std::vector<double>, 2>* errors) {
    std::string stats;
    for (int k = 0; k < 2; ++k) {
      std::vector<double>& all = (*errors)[k];
      std::sort(all.begin(), all.end());
      if (all.empty()) continue;
      double mean = 0;
      for (double e : all) mean += e;
      mean /= static_cast<double>(all.size());
      stats += fmt::format("\n- {} ({} odometry): |odometry translation - true translation| mean {:.3f} mm, 97.5 % under {:.3f} mm, "
                           "max {:.3f} mm.",
                           kIsNames[k], kProfiles[k], mean,
                           all[std::min(all.size() - 1, static_cast<std::size_t>(0.975 * (all.size() - 1) + 0.5))], all.back());
    }
    return stats;
  }

  std::string ReadmeBody(std::array<std::vector<double>, 2>* errors) const {
    return "Pairs of tiles of one scan that are horizontal or vertical grid neighbours, plus (`temporal_pairs`) each tile "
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
           "also carry the difference of two scans' offsets." + ErrorStats(errors) + "\n\nSplit by scan (a pair goes with its first scan), "
           "so each scan's odometry offset belongs to one split.\n\n" + plan_.Made();
  }

  std::vector<TilePair> pairs_;
  std::map<int, std::shared_ptr<const TileGroundTruth>> previous_truth_;  // of the previous exported scan, by tile index
};

}  // namespace

std::unique_ptr<DatasetWriter> MakeTilePairWriter(const ExportPlan& plan, DatasetCounts* counts) {
  return std::make_unique<TilePairWriter>(plan, counts);
}

}  // namespace combmap::sim::exporting
