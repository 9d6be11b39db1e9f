#include "combmap/viewer/map_pictures.hpp"

#include <algorithm>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

namespace combmap::viewer {

std::optional<View> ParseView(std::string_view name) {
  for (std::size_t i = 0; i < kViewNames.size(); ++i) {
    if (kViewNames[i] == name) return static_cast<View>(i);
  }
  return std::nullopt;
}

cv::Mat Render(View view, const CombMap& map, const ScanMosaic* mosaic, std::int64_t scan_id,
               const PictureOptions& options) {
  switch (view) {
    case View::kSpatial: return RenderSpatial(map, options);
    case View::kSemantic: return RenderSemantic(map, options);
    case View::kDebug: return RenderDebug(map, mosaic, scan_id, options);
  }
  throw std::logic_error("unknown view");
}

std::int64_t LatestScanSeen(const CombMap& map) {
  std::int64_t latest = -1;
  for (const Cell& c : map.cells) latest = std::max(latest, c.last_seen_scan);
  return latest;
}

void WritePng(const std::filesystem::path& file, const cv::Mat& picture) {
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path());
  // Level 1: the pictures are mostly flat colour, so fast compression loses little size.
  if (!cv::imwrite(file.string(), picture, {cv::IMWRITE_PNG_COMPRESSION, 1})) {
    throw std::runtime_error("cannot write the picture " + file.string());
  }
}

}  // namespace combmap::viewer
