#pragma once
// Seeded training and evaluation datasets exported from the hive simulator (docs/datasets.md):
// detection (COCO), classification crops, descriptor triplets, tile pairs (IS1/IS2, IP1/IP2)
// and image-to-map pairs, each with train/val/test splits grouped so that nothing leaks.

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "combmap/diagnostics.hpp"
#include "combmap/options.hpp"
#include "combmap/sim/options.hpp"

namespace combmap::sim {

enum class DatasetKind { kDetection = 0, kClassification, kTriplets, kTilePairs, kMapPairs };
inline constexpr int kNumDatasetKinds = 5;
// Also the folder names under the output directory.
inline constexpr std::array<std::string_view, kNumDatasetKinds> kDatasetKindNames = {
    "detection", "classification", "triplets", "tile-pairs", "map-pairs"};
constexpr std::string_view ToString(DatasetKind k) { return kDatasetKindNames[static_cast<int>(k)]; }
std::optional<DatasetKind> ParseDatasetKind(std::string_view name);

inline constexpr std::array<std::string_view, 3> kSplitNames = {"train", "val", "test"};

// What to export and how. Names are distinct from SimulatorOptions' so that both share one flat
// parameter map (--set, --params). Lengths mm, times days, image sizes px.
struct DatasetOptions {
  int side = 0;                  // the comb face exported
  double first_day = 0;          // scans with first_day <= t < first_day + days
  double days = 5;
  int max_scans = 0;             // 0 = every scan in the window
  int max_tiles_per_scan = 0;    // 0 = all; else the first n tiles along the snake (quick runs)
  std::vector<double> split = {0.7, 0.15, 0.15};  // train, val, test shares
  std::int64_t dataset_seed = 0;  // split and triplet sampling, mixed with the simulator seed
  double split_region_mm = 20;   // square comb regions that crops/triplets are split by; 0 = by cell
  double detection_image_scale = 1;   // detection images are resized by this factor
  int crop_output_px = 128;           // classification and triplet crops are this square size
  double classification_crop_mm = 10.6;  // ~2 cell diameters around the cell centre
  double triplet_crop_mm = 15.9;         // ~3 cell diameters: the cell with its neighbourhood
  int views_per_scan = 1;        // crops of a cell per scan, most central views first; 0 = all
  int triplets_per_cell = 2;     // triplets with a cell as anchor (needs >= 2 scans of it)
  double hard_negative_share = 0.5;  // share of triplets whose negative is a lattice neighbour
  bool temporal_pairs = true;    // also pair each tile with the same tile of the next scan
  double ip1_o_dev_mm = 5.7;     // search window recorded with the IP1 pairs (2023 odometry)
  double ip2_o_dev_mm = 4.1;     // and with IP2 (fixed odometry)
  int map_initial_scans = 5;     // map pairs use the scans after these (they build M_0, docs/method.md §4)
  int threads = 0;               // render/write threads; 0 = all cores. Output does not depend on it
  // Which cells the detection boxes and the registration pairs' cell lists hold: "all" (open and
  // capped, issue 14: a capped cell is a cell) or "open" (the thesis's open-cell detectors).
  std::string detection_cells = "all";

