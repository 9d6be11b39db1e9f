#pragma once
// The folder recording format (docs/recordings.md) that gantry.record_folder and gantry.live write
// and gantry.folder and combmap_bench_map --replay read: tile images beside a manifest CSV with
// one row per tile,
//
//   scan,side,time_days,tile,grid_row,grid_col,x_mm,y_mm,scale_mm_per_px,path,time_utc
//   0,0,0.3750347222222222,0,0,0,12.5,8.25,0.067,scan_000000/tile_0000.png,2026-05-01T09:00:03.000Z
//
// `path` is relative to the manifest's directory. Numbers are written in the shortest form that
// reads back to the same double, so a recording round-trips exactly. `time_utc` (the season epoch
// + time_days) is for people and other tools; the reader does not need it.

#include <cstdint>
#include <filesystem>
#include <istream>
#include <optional>
#include <string>
#include <vector>

#include "combmap/tile.hpp"

namespace combmap::recording {

inline constexpr const char* kManifestFileName = "manifest.csv";

// A manifest row: every Tile field but the image, and where the image is.
struct ManifestRow {
  std::int64_t scan_id = 0;
  int side = 0;
  double time_days = 0;
  int tile_index = 0;
  int grid_row = 0;
  int grid_col = 0;
  double x_mm = 0;
  double y_mm = 0;
  double scale_mm_per_px = 0;
  std::string path;  // relative to the manifest's directory

  static ManifestRow Of(const Tile& tile, std::string path);
  Tile ToTile() const;  // without the image
};

// One data line of a manifest: the row, or why the line does not parse.
struct ManifestLine {
  int line = 0;  // 1-based line number in the file (the header is line 1)
  std::optional<ManifestRow> row;
  std::string error;
};

// Reads every data line (blank lines are skipped). Columns are found by the header's names, so
// their order is free and extra columns are ignored. Throws std::runtime_error, naming
// file:line, when the file cannot be read or the header lacks a column.
std::vector<ManifestLine> ReadManifest(const std::filesystem::path& file);
// The same from a stream; `file` names it in messages (the fuzz target reads bytes this way).
std::vector<ManifestLine> ReadManifest(std::istream& in, const std::filesystem::path& file);

// The header line and a data line, each with its newline.
std::string ManifestHeaderLine();
// `epoch_unix_s`: the season epoch time_days counts from (StageContext::season_epoch_unix_s).
std::string ManifestRowLine(const ManifestRow& row, double epoch_unix_s);

}  // namespace combmap::recording
