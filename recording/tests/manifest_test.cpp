// The manifest CSV on its own: rows round-trip exactly, columns are found by name, and every
// row that does not parse says why while the rows around it are still read.
#include <doctest/doctest.h>

#include <sstream>
#include <stdexcept>

#include "combmap/recording/manifest.hpp"

using combmap::recording::ManifestHeaderLine;
using combmap::recording::ManifestRow;
using combmap::recording::ManifestRowLine;
using combmap::recording::ReadManifest;

namespace {
std::vector<combmap::recording::ManifestLine> Read(const std::string& text) {
  std::istringstream in(text);
  return ReadManifest(in, "rec/manifest.csv");
}
}  // namespace

TEST_CASE("a written row reads back to the same numbers bit for bit, and a path with a comma survives quoting") {
  ManifestRow row{.scan_id = 1234567890123, .side = 1, .time_days = 0.1 + 0.2, .tile_index = 89, .grid_row = 8,
                  .grid_col = 9, .x_mm = -1.0 / 3.0, .y_mm = 1e-17, .scale_mm_per_px = 0.067, .path = "scan 1/tile,89.png"};
  const auto lines = Read(ManifestHeaderLine() + ManifestRowLine(row, 1.7e9));
  REQUIRE(lines.size() == 1);
  REQUIRE(lines[0].row.has_value());
  const ManifestRow& back = *lines[0].row;
  CHECK(back.scan_id == row.scan_id);
  CHECK(back.side == 1);
  CHECK(back.time_days == row.time_days);  // exact: the shortest form that reads back
  CHECK(back.tile_index == 89);
  CHECK(back.grid_row == 8);
  CHECK(back.grid_col == 9);
  CHECK(back.x_mm == row.x_mm);
  CHECK(back.y_mm == row.y_mm);
  CHECK(back.scale_mm_per_px == row.scale_mm_per_px);
  CHECK(back.path == row.path);
  CHECK(lines[0].line == 2);
}

TEST_CASE("columns are found by their names in any order; extra columns are ignored") {
  const auto lines = Read("path,camera,scale_mm_per_px,y_mm,x_mm,grid_col,grid_row,tile,time_days,side,scan\n"
                          "a.png,left,0.05,2,1,3,4,5,0.5,1,7\n");
  REQUIRE(lines.size() == 1);
  REQUIRE(lines[0].row.has_value());
  CHECK(lines[0].row->scan_id == 7);
  CHECK(lines[0].row->tile_index == 5);
  CHECK(lines[0].row->grid_row == 4);
  CHECK(lines[0].row->x_mm == 1.0);
  CHECK(lines[0].row->path == "a.png");
}

TEST_CASE("each row that does not parse gives its line and reason; the rows around it are read") {
  const std::string header = "scan,side,time_days,tile,grid_row,grid_col,x_mm,y_mm,scale_mm_per_px,path\n";
  const auto lines = Read(header +
                          "0,0,0,0,0,0,0,0,0.067,a.png\n"
                          "0,0,zero,1,0,0,0,0,0.067,b.png\n"
                          "0,0,0,2,0,0,0,0,0,c.png\n"
                          "0,0,0,-3,0,0,0,0,0.067,d.png\n"
                          "\n"
                          "0,0,0,4,0,0,0,0,0.067,\n"
                          "0,0,0\n"
                          "0,0,0,5,0,0,0,0,0.067,\"f.png\n"
                          "0,0,0,6,0,0,0,0,0.067,g.png\n");
  REQUIRE(lines.size() == 8);
  CHECK(lines[0].row.has_value());
  CHECK(lines[1].error == "column 'time_days' = 'zero' is not a valid number");
  CHECK(lines[2].error == "column 'scale_mm_per_px' = 0 must be > 0");
  CHECK(lines[3].error == "columns 'side', 'tile', 'grid_row' and 'grid_col' must be >= 0");
  CHECK(lines[4].line == 7);  // the blank line 6 is skipped, not numbered away
  CHECK(lines[4].error == "column 'path' is empty");
  CHECK(lines[5].error == "3 fields, the header needs 10");
  CHECK(lines[6].error == "unterminated quoted field");
  REQUIRE(lines[7].row.has_value());
  CHECK(lines[7].row->tile_index == 6);
}

TEST_CASE("a manifest without a header line, or whose header lacks a column, is refused naming file and line") {
  CHECK_THROWS_WITH_AS(Read("\n\n"), "rec/manifest.csv: the manifest is empty (no header line)", std::runtime_error);
  CHECK_THROWS_WITH_AS(Read("\nscan,side,time_days,tile,grid_row,grid_col,x_mm,y_mm,path\n"),
                       doctest::Contains("rec/manifest.csv:2: the header has no column 'scale_mm_per_px'"),
                       std::runtime_error);
  CHECK_THROWS_WITH_AS(ReadManifest("/nonexistent/manifest.csv"), "/nonexistent/manifest.csv: cannot open the manifest",
                       std::runtime_error);
}
