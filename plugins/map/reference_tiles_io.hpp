#pragma once
// The map's reference images (map_builder.hpp: the latest image of each tile index at its
// registered position) saved next to the map history, so that `combmap run --resume` correlates
// the next scan with exactly what an uninterrupted run would. One file, rewritten atomically
// after every scan: magic "CMREFS01", int64 scan id, uint32 count, then per tile index int32
// index, 2 x float64 position (mm), uint32 byte count and the thumbnail as PNG.

#include <cstdint>
#include <filesystem>
#include <optional>

#include "map_builder.hpp"

namespace combmap::map {

void WriteReferenceTiles(const std::filesystem::path& path, std::int64_t scan_id, const ReferenceTiles& references);

// nullopt when the file is missing; throws std::runtime_error naming the path when it is not a
// reference file or is cut short.
struct SavedReferences {
  std::int64_t scan_id = 0;
  ReferenceTiles references;
};
std::optional<SavedReferences> ReadReferenceTiles(const std::filesystem::path& path);

}  // namespace combmap::map
