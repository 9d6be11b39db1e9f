#pragma once
// gantry.folder — a recording on disk as a source: tile images plus a manifest CSV
// (docs/recordings.md). Emits the tiles in manifest order and an end of scan whenever the scan
// id changes and at the end. A row that cannot be used (malformed, image missing or corrupt,
// a tile or scan that came before) is reported with manifest:line and the reason, counted, and
// skipped; with `strict: true` it stops the run instead. With burst_group_by: position the
// frames a camera took at one stop (consecutive rows at one position) make one tile, by
// burst_fuse (burst_grouping.hpp); a frame that cannot be used is skipped, the tile is made
// from the others.
//
//   - id: gantry
//     stage: gantry.folder
//     params: {manifest: recordings/2024-10-09/manifest.csv, undistort: false}

#include <set>
#include <utility>

#include "burst_grouping.hpp"
#include "combmap/stage.hpp"
#include "recording_camera.hpp"
#include "combmap/recording/manifest.hpp"

namespace combmap::gantry {

class FolderSource final : public Source {
 public:
  struct Options {
    std::string manifest;
    bool strict = false;
    UndistortOptions camera;
    BurstOptions burst;
    template <class V> void VisitParams(V&& v) {
      v("manifest", manifest, Param().Doc("the manifest CSV; relative to the pipeline file's directory"));
      v("strict", strict, Param().Doc("stop the run at the first unusable row instead of skipping it"));
      camera.VisitParams(v);
      burst.VisitParams(v);
    }
    bool IsValid(std::string* error) const;
  };
  static constexpr Output<Tile> kTile{"tile", "a recorded tile, image in grayscale"};
  static StageInfo Info();

  FolderSource(const Options& options, const StageContext& context);
  bool Next(SourceOutputs& out) override;
  std::optional<std::int64_t> ExpectedMessages() const override { return expected_; }

 private:
  // Counts and reports an unusable line (a whole tile, or one frame of a burst), or throws when strict.
  void Skip(int line, const std::string& metric, const std::string& reason, bool whole_tile = true);
  void EndScan(SourceOutputs& out);
  // One past the last line of the stop that starts at line index `first` (a row).
  std::size_t StopEnd(std::size_t first) const;
  // Whether the stop [first, end) has fewer than burst_min_frames lines.
  bool ShortStop(std::size_t first, std::size_t end) const;
  // Whether the stop's first row may start a tile (scan order, side, tile index, scale); reports it if not.
  bool AcceptTile(const recording::ManifestLine& ml, std::size_t frames);
  // The image of a row; empty (reported) when missing, corrupt or of a bad size.
  cv::Mat ReadFrame(const recording::ManifestLine& ml, bool whole_tile);
  // The usable frames of the stop [first, end); the others reported.
  StopBurst ReadStopFrames(std::size_t first, std::size_t end);
  // Reports and counts a stop of fewer than burst_min_frames frames.
  void SkipShortStop(const recording::ManifestLine& ml, std::size_t frames);

  Options options_;
  StageContext context_;
  std::filesystem::path manifest_;
  std::vector<recording::ManifestLine> lines_;
  std::size_t next_ = 0;
  std::optional<Undistorter> undistorter_;
  std::int64_t expected_ = 0;
  // The scan being emitted.
  bool in_scan_ = false;
  ScanBoundary scan_;
  std::set<int> tiles_of_scan_;
  std::set<std::int64_t> ended_scans_;
};

}  // namespace combmap::gantry
