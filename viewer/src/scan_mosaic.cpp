#include "combmap/viewer/scan_mosaic.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace combmap::viewer {

namespace {

// Linear feathering: the product of two tents, 1 at the tile centre and falling to ~0 at its
// border; overlapping tiles are averaged with these weights.
cv::Mat FeatherWeights(cv::Size size) {
  cv::Mat wx(1, size.width, CV_32F), wy(size.height, 1, CV_32F);
  for (int i = 0; i < size.width; ++i)
    wx.at<float>(0, i) = std::min(i + 0.5f, size.width - i - 0.5f) / (0.5f * size.width);
  for (int i = 0; i < size.height; ++i)
    wy.at<float>(i, 0) = std::min(i + 0.5f, size.height - i - 0.5f) / (0.5f * size.height);
  return wy * wx;  // outer product
}

}  // namespace

MosaicBuilder::MosaicBuilder(double px_per_mm) : px_per_mm_(px_per_mm) {
  if (!(px_per_mm > 0)) throw std::invalid_argument(fmt::format("MosaicBuilder: px_per_mm = {} must be > 0", px_per_mm));
}

void MosaicBuilder::Add(const Tile& tile) {
  if (tile.image.empty() || !(tile.scale_mm_per_px > 0)) return;
  cv::Mat grey = tile.image;
  if (grey.channels() == 3) cv::cvtColor(tile.image, grey, cv::COLOR_BGR2GRAY);
  if (grey.depth() != CV_8U) grey.convertTo(grey, CV_8U);
  const double f = tile.scale_mm_per_px * px_per_mm_;
  Placed p;
  p.key = tile.key();
  p.size_mm = Eigen::Vector2d(grey.cols, grey.rows) * tile.scale_mm_per_px;
  p.top_left_mm = tile.camera_position_mm - 0.5 * p.size_mm;
  const cv::Size small(std::max(1, static_cast<int>(std::lround(grey.cols * f))),
                       std::max(1, static_cast<int>(std::lround(grey.rows * f))));
  if (small == grey.size()) p.image = grey.clone();
  // Area averaging only for strong reductions; down to half size bilinear is as smooth and ~10x faster.
  else cv::resize(grey, p.image, small, 0, 0, f < 0.5 ? cv::INTER_AREA : cv::INTER_LINEAR);
  tiles_.push_back(std::move(p));
  scan_id_ = tile.scan_id;
}

void MosaicBuilder::Place(const TilePositions& positions) {
  std::vector<Placed> placed;
  for (const TilePosition& t : positions.tiles) {
    auto it = std::find_if(tiles_.begin(), tiles_.end(), [&](const Placed& p) { return p.key == t.key; });
    if (it == tiles_.end()) continue;
    it->top_left_mm = t.camera_position_mm - 0.5 * it->size_mm;  // as Add places a tile at its position
    placed.push_back(std::move(*it));
  }
  tiles_ = std::move(placed);
}

void MosaicBuilder::Clear() {
  tiles_.clear();
  scan_id_.reset();
}

