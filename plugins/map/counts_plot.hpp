#pragma once
// The thesis's Fig. 28 (counts per class over time, with the forecast) and Fig. 27 (how many
// cells were observed how often), as PNG.

#include <filesystem>
#include <vector>

#include "colony_counts_sink.hpp"

namespace combmap::map {

void PlotCounts(const std::vector<ColonyCountSink::Row>& rows, const std::vector<std::int64_t>& histogram,
                const std::filesystem::path& dir);

}  // namespace combmap::map
