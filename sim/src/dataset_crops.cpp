// The two crop datasets (docs/datasets.md): classification crops with their labels, and the
// descriptor's triplets (anchor and positive: one cell at two scans; negative: another cell).
// Both cut the same square crop as the classifier and the descriptor net (imaging::CropSquare).

#include <fmt/format.h>

#include <algorithm>
#include <set>

#include "combmap/imaging/cell_crop.hpp"
#include "dataset_export.hpp"
#include "internal.hpp"

namespace combmap::sim::exporting {

namespace fs = std::filesystem;

namespace {

constexpr std::array<std::string_view, 9> kContentNames = {"empty",        "egg",          "worker_larva",
                                                           "drone_larva",  "worker_capped", "drone_capped",
                                                           "pollen",       "nectar",        "honey"};
constexpr std::array<std::string_view, 4> kVisibilityNames = {"fully_visible", "partially_occluded", "hidden_by_bee",
                                                              "capped"};  // the last no longer set (combmap/cell_truth.hpp)
std::string_view ContentName(TrueCellContent c) { return kContentNames[static_cast<int>(c)]; }
std::string_view VisibilityName(CellVisibility v) { return kVisibilityNames[static_cast<int>(v)]; }

// One crop of a cell.
struct Observation {
  std::int64_t cell_id = 0;
  std::int64_t scan_id = 0;
  int tile_index = 0;
  double time_days = 0;
  CellTruth truth;
  int split = 0;
  std::string file;  // relative to the dataset folder
};

// The crops of a dataset: per scan `views` crops of every cell not hidden by a bee, the most
// central views first (0 = every view), crop_mm on the comb, written as they are taken.
class CropWriter : public DatasetWriter {
 public:
  CropWriter(const ExportPlan& plan, DatasetCounts* counts, DatasetKind kind, int views, double crop_mm)
      : DatasetWriter(plan, counts), kind_(kind), views_(views), crop_mm_(crop_mm) {}

  void MakeDirectories() override {
    for (const auto& split : kSplitNames) fs::create_directories(Dir() / std::string(split) / "crops");
  }

  void AddScan(const RenderedScan& scan) override {
    const std::size_t first = crops_.size();
    AddObservations(scan);
    WriteCrops(scan.tiles, first);
  }

 protected:
  fs::path Dir() const { return plan_.Dir(kind_); }
  std::vector<Observation> crops_;

 private:
  struct View {
    int tile;  // in the scan's tiles
    const CellTruth* cell;
    double off_centre;  // Chebyshev distance from the image centre, in image sizes
  };

  // Every view of every cell in this scan, by cell id.
  static std::map<std::int64_t, std::vector<View>> ViewsByCell(const std::vector<Tile>& tiles) {
    std::map<std::int64_t, std::vector<View>> by_cell;
    for (int k = 0; k < static_cast<int>(tiles.size()); ++k) {
      const Tile& t = tiles[k];
      for (const auto& c : t.ground_truth->cells) {
        if (c.visibility == CellVisibility::kHiddenByBee) continue;
        const double off = std::max(std::abs(c.centre_px.x() / t.image.cols - 0.5), std::abs(c.centre_px.y() / t.image.rows - 0.5));
        by_cell[c.cell_id].push_back({k, &c, off});
      }
    }
    return by_cell;
  }

  void AddObservations(const RenderedScan& scan) {
    const auto& tiles = scan.tiles;
    for (auto& [id, list] : ViewsByCell(tiles)) {
      std::sort(list.begin(), list.end(), [&](const View& a, const View& b) {
        return a.off_centre != b.off_centre ? a.off_centre < b.off_centre : tiles[a.tile].tile_index < tiles[b.tile].tile_index;
      });
      if (views_ > 0 && static_cast<int>(list.size()) > views_) list.resize(views_);
      for (const View& v : list) {
        Observation ob;
        ob.cell_id = id;
        ob.scan_id = scan.plan->scan_id;
        ob.tile_index = tiles[v.tile].tile_index;
        ob.time_days = tiles[v.tile].time_days;
        ob.truth = *v.cell;
        ob.split = plan_.CellSplit(*v.cell);
        ob.file = fmt::format("{}/crops/{}", kSplitNames[ob.split], CropName(id, ob.scan_id, ob.tile_index));
        crops_.push_back(std::move(ob));
      }
    }
  }