ScanMosaic MosaicBuilder::Build(int max_image_px) const {
  ScanMosaic m;
  if (tiles_.empty()) return m;
  Eigen::Vector2d lo = tiles_[0].top_left_mm, hi = lo;
  for (const auto& t : tiles_) {
    lo = lo.cwiseMin(t.top_left_mm);
    hi = hi.cwiseMax(t.top_left_mm + t.size_mm);
  }
  const Eigen::Vector2d span = hi - lo;
  m.px_per_mm = std::min(px_per_mm_, max_image_px / std::max({span.x(), span.y(), 1e-9}));
  m.origin_mm = lo;
  m.scan_id = scan_id_.value_or(-1);
  m.tiles = tiles();
  const double s = m.px_per_mm / px_per_mm_;
  // (the epsilon keeps an exact fit from gaining an uncovered column to rounding)
  const cv::Size size(std::max(1, static_cast<int>(std::ceil(span.x() * m.px_per_mm - 1e-6))),
                      std::max(1, static_cast<int>(std::ceil(span.y() * m.px_per_mm - 1e-6))));
  cv::Mat sum = cv::Mat::zeros(size, CV_32F), weight = cv::Mat::zeros(size, CV_32F);
  std::map<std::pair<int, int>, cv::Mat> weights;  // tiles of a scan share one size
  cv::Mat as_float;
  for (const auto& t : tiles_) {
    cv::Mat img = t.image;
    if (s < 1) cv::resize(t.image, img, cv::Size(), s, s, cv::INTER_AREA);
    const Eigen::Vector2d at = (t.top_left_mm - lo) * m.px_per_mm;
    cv::Rect roi(static_cast<int>(std::lround(at.x())), static_cast<int>(std::lround(at.y())), img.cols, img.rows);
    roi &= cv::Rect(0, 0, size.width, size.height);
    if (roi.empty()) continue;
    auto [it, fresh] = weights.try_emplace({img.cols, img.rows});
    if (fresh) it->second = FeatherWeights(img.size());
    const cv::Rect src(0, 0, roi.width, roi.height);
    img(src).convertTo(as_float, CV_32F);
    cv::accumulateProduct(as_float, it->second(src), sum(roi));
    cv::accumulate(it->second(src), weight(roi));
  }
  cv::Mat covered = weight > 1e-6f;
  cv::Mat blended;
  cv::divide(sum, cv::max(weight, 1e-6f), blended);
  blended.convertTo(m.image, CV_8U);
  m.image.setTo(255, ~covered);
  return m;
}

void WriteMosaic(const std::filesystem::path& png, const ScanMosaic& mosaic) {
  if (mosaic.empty()) throw std::runtime_error("cannot write an empty mosaic to " + png.string());
  if (png.has_parent_path()) std::filesystem::create_directories(png.parent_path());
  if (!cv::imwrite(png.string(), mosaic.image)) throw std::runtime_error("cannot write the mosaic " + png.string());
  auto json_path = png;
  json_path.replace_extension(".json");
  const nlohmann::json j = {{"origin_mm", {mosaic.origin_mm.x(), mosaic.origin_mm.y()}},
                            {"px_per_mm", mosaic.px_per_mm},
                            {"scan_id", mosaic.scan_id},
                            {"tiles", mosaic.tiles},
                            {"image", png.filename().string()}};
  std::ofstream out(json_path);
  out << j.dump(2) << "\n";
  if (!out) throw std::runtime_error("cannot write the mosaic geometry " + json_path.string());
}

ScanMosaic ReadMosaic(const std::filesystem::path& png) {
  auto json_path = png;
  json_path.replace_extension(".json");
  std::ifstream in(json_path);
  if (!in) {
    throw std::runtime_error(fmt::format("mosaic {}: its geometry file {} is missing (viewer.pictures writes both)",
                                         png.string(), json_path.string()));
  }
  ScanMosaic m;
  try {
    const auto j = nlohmann::json::parse(in);
    m.origin_mm = {j.at("origin_mm").at(0).get<double>(), j.at("origin_mm").at(1).get<double>()};
    m.px_per_mm = j.at("px_per_mm").get<double>();
    m.scan_id = j.at("scan_id").get<std::int64_t>();
    m.tiles = j.at("tiles").get<int>();
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(fmt::format("mosaic geometry {}: {}", json_path.string(), e.what()));
  }
  if (!(m.px_per_mm > 0)) throw std::runtime_error(fmt::format("mosaic geometry {}: px_per_mm must be > 0", json_path.string()));
  m.image = cv::imread(png.string(), cv::IMREAD_GRAYSCALE);
  if (m.image.empty()) throw std::runtime_error("mosaic " + png.string() + ": missing or not an image");
  return m;
}

}  // namespace combmap::viewer
