#pragma once
// Map files (docs/map-format.md): one versioned binary snapshot of a CombMap per file, written
// atomically (temporary file, fsync, rename) so a crash never leaves a half-written map.

#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>

#include "combmap/export.hpp"
#include "combmap/map.hpp"

namespace combmap {

// 2: Cell::views; 3: CRC-32 per section, finite values; 4: Cell::detector_observations
inline constexpr int kMapFileVersion = 4;

class COMBMAP_API MapFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Writes `map` to `path` atomically; creates the parent directory. Throws MapFileError naming
// the path on any I/O failure (the previous file at `path`, if any, is left intact).
COMBMAP_API void WriteMapFile(const std::filesystem::path& path, const CombMap& map);

// Any file written the same way (temporary file, fsync, rename): readers see the old file or
// the new one, never a part. Throws MapFileError naming the path.
COMBMAP_API void WriteFileAtomically(const std::filesystem::path& path, const std::string& bytes);

// Reads a map file. Throws MapFileError naming the path and what is wrong (not a map file,
// unsupported version, truncated at which field, a section whose CRC-32 does not match, a value
// that is not finite) with the byte offset.
COMBMAP_API CombMap ReadMapFile(const std::filesystem::path& path);
// The same from bytes in memory; `label` starts every message ("map file 'x'").
COMBMAP_API CombMap ParseMapFile(const std::string& bytes, const std::string& label);
// What WriteMapFile writes.
COMBMAP_API std::string MapFileBytes(const CombMap& map);

// A run's map history: `dir/scan_<NNNNNN>.cmap` per merged scan (NNNNNN = CombMap::scans) and
// `dir/latest.cmap`. Returns the snapshot of the newest map whose time_days <= at_days (or the
// latest when at_days is empty). `path` may be a snapshot file or a history directory.
COMBMAP_API std::filesystem::path FindMapSnapshot(const std::filesystem::path& path,
                                                   std::optional<double> at_days = std::nullopt);

}  // namespace combmap