  // The PNGs of crops_[first...], in parallel.
  void WriteCrops(const std::vector<Tile>& tiles, std::size_t first) const {
    std::map<int, int> tile_slot;
    for (int k = 0; k < static_cast<int>(tiles.size()); ++k) tile_slot[tiles[k].tile_index] = k;
    const fs::path dir = Dir();
    plan_.ParallelFor(static_cast<int>(crops_.size() - first), [&](int i) {
      const Observation& ob = crops_[first + i];
      const Tile& t = tiles[tile_slot.at(ob.tile_index)];
      WritePng(dir / ob.file, imaging::CropSquare(t.image, ob.truth.centre_px, crop_mm_ / t.scale_mm_per_px, d_.crop_output_px));
    });
  }

  DatasetKind kind_;
  int views_;
  double crop_mm_;
};

class ClassificationWriter : public CropWriter {
 public:
  ClassificationWriter(const ExportPlan& plan, DatasetCounts* counts)
      : CropWriter(plan, counts, DatasetKind::kClassification, plan.dataset.views_per_scan, plan.dataset.classification_crop_mm) {}

  // labels.csv per split, one sequence per cell sorted by time.
  void Finish(const YAML::Node& options) override {
    std::sort(crops_.begin(), crops_.end(), [](const Observation& a, const Observation& b) {
      return std::tie(a.cell_id, a.time_days, a.tile_index) < std::tie(b.cell_id, b.time_days, b.tile_index);
    });
    std::array<std::ofstream, 3> csv;
    std::array<std::set<std::int64_t>, 3> sequences;
    for (int s = 0; s < 3; ++s) {
      csv[s] = OpenOut(Dir() / std::string(kSplitNames[s]) / "labels.csv");
      csv[s] << "file,cell_id,sequence_id,scan,tile_index,time_days,class,content,day_in_stage,visibility,drone_cell\n";
    }
    for (const auto& ob : crops_) {
      const auto& c = ob.truth;
      const std::string cls(ToString(c.observation()));
      csv[ob.split] << fmt::format("{},{},{},{},{},{:.6f},{},{},{},{},{}\n", ob.file, ob.cell_id,
                                   static_cast<std::int64_t>(d_.side) * 1000000000 + ob.cell_id, ob.scan_id, ob.tile_index,
                                   ob.time_days, cls, ContentName(c.content), c.day_in_stage, VisibilityName(c.visibility),
                                   c.drone_cell ? 1 : 0);
      ++counts_.per_split[ob.split][cls];
      ++counts_.per_split[ob.split]["crops"];
      sequences[ob.split].insert(ob.cell_id);
    }
    for (int s = 0; s < 3; ++s) counts_.per_split[s]["sequences (cells)"] = static_cast<std::int64_t>(sequences[s].size());
    WriteReadme(Dir(), "Cell content classification crops", ReadmeBody(), counts_, plan_.command, options);
  }

