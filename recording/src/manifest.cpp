#include "combmap/recording/manifest.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <stdexcept>

#include "combmap/csv.hpp"
#include "combmap/season_time.hpp"

namespace combmap::recording {

namespace {

constexpr std::array<const char*, 10> kColumns = {"scan",     "side", "time_days", "tile",
                                                  "grid_row", "grid_col", "x_mm", "y_mm",
                                                  "scale_mm_per_px", "path"};
enum Column { kScan, kSide, kTime, kTileIndex, kRow, kCol, kX, kY, kScale, kPath };

using csv::SplitRecord;
using csv::ParseNumber;
using csv::Trim;

}  // namespace

ManifestRow ManifestRow::Of(const Tile& t, std::string path) {
  return {t.scan_id,  t.side,  t.time_days, t.tile_index, t.grid_row, t.grid_col, t.camera_position_mm.x(),
          t.camera_position_mm.y(), t.scale_mm_per_px, std::move(path)};
}

Tile ManifestRow::ToTile() const {
  Tile t;
  t.scan_id = scan_id;
  t.side = side;
  t.time_days = time_days;
  t.tile_index = tile_index;
  t.grid_row = grid_row;
  t.grid_col = grid_col;
  t.camera_position_mm = {x_mm, y_mm};
  t.scale_mm_per_px = scale_mm_per_px;
  return t;
}

std::vector<ManifestLine> ReadManifest(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(fmt::format("{}: cannot open the manifest", file.string()));
  return ReadManifest(in, file);
}

std::vector<ManifestLine> ReadManifest(std::istream& in, const std::filesystem::path& file) {
  std::string text;
  std::vector<std::string> fields;
  int line = 0;
  std::array<int, kColumns.size()> index{};
  index.fill(-1);
  std::size_t needed = 0;  // fields a row must have to reach every column
  // The header: the first non-blank line.
  while (std::getline(in, text)) {
    ++line;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    if (line == 1) csv::DropByteOrderMark(&text);
    if (Trim(text).empty()) continue;
    SplitRecord(text, &fields);
    for (std::size_t f = 0; f < fields.size(); ++f) {
      for (std::size_t c = 0; c < kColumns.size(); ++c) {
        if (Trim(fields[f]) == kColumns[c] && index[c] < 0) index[c] = static_cast<int>(f);
      }
    }
    for (std::size_t c = 0; c < kColumns.size(); ++c) {
      if (index[c] < 0) {
        throw std::runtime_error(fmt::format("{}:{}: the header has no column '{}' (expected {})", file.string(), line,
                                             kColumns[c], fmt::join(kColumns, ",")));
      }
      needed = std::max(needed, static_cast<std::size_t>(index[c]) + 1);
    }
    break;
  }
  if (needed == 0) throw std::runtime_error(fmt::format("{}: the manifest is empty (no header line)", file.string()));

  std::vector<ManifestLine> lines;
  while (std::getline(in, text)) {
    ++line;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    if (Trim(text).empty()) continue;
    ManifestLine ml;
    ml.line = line;
    if (!SplitRecord(text, &fields)) {
      ml.error = "unterminated quoted field";
    } else if (fields.size() < needed) {
      ml.error = fmt::format("{} fields, the header needs {}", fields.size(), needed);
    } else {
      ManifestRow r;
      auto field = [&](Column c) -> const std::string& { return fields[static_cast<std::size_t>(index[c])]; };
      auto number = [&](Column c, auto* value) {
        if (ml.error.empty() && !ParseNumber(field(c), value)) {
          ml.error = fmt::format("column '{}' = '{}' is not a valid number", kColumns[c], field(c));
        }
      };
      number(kScan, &r.scan_id);
      number(kSide, &r.side);
      number(kTime, &r.time_days);
      number(kTileIndex, &r.tile_index);
      number(kRow, &r.grid_row);
      number(kCol, &r.grid_col);
      number(kX, &r.x_mm);
      number(kY, &r.y_mm);
      number(kScale, &r.scale_mm_per_px);
      r.path = Trim(field(kPath));
      if (ml.error.empty() && !(r.scale_mm_per_px > 0)) {
        ml.error = fmt::format("column 'scale_mm_per_px' = {} must be > 0", r.scale_mm_per_px);
      }
      if (ml.error.empty() && (r.side < 0 || r.tile_index < 0 || r.grid_row < 0 || r.grid_col < 0)) {
        ml.error = "columns 'side', 'tile', 'grid_row' and 'grid_col' must be >= 0";
      }
      if (ml.error.empty() && r.path.empty()) ml.error = "column 'path' is empty";
      if (ml.error.empty()) ml.row = std::move(r);
    }
    lines.push_back(std::move(ml));
  }
  return lines;
}

// time_utc is last and not among kColumns: time_days is the exact time and the only one read.
std::string ManifestHeaderLine() { return fmt::format("{},time_utc\n", fmt::join(kColumns, ",")); }

std::string ManifestRowLine(const ManifestRow& r, double epoch_unix_s) {
  // "{}" writes a double in its shortest round-trip form.
  return fmt::format("{},{},{},{},{},{},{},{},{},{},{}\n", r.scan_id, r.side, r.time_days, r.tile_index, r.grid_row,
                     r.grid_col, r.x_mm, r.y_mm, r.scale_mm_per_px, csv::Quote(r.path),
                     SeasonTimeUtc(r.time_days, epoch_unix_s));
}

}  // namespace combmap::recording
