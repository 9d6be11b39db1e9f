#pragma once
// `combmap map export --format sqlite`: a map and the snapshots before it as one SQLite file a
// researcher opens without combmap (sqlite3, Python, R, pandas). Tables and example queries:
// docs/map-data.md.

#include <filesystem>
#include <vector>

#include "combmap/map.hpp"

namespace combmap::cli {

struct MapSnapshotFile {
  std::filesystem::path file;
  CombMap map;
};

// `history` holds the maps after each scan up to and including `current` (oldest first);
// `epoch_unix_s` turns days into ISO-8601 UTC. Written under a temporary name and renamed.
void WriteMapSqlite(const std::filesystem::path& out, const std::vector<MapSnapshotFile>& history,
                    const MapSnapshotFile& current, double epoch_unix_s);

}  // namespace combmap::cli
