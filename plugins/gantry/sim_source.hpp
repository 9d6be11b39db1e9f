#pragma once
// gantry.sim — the hive simulator as a source: the scans of one side (or both), tile by tile
// along the snake path, each with its ground truth, then an end of scan. Every parameter of the
// simulator (docs/simulator.md) is a parameter of this stage. With frames_per_stop > 1 the
// camera takes a burst at each stop while bees walk on; burst_fuse makes the stop's tile from it
// as the recorded sources do (burst_grouping.hpp), and the tile's ground truth is what the fused
// image shows (a cell counts as hidden where bees still cover it).
//
//   - id: gantry
//     stage: gantry.sim
//     params: {side: 0, season_days: 2, scans_per_day: 2, bee_coverage: 0.3, seed: 7}

#include <deque>
#include <future>

#include "burst_grouping.hpp"
#include "combmap/sim/simulator.hpp"
#include "combmap/stage.hpp"

namespace combmap::gantry {

class SimulatedGantry final : public Source {
 public:
  struct Options {
    int side = 0;         // -1: both sides, interleaved in time
    int max_scans = 0;    // 0: the whole season
    int prefetch_tiles = 2;
    sim::SimulatorOptions simulator;
    BurstFuseOptions burst;
    template <class V> void VisitParams(V&& v) {
      v("side", side, Param().Min(-1).Max(1).Doc("side to scan (0 or 1); -1 scans both"));
      v("max_scans", max_scans, Param().Min(0).Max(1000000).Doc("stop after this many scans; 0 = whole season"));
      v("prefetch_tiles", prefetch_tiles,
        Param().Min(0).Max(16).Doc("tiles rendered ahead on a worker thread while the graph works"));
      simulator.VisitParams(v);
      burst.VisitParams(v);
    }
    bool IsValid(std::string* error) const;
  };
  static constexpr Output<Tile> kTile{"tile", "a rendered tile with its ground truth"};
  static StageInfo Info();

  SimulatedGantry(const Options& options, const StageContext& context);
  ~SimulatedGantry() override;
  bool Next(SourceOutputs& out) override;
  std::optional<std::int64_t> ExpectedMessages() const override { return expected_; }
  void SkipThroughScan(std::int64_t scan_id) override;

 private:
  struct Job {
    std::size_t scan;  // index into scans_
    int tile;          // index into the plan's tiles
  };
  void Refill();
  // A stop's tile: frame 0, or its burst fused by burst_fuse.
  Tile RenderStop(const sim::ScanPlan& plan, int tile) const;

  Options options_;
  sim::HiveSimulator simulator_;
  std::vector<sim::ScanPlan> scans_;
  std::vector<Job> jobs_;  // every tile and end of scan (tile = -1), in order
  std::size_t next_job_ = 0;
  std::deque<std::pair<Job, std::shared_future<Tile>>> ahead_;
  std::int64_t expected_ = 0;
  int emitted_in_scan_ = 0;
  int skipped_in_scan_ = 0;
};

}  // namespace combmap::gantry
