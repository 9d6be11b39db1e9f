// The image-to-map pairs (docs/datasets.md "Map pairs"): every tile of the scans after those that
// would build the initial map, against the side's true map (map.csv).

#include <fmt/format.h>

#include "dataset_export.hpp"

namespace combmap::sim::exporting {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

struct MapPair {
  std::int64_t scan = 0;
  const PlannedTile* tile = nullptr;
  std::shared_ptr<const TileGroundTruth> truth;
  int split = 0;
};

class MapPairWriter : public DatasetWriter {
 public:
  using DatasetWriter::DatasetWriter;

  void MakeDirectories() override { fs::create_directories(Dir() / "images"); }

  void WriteTile(std::size_t scan_index, const Tile& t, fs::path* first_copy) const override {
    if (!plan_.MapScan(scan_index)) return;
    WriteTileImage(Dir() / "images" / TileName(plan_.scans[scan_index].scan_id, t.tile_index), t.image, first_copy);
  }

  void AddScan(const RenderedScan& scan) override {
    if (!plan_.MapScan(scan.index)) return;
    for (const Tile& t : scan.tiles) {
      MapPair m;
      m.scan = scan.plan->scan_id;
      m.tile = &scan.plan->tiles[t.tile_index];
      m.truth = t.ground_truth;
      m.split = (*plan_.split_scans)(static_cast<std::uint64_t>(scan.plan->scan_id));
      pairs_.push_back(std::move(m));
    }
  }

  void Finish(const YAML::Node& options) override {
    WriteTrueMap();
    WritePairs();
    WriteReadme(Dir(), "Image-to-map pairs", ReadmeBody(), counts_, plan_.command, options);
  }

 private:
  fs::path Dir() const { return plan_.Dir(DatasetKind::kMapPairs); }

  // map.csv: every lattice cell of the side (the lattice does not change over time).
  void WriteTrueMap() const {
    auto map = OpenOut(Dir() / "map.csv");
    map << "cell_id,centre_x_mm,centre_y_mm,radius_mm,drone_cell,comb\n";
    for (const Cell& c : plan_.sim.comb(d_.side).cells)
      map << fmt::format("{},{:.4f},{:.4f},{:.4f},{},{}\n", c.id, c.centre_mm.x(), c.centre_mm.y(), c.radius_mm, c.drone ? 1 : 0, c.comb_index);
  }

  // <split>.csv and <split>.json: one row / entry per pair.
  void WritePairs() {
    std::array<std::ofstream, 3> csv;
    std::array<json, 3> js;
    for (int s = 0; s < 3; ++s) {
      csv[s] = OpenOut(Dir() / fmt::format("{}.csv", kSplitNames[s]));
      csv[s] << "pair_id,image,scan,side,time_days,tile_index,odometry_x_mm,odometry_y_mm,true_x_mm,true_y_mm,odometry_error_mm,"
                "scale_mm_per_px,visible_cells,visible_cell_ids\n";
      js[s] = {{"map", "map.csv"}, {"pairs", json::array()}};
    }
    const double scale = plan_.options.sim.render.scale_mm_per_px;
    for (std::size_t i = 0; i < pairs_.size(); ++i) {
      const MapPair& m = pairs_[i];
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
      ++counts_.per_split[m.split]["pairs"];
      counts_.per_split[m.split]["visible cells"] += n;
    }
    for (int s = 0; s < 3; ++s) WriteJson(Dir() / fmt::format("{}.json", kSplitNames[s]), js[s]);
  }

  std::string ReadmeBody() const {
    const std::string none = pairs_.empty() ? fmt::format("**No pairs:** the window holds {} scan(s), not more than "
                                                          "`map_initial_scans`.\n\n", plan_.scans.size())
                                            : std::string();
    return none +
           fmt::format("For every tile of the exported scans after the first `map_initial_scans` = {} (they build the "
                       "initial map, docs/method.md §4): the tile image (`images/`), its odometry ({} profile) and true camera "
                       "position, and the ids of its open (detectable) cells, against the true map of the side, "
                       "`map.csv` (every lattice cell: cell_id, centre_x_mm, centre_y_mm, radius_mm, drone_cell, comb; the "
                       "lattice does not change over time). `<split>.csv`: pair_id, image (relative to this folder), scan, "
                       "side, time_days, tile_index, odometry and true position (mm), odometry_error_mm, scale, "
                       "visible_cells and visible_cell_ids (space separated). `<split>.json` has the same pairs with each "
                       "open cell's centre_px, radius_px and detection class.\n\nSplit by scan.\n\n{}",
                       d_.map_initial_scans, plan_.options.sim.odometry.odometry_profile, plan_.Made());
  }

  std::vector<MapPair> pairs_;
};

}  // namespace

std::unique_ptr<DatasetWriter> MakeMapPairWriter(const ExportPlan& plan, DatasetCounts* counts) {
  return std::make_unique<MapPairWriter>(plan, counts);
}

}  // namespace combmap::sim::exporting