 private:
  std::string ReadmeBody() const {
    return fmt::format(
        "{0} x {0} px grey crops (`<split>/crops/c<cell>_s<scan>_t<tile>.png`) of {1} mm around the true "
        "cell centre, black outside the tile, of every cell not hidden by a bee: fully visible, partially "
        "occluded and capped (capped brood, honey). Per scan {2} of a cell, the most central first. Labels "
        "per split in `<split>/labels.csv`: file (relative to this folder), cell_id, sequence_id (= side * "
        "1e9 + cell_id), scan, tile_index, time_days, class (observation class, docs/method.md §4.6), content (true "
        "content), day_in_stage, visibility, drone_cell. Rows are grouped as one sequence per cell, sorted "
        "by time.\n\nSplit by comb region: square regions of `split_region_mm` = {3} mm (0 = by cell) are "
        "assigned to splits, weighted by their cells; a cell never appears in two splits, and neighbours "
        "seen in a crop's margin mostly share its split.\n\n{4}",
        d_.crop_output_px, d_.classification_crop_mm,
        d_.views_per_scan == 0 ? std::string("every view") : fmt::format("{} view(s)", d_.views_per_scan), d_.split_region_mm,
        plan_.Made());
  }
};

// The crops of one split as the triplet sampler looks them up.
class SplitCrops {
 public:
  SplitCrops(const std::vector<Observation>& crops, int split) {
    for (const auto& ob : crops) {
      if (ob.split != split) continue;
      by_cell_[ob.cell_id].push_back(&ob);
      cells_of_scan_[ob.scan_id].push_back(ob.cell_id);
    }
    for (auto& [id, v] : by_cell_) std::sort(v.begin(), v.end(), [](auto* a, auto* b) { return a->scan_id < b->scan_id; });
    for (auto& [scan, v] : cells_of_scan_) std::sort(v.begin(), v.end());
  }
  // Per cell its crops sorted by scan.
  const std::map<std::int64_t, std::vector<const Observation*>>& by_cell() const { return by_cell_; }
  bool Has(std::int64_t cell) const { return by_cell_.count(cell) > 0; }
  // The cells seen in a scan, sorted.
  const std::vector<std::int64_t>& CellsOfScan(std::int64_t scan) { return cells_of_scan_[scan]; }
  const Observation* AtScan(std::int64_t cell, std::int64_t scan) const {
    const auto& v = by_cell_.at(cell);
    auto it = std::find_if(v.begin(), v.end(), [&](auto* o) { return o->scan_id == scan; });
    return it == v.end() ? nullptr : *it;
  }
  const Observation* ClosestInTime(std::int64_t cell, double t) const {
    const auto& v = by_cell_.at(cell);
    return *std::min_element(v.begin(), v.end(), [&](auto* a, auto* b) { return std::abs(a->time_days - t) < std::abs(b->time_days - t); });
  }

 private:
  std::map<std::int64_t, std::vector<const Observation*>> by_cell_;
  std::map<std::int64_t, std::vector<std::int64_t>> cells_of_scan_;
};

class TripletWriter : public CropWriter {
 public:
  TripletWriter(const ExportPlan& plan, DatasetCounts* counts)
      : CropWriter(plan, counts, DatasetKind::kTriplets, 1, plan.dataset.triplet_crop_mm) {}

  void Finish(const YAML::Node& options) override {
    for (int s = 0; s < 3; ++s) WriteSplit(s);
    WriteReadme(Dir(), "Descriptor triplets", ReadmeBody(), counts_, plan_.command, options);
  }

 private:
  // triplets.csv of split s: up to triplets_per_cell per anchor cell seen at least twice.
  void WriteSplit(int s) {
    SplitCrops crops(crops_, s);
    detail::Rng rng(detail::StreamSeed({plan_.seed, kTagTriplets, static_cast<std::uint64_t>(s)}));
    auto csv = OpenOut(Dir() / std::string(kSplitNames[s]) / "triplets.csv");
    csv << "triplet_id,anchor,positive,negative,anchor_cell_id,negative_cell_id,anchor_scan,positive_scan,negative_scan,"
           "anchor_time_days,positive_time_days,negative_time_days,hard_negative,negative_distance_mm\n";
    std::int64_t t = 0;
    for (const auto& [id, obs] : crops.by_cell()) {
      const int m = static_cast<int>(obs.size());
      if (m < 2) continue;
      const std::vector<std::int64_t> neighbours = Neighbours(id, crops);
      for (const auto& [ia, ip] : AnchorPositivePairs(m, rng)) {
        const Observation* a = obs[ia];
        const Observation* p = obs[ip];
        // Exactly hard_negative_share of the triplets ask for a neighbour, spread evenly.
        bool hard = std::floor((t + 1) * d_.hard_negative_share) > std::floor(t * d_.hard_negative_share);
        const Observation* n = hard ? HardNegative(*p, neighbours, crops, rng) : nullptr;
        if (!n) {
          hard = false;
          n = OtherNegative(id, *p, neighbours, crops, rng);
        }
        if (!n) continue;  // the split holds no other cell in that scan
        csv << fmt::format("{},{},{},{},{},{},{},{},{},{:.6f},{:.6f},{:.6f},{},{:.4f}\n", t, a->file, p->file, n->file, id,
                           n->cell_id, a->scan_id, p->scan_id, n->scan_id, a->time_days, p->time_days, n->time_days, hard ? 1 : 0,
                           (n->truth.centre_mm - a->truth.centre_mm).norm());
        ++t;
        ++counts_.per_split[s]["triplets"];
        ++counts_.per_split[s][hard ? "hard negatives" : "other negatives"];
      }
    }
    counts_.per_split[s]["crops"] = 0;
    for (const auto& [id, v] : crops.by_cell()) counts_.per_split[s]["crops"] += static_cast<std::int64_t>(v.size());
    counts_.per_split[s]["cells"] = static_cast<std::int64_t>(crops.by_cell().size());
  }

