#pragma once
// Internals of the dataset export (docs/datasets.md). ExportDatasets (datasets.cpp) plans the
// scans, tiles and splits once (ExportPlan), renders each scan once and hands it to one
// DatasetWriter per requested kind, each in its own file: dataset_detection.cpp,
// dataset_crops.cpp (classification and triplets), dataset_tile_pairs.cpp, dataset_map_pairs.cpp.

#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "combmap/cell_truth.hpp"
#include "combmap/sim/datasets.hpp"
#include "combmap/sim/simulator.hpp"

namespace combmap::sim::exporting {

// Stream tags of the export's own random choices (mixed with both seeds).
enum : std::uint64_t { kTagSplitTiles = 101, kTagSplitRegions, kTagSplitScans, kTagTriplets };

// A cell a detector is asked to find: in view, and open unless capped cells count (detection_cells).
bool Detectable(const CellTruth& c, const DatasetOptions& o);

// Rounds to a decimal step (1e-4 ...); dividing by the integer inverse gives the double nearest
// to the decimal, so the JSON shows short numbers.
double Round(double v, double step);
nlohmann::json Vec(const Eigen::Vector2d& v, double step);

std::string TileName(std::int64_t scan, int tile);
std::string CropName(std::int64_t cell, std::int64_t scan, int tile);

void WritePng(const std::filesystem::path& path, const cv::Mat& image);
// Writes the full tile image at `path`, or hard-links it to a copy written before (the same tile
// in another dataset of this run), which keeps `--kind all` from storing full tiles three times.
void WriteTileImage(const std::filesystem::path& path, const cv::Mat& image, std::filesystem::path* first_copy);
std::ofstream OpenOut(const std::filesystem::path& path);
void WriteJson(const std::filesystem::path& path, const nlohmann::json& j);
// README.md: what the dataset is, how it was made, the counts and the effective options; and options.yaml.
void WriteReadme(const std::filesystem::path& dir, const std::string& title, const std::string& body,
                 const DatasetCounts& counts, const std::string& command, const YAML::Node& options);
// The detectable cells of a tile: cell_id, centre_px, radius_px and detection class.
nlohmann::json CellsJson(const TileGroundTruth& truth, const DatasetOptions& o);

// Grouped splits: groups are ordered by a seeded hash and cut where their cumulative weight
// crosses the split shares, so the shares hold by weight (cells, tiles, scans) and a group's split
// does not depend on which other groups exist beyond the cut positions.
class GroupSplit {
 public:
  GroupSplit(std::vector<std::pair<std::uint64_t, double>> groups, const std::vector<double>& shares, std::uint64_t seed);
  // Groups not known up front (a cell outside the precomputed views) get a split by hash alone.
  int operator()(std::uint64_t key) const;

 private:
  std::uint64_t Hash(std::uint64_t key) const;
  int SplitOf(double u) const;
  std::vector<double> shares_;
  std::uint64_t seed_;
  std::unordered_map<std::uint64_t, int> split_;
};

// What every dataset of one export shares: the options, the simulator, the scans in the window,
// the tiles exported of each, the other odometry profile's positions and the three splits.
class ExportPlan {
 public:
  ExportPlan(const ExportOptions& options, const std::filesystem::path& root, std::string command);

  const ExportOptions& options;
  const DatasetOptions& dataset;
  const HiveSimulator sim;
  const std::string command;
  std::uint64_t seed = 0;
  int threads = 1;  // of the render and write loops: `threads`, or every core oneTBB may use
  std::vector<ScanPlan> scans;
  std::array<std::map<std::int64_t, ScanPlan>, 2> profile_plans;  // [0] 2023, [1] fixed, by scan id
  TileGrid grid;
  int n_tiles = 0;  // exported tiles of each scan
  std::optional<GroupSplit> split_tiles, split_scans, split_regions;

  std::filesystem::path Dir(DatasetKind kind) const { return root_ / std::string(ToString(kind)); }
  int CellSplit(const CellTruth& c) const;
  // Whether scan i comes after the ones that would build the initial map (map pairs use those).
  bool MapScan(std::size_t i) const { return static_cast<int>(i) >= dataset.map_initial_scans; }
  // The "Made by" paragraph every README ends with.
  std::string Made() const;

  // body(i) for i in [0, n) on `threads` threads; rethrows an exception of body.
  template <class F>
  void ParallelFor(int n, F&& body) const {
    arena_.execute([&] { tbb::parallel_for(0, n, [&](int i) { body(i); }); });
  }

 private:
  void PlanScans();
  void PlanSplits();
  std::filesystem::path root_;
  mutable tbb::task_arena arena_;
};

// One scan as rendered for the datasets: its place among the exported scans and its tiles
// (missing tiles skipped).
struct RenderedScan {
  std::size_t index = 0;
  const ScanPlan* plan = nullptr;
  std::vector<Tile> tiles;
};

// One dataset kind: its folders, what it takes from each scan, the files it writes at the end.
class DatasetWriter {
 public:
  DatasetWriter(const ExportPlan& plan, DatasetCounts* counts) : plan_(plan), d_(plan.dataset), counts_(*counts) {}
  virtual ~DatasetWriter() = default;
  virtual void MakeDirectories() = 0;
  // Called for every tile as it is rendered, from several threads at once: writes the tile's image
  // where this dataset keeps it (first_copy: see WriteTileImage). Most datasets keep none.
  virtual void WriteTile(std::size_t scan_index, const Tile& tile, std::filesystem::path* first_copy) const {
    (void)scan_index, (void)tile, (void)first_copy;
  }
  virtual void AddScan(const RenderedScan& scan) = 0;
  // Writes the tables, README.md and options.yaml (`options`: the effective export options).
  virtual void Finish(const YAML::Node& options) = 0;

 protected:
  const ExportPlan& plan_;
  const DatasetOptions& d_;
  DatasetCounts& counts_;
};

std::unique_ptr<DatasetWriter> MakeDetectionWriter(const ExportPlan& plan, DatasetCounts* counts);
std::unique_ptr<DatasetWriter> MakeClassificationWriter(const ExportPlan& plan, DatasetCounts* counts);
std::unique_ptr<DatasetWriter> MakeTripletWriter(const ExportPlan& plan, DatasetCounts* counts);
std::unique_ptr<DatasetWriter> MakeTilePairWriter(const ExportPlan& plan, DatasetCounts* counts);
std::unique_ptr<DatasetWriter> MakeMapPairWriter(const ExportPlan& plan, DatasetCounts* counts);

}  // namespace combmap::sim::exporting