  template <class V> void VisitParams(V&& v) {
    v("side", side, Param().Min(0).Max(1).Doc("comb face to export"));
    v("first_day", first_day, Param().Unit("days").Min(0).Max(1000).Doc("first day of the exported window"));
    v("days", days, Param().Unit("days").Above(0).Max(1000).Doc("length of the exported window"));
    v("max_scans", max_scans, Param().Min(0).Max(100000).Doc("scans exported, 0 = every scan of the window"));
    v("max_tiles_per_scan", max_tiles_per_scan, Param().Min(0).Max(100000).Doc("first n tiles of each scan's snake, 0 = all"));
    v("split", split, Param().Size(3).Min(0).Max(1).Doc("train, val, test shares (sum 1)"));
    v("dataset_seed", dataset_seed, Param().Min(0).Doc("seeds splits and triplet sampling (with the simulator seed)"));
    v("split_region_mm", split_region_mm, Param().Unit("mm").Min(0).Max(500).Doc("side of the comb squares crops and triplets are split by, 0 = by cell"));
    v("detection_image_scale", detection_image_scale, Param().Above(0).Max(1).Doc("resize factor of the detection images"));
    v("crop_output_px", crop_output_px, Param().Unit("px").Min(16).Max(1024).Doc("side of the square classification/triplet crops"));
    v("classification_crop_mm", classification_crop_mm, Param().Unit("mm").Min(1).Max(100).Doc("side of the classification crop on the comb"));
    v("triplet_crop_mm", triplet_crop_mm, Param().Unit("mm").Min(1).Max(100).Doc("side of the triplet crop on the comb"));
    v("views_per_scan", views_per_scan, Param().Min(0).Max(100).Doc("crops of one cell per scan, most central first; 0 = every view"));
    v("triplets_per_cell", triplets_per_cell, Param().Min(1).Max(100).Doc("triplets with a given cell as anchor"));
    v("hard_negative_share", hard_negative_share, Param().Min(0).Max(1).Doc("share of negatives that are lattice neighbours"));
    v("temporal_pairs", temporal_pairs, Param().Doc("tile pairs also join a tile with the same tile of the next scan"));
    v("ip1_o_dev_mm", ip1_o_dev_mm, Param().Unit("mm").Min(0).Max(100).Doc("search window recorded with IP1 (2023 odometry)"));
    v("ip2_o_dev_mm", ip2_o_dev_mm, Param().Unit("mm").Min(0).Max(100).Doc("search window recorded with IP2 (fixed odometry)"));
    v("map_initial_scans", map_initial_scans, Param().Min(0).Max(100000).Doc("exported scans that build the map; map pairs use later ones"));
    v("threads", threads, Param().Min(0).Max(256).Doc("worker threads, 0 = all cores"));
    v("detection_cells", detection_cells,
      Param().OneOf({"all", "open"}).Doc("cells marked in detection boxes and pair cell lists: all (open and capped) or open only"));
  }
  bool IsValid(std::string* error) const;  // split shares
};

// Both option sets of one export.
struct ExportOptions {
  SimulatorOptions sim;
  DatasetOptions dataset;
};

// Applies one flat map of simulator and dataset parameters (null = nothing); later maps override
// earlier ones. Unknown names, bad types and values out of range go to `diagnostics` with their
// location. Call CheckExportOptions after the last map.
void LoadExportParams(const YAML::Node& params, const std::string& file, ExportOptions* options,
                      Diagnostics* diagnostics);
// Bounds and cross-field checks of both sets, including those that relate them (side vs
// num_sides, the window vs season_days); each message names the field and the bound.
void CheckExportOptions(const ExportOptions& options, Diagnostics* diagnostics);
// The effective values of both sets as one flat map.
YAML::Node DumpExportOptions(const ExportOptions& options);

// Counts of one dataset: per split, then per category (class name, pair set, ...).
struct DatasetCounts {
  std::array<std::map<std::string, std::int64_t>, 3> per_split;
  std::int64_t Total(const std::string& key) const;
};

struct ExportSummary {
  std::map<DatasetKind, DatasetCounts> counts;
  int scans = 0;
  std::int64_t tiles_rendered = 0;
  double seconds = 0;
};

// Renders the requested scans once and writes every requested dataset into
// out_dir/<kind name>/, each with README.md and options.yaml. `command` is quoted in the READMEs
// as the command that made them. Throws ValidationError on bad options, std::runtime_error on
// I/O errors. Same options -> identical files, whatever `threads`.
ExportSummary ExportDatasets(const ExportOptions& options, const std::vector<DatasetKind>& kinds,
                             const std::filesystem::path& out_dir, const std::string& command);

}  // namespace combmap::sim