  // Lattice neighbours of the cell (docs/method.md §3: closer than 1.5 cell diameters) in this split.
  std::vector<std::int64_t> Neighbours(std::int64_t id, const SplitCrops& crops) const {
    const Comb& comb = plan_.sim.comb(d_.side);
    const Cell& cell = comb.cells[comb.IndexOf(id)];
    const double spacing = cell.drone ? plan_.options.sim.comb.drone_cell_spacing_mm : plan_.options.sim.comb.cell_spacing_mm;
    const double reach = 1.5 * spacing;
    std::vector<std::int64_t> neighbours;
    for (int j : comb.CellsIn({cell.centre_mm.x() - reach, cell.centre_mm.y() - reach, cell.centre_mm.x() + reach,
                               cell.centre_mm.y() + reach}, 0)) {
      const Cell& nb = comb.cells[j];
      if (nb.id != id && (nb.centre_mm - cell.centre_mm).norm() < reach && crops.Has(nb.id)) neighbours.push_back(nb.id);
    }
    return neighbours;
  }

  // A neighbour as seen in the positive's scan where one is (same bees and light, only the cell
  // differs), else a random neighbour's view closest in time; none without neighbours.
  static const Observation* HardNegative(const Observation& positive, const std::vector<std::int64_t>& neighbours,
                                         const SplitCrops& crops, detail::Rng& rng) {
    if (neighbours.empty()) return nullptr;
    std::vector<const Observation*> same_scan;
    for (auto nb : neighbours)
      if (auto* o = crops.AtScan(nb, positive.scan_id)) same_scan.push_back(o);
    if (!same_scan.empty()) return same_scan[rng.UniformInt(static_cast<int>(same_scan.size()))];
    return crops.ClosestInTime(neighbours[rng.UniformInt(static_cast<int>(neighbours.size()))], positive.time_days);
  }

  // A random cell of the positive's scan that is neither the anchor cell nor a neighbour (16 tries).
  static const Observation* OtherNegative(std::int64_t id, const Observation& positive, const std::vector<std::int64_t>& neighbours,
                                          SplitCrops& crops, detail::Rng& rng) {
    const auto& pool = crops.CellsOfScan(positive.scan_id);
    for (int tries = 0; tries < 16; ++tries) {
      const auto other = pool[rng.UniformInt(static_cast<int>(pool.size()))];
      if (other == id || std::find(neighbours.begin(), neighbours.end(), other) != neighbours.end()) continue;
      if (const Observation* n = crops.AtScan(other, positive.scan_id)) return n;
    }
    return nullptr;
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

  std::string ReadmeBody() const {
    return fmt::format(
        "Triplets for the cell descriptor (docs/method.md §4.3): anchor and positive are the same cell at two "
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
        d_.crop_output_px, d_.triplet_crop_mm, d_.triplets_per_cell, d_.hard_negative_share, d_.split_region_mm, plan_.Made());
  }
};

}  // namespace

std::unique_ptr<DatasetWriter> MakeClassificationWriter(const ExportPlan& plan, DatasetCounts* counts) {
  return std::make_unique<ClassificationWriter>(plan, counts);
}

std::unique_ptr<DatasetWriter> MakeTripletWriter(const ExportPlan& plan, DatasetCounts* counts) {
  return std::make_unique<TripletWriter>(plan, counts);
}

}  // namespace combmap::sim::exporting
