#pragma once
// The three map pictures of docs/method.md §4.8, each with a legend and a millimetre scale bar:
//   spatial  — every position measurement, each cell's estimate and 3-sigma covariance ellipse,
//              the neighbour graph;
//   semantic — fill = predicted class, edge = last observed class, a black arc as long as the
//              confidence, LS (days since last observed, relative to the map time) and E
//              (entropy over states) per cell; cells unseen for forecast_after_days or more are
//              hatched: what they show is the filter's forecast;
//   debug    — the latest scan stitched under the map, each cell outlined in its class colour
//              with its number of observations, thick where this scan saw it.
// Pictures are BGR images in the hive frame's orientation: x to the right, y down.
//
//   cv::Mat semantic = combmap::viewer::RenderSemantic(map, options);
//   combmap::viewer::WritePng("pictures/semantic.png", semantic);

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <opencv2/core.hpp>
#include <string_view>

#include "combmap/map.hpp"
#include "combmap/viewer/picture_options.hpp"
#include "combmap/viewer/scan_mosaic.hpp"

namespace combmap::viewer {

enum class View { kSpatial, kSemantic, kDebug };
inline constexpr std::array<std::string_view, 3> kViewNames = {"spatial", "semantic", "debug"};
constexpr std::string_view ToString(View v) { return kViewNames[static_cast<int>(v)]; }
std::optional<View> ParseView(std::string_view name);

cv::Mat RenderSpatial(const CombMap& map, const PictureOptions& options);
cv::Mat RenderSemantic(const CombMap& map, const PictureOptions& options);
// `mosaic` may be null or empty (then the map is drawn on white and the legend says so). Cells
// whose last_seen_scan is `scan_id` are marked as seen in this scan.
cv::Mat RenderDebug(const CombMap& map, const ScanMosaic* mosaic, std::int64_t scan_id, const PictureOptions& options);
cv::Mat Render(View view, const CombMap& map, const ScanMosaic* mosaic, std::int64_t scan_id,
               const PictureOptions& options);

// The scan the debug view marks when none is known: the latest last_seen_scan of any cell (-1
// for an empty map).
std::int64_t LatestScanSeen(const CombMap& map);

// Writes a PNG, creating its directory; throws std::runtime_error naming the file on failure.
void WritePng(const std::filesystem::path& file, const cv::Mat& picture);

}  // namespace combmap::viewer
