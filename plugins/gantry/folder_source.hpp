#pragma once
// gantry.folder — a recording on disk as a source: tile images plus a manifest CSV
// (docs/recordings.md). Emits the tiles in manifest order and an end of scan whenever the scan
// id changes and at the end. A row that cannot be used (malformed, image missing or corrupt,
// a tile or scan that came before) is reported with manifest:line and the reason, counted, and
// skipped; with `strict: true` it stops the run instead.
//
//   - id: gantry
//     stage: gantry.folder
//     params: {manifest: recordings/2024-10-09/manifest.csv, undistort: false}

#include <set>
#include <utility>

#include "combmap/stage.hpp"
#include "recording_camera.hpp"
#include "recording_manifest.hpp"

namespace combmap::gantry {

class FolderSource final : public Source {
 public:
  struct Options {
    std::string manifest;
    bool strict = false;
    UndistortOptions camera;
    template <class V> void VisitParams(V&& v) {
      v("manifest", manifest, Param().Doc("the manifest CSV; relative to the pipeline file's directory"));
      v("strict", strict, Param().Doc("stop the run at the first unusable row instead of skipping it"));
      camera.VisitParams(v);
    }
    bool IsValid(std::string* error) const;
  };
  static constexpr Output<Tile> kTile{"tile", "a recorded tile, image in grayscale"};
  static StageInfo Info();

  FolderSource(const Options& options, const StageContext& context);
  bool Next(SourceOutputs& out) override;
  std::optional<std::int64_t> ExpectedMessages() const override { return expected_; }

 private:
  // Counts and reports an unusable line, or throws when strict.
  void Skip(int line, const std::string& metric, const std::string& reason);
  void EndScan(SourceOutputs& out);

  Options options_;
  StageContext context_;
  std::filesystem::path manifest_;
  std::vector<ManifestLine> lines_;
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
