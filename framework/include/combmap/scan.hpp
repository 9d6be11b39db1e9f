#pragma once
// Scan boundaries: a source announces each scan's end; stages that aggregate per scan (the map,
// counts, pictures) act on it.

#include <cstdint>

namespace combmap {

struct ScanBoundary {
  std::int64_t scan_id = 0;
  int side = 0;
  double time_days = 0;   // time of the scan's first tile
  int tiles_emitted = 0;  // tiles the source emitted for this scan
  int tiles_skipped = 0;  // tiles the source could not read (missing, corrupt)
};

}  // namespace combmap
