#include "ros_live_source.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <stdexcept>

#include "scan_pairing.hpp"

namespace combmap::gantry {

namespace {

bool Compressed(const RosLiveSource::Options& o) {
  if (o.image_type != "auto") return o.image_type == "compressed";
  const std::string suffix = "/compressed";
  return o.image_topic.size() >= suffix.size() &&
         o.image_topic.compare(o.image_topic.size() - suffix.size(), suffix.size(), suffix) == 0;
}

template <class T>
void AppendInStampOrder(std::vector<T>* sorted, std::vector<T> more) {
  const auto middle = static_cast<std::ptrdiff_t>(sorted->size());
  sorted->insert(sorted->end(), more.begin(), more.end());
  std::stable_sort(sorted->begin() + middle, sorted->end(), [](const T& a, const T& b) { return a.stamp_s < b.stamp_s; });
  std::inplace_merge(sorted->begin(), sorted->begin() + middle, sorted->end(),
                     [](const T& a, const T& b) { return a.stamp_s < b.stamp_s; });
}

}  // namespace

bool RosLiveSource::Options::IsValid(std::string* error) const {
  if (image_topic.empty() || position_topic.empty()) {
    *error = "image_topic and position_topic must not be empty";
    return false;
  }
  return camera.IsValid(error);
}

StageInfo RosLiveSource::Info() {
  return {.name = "gantry.ros_live",
          .summary = "live scans from ROS 1 camera and pose topics, paired by time",
          .yaml_example = "id: gantry\n"
                          "stage: gantry.ros_live\n"
                          "params: {image_topic: /hive_2/xy_0/camera/image_mono/compressed, position_topic: /hive_2/xy_0/xy_position,\n"
                          "         scan_start_topic: /combmap/scan_start, scale_mm_per_px: 0.033}",
          .outputs = {kTile}};
}

RosLiveSource::RosLiveSource(const Options& options, const StageContext& context)
    : options_(options), context_(context), season_days_(context.season_epoch_unix_s) {
  if (options_.camera.undistort) undistorter_.emplace(options_.camera.camera_matrix, options_.camera.distortion_coeffs);
  const topics::TopicNames names{.image = options_.image_topic,
                                 .compressed = Compressed(options_),
                                 .position = options_.position_topic,
                                 .scan_start = options_.scan_start_topic};
  try {
    subscriber_ = std::make_unique<topics::TopicSubscriber>(options_.master_uri, names, options_.queue_size);
  } catch (const std::exception& e) {
    throw std::runtime_error(fmt::format("{} ({}): {}", context_.node_id, Info().name, e.what()));
  }
  context_.Note(fmt::format("subscribed to {} ({}) and {} on {}", options_.image_topic, names.compressed ? "sensor_msgs/CompressedImage" : "sensor_msgs/Image",
                           options_.position_topic, subscriber_->master_uri()));
}

RosLiveSource::~RosLiveSource() = default;

bool RosLiveSource::Next(SourceOutputs& out) {
  auto last_message = std::chrono::steady_clock::now();
  while (true) {
    if (!ready_.empty()) {
      auto item = std::move(ready_.front());
      ready_.pop_front();
      if (auto* boundary = std::get_if<ScanBoundary>(&item)) {
        out.EndScan(*boundary);
      } else {
        Tile& tile = std::get<Tile>(item);
        out.SetKey(tile.key());
        out.Emit(kTile, std::move(tile));
      }
      return true;
    }
    if (options_.scans > 0 && scans_emitted_ >= options_.scans) return false;
    if (auto scan = TakeCompletedScan(ended_)) {
      QueueScan(std::move(*scan));
      continue;
    }
    if (ended_) return false;
    if (context_.stop_requested()) {
      ended_ = true;
      continue;
    }
    if (Receive(0.2)) last_message = std::chrono::steady_clock::now();
    const std::chrono::duration<double> idle = std::chrono::steady_clock::now() - last_message;
    if (options_.idle_timeout_s > 0 && idle.count() >= options_.idle_timeout_s) ended_ = true;
  }
}

bool RosLiveSource::Receive(double wait_s) {
  topics::Received r = subscriber_->Take(wait_s);
  if (r.empty()) return false;
  for (auto& image : r.images) {
    if (image.stamp_s <= emitted_until_s_) {
      CountSkip("skipped_out_of_order", nullptr);  // its scan has been emitted already
      continue;
    }
    // One topic arrives in stamp order; an image that does not is put in its place.
    const auto at = std::upper_bound(images_.begin(), images_.end(), image.stamp_s,
                                     [](double t, const topics::ReceivedImage& i) { return t < i.stamp_s; });
    images_.insert(at, std::move(image));
  }
  const double to_mm = options_.position_units == "m" ? 1000.0 : 1.0;
  for (auto& p : r.positions) p = {p.stamp_s, p.x * to_mm, p.y * to_mm, p.z * to_mm};
  AppendInStampOrder(&positions_, std::move(r.positions));
  AppendInStampOrder(&scan_starts_, std::move(r.scan_starts));
  return true;
}

void RosLiveSource::DropImagesBeforeFirstScanStart(bool flushing) {
  // Before any scan start, images wait for one, unless the stream has ended.
  const double first = scan_starts_.empty() ? (flushing ? 1e300 : -1e300) : scan_starts_.front().stamp_s;
  while (!images_.empty() && images_.front().stamp_s < first) {
    CountSkip("skipped_before_scan_start", nullptr);
    images_.pop_front();
  }
}

std::optional<RosLiveSource::CompletedScan> RosLiveSource::TakeCompletedScan(bool flushing) {
  const bool by_scan_start = !options_.scan_start_topic.empty();
  if (by_scan_start) DropImagesBeforeFirstScanStart(flushing);
  // Images can come before the first scan start (topics arrive independently): they wait for it.
  if (images_.empty() || (by_scan_start && scan_starts_.empty())) return std::nullopt;
  CompletedScan scan;
  std::size_t end = images_.size();
  bool complete = flushing;
  if (by_scan_start) {
    // Scan starts with no image after them (before the next start) began empty scans: dropped.
    while (scan_starts_.size() >= 2 && scan_starts_[1].stamp_s <= images_.front().stamp_s) {
      scan_starts_.erase(scan_starts_.begin());
      ++scan_starts_used_;
    }
    if (scan_starts_.size() >= 2) {
      const double next = scan_starts_[1].stamp_s;
      end = static_cast<std::size_t>(
          std::find_if(images_.begin(), images_.end(), [&](const auto& i) { return i.stamp_s >= next; }) - images_.begin());
      complete = complete || end < images_.size();  // an image of the next scan has come
    }
    const auto& start = scan_starts_.front();
    scan.scan_id = start.seq ? static_cast<std::int64_t>(*start.seq) : options_.first_scan_id + scan_starts_used_;
  } else {
    for (std::size_t i = 1; i < images_.size(); ++i) {
      if (images_[i].stamp_s - images_[i - 1].stamp_s > options_.scan_gap_s) {
        end = i;
        complete = true;
        break;
      }
    }
    scan.scan_id = options_.first_scan_id + scans_emitted_;
  }
  if (!complete) return std::nullopt;
  // Poses arrive in stamp order too: once one is at or after the scan's last image, every pose
  // that could pair with the scan is here.
  if (!flushing && (positions_.empty() || positions_.back().stamp_s < images_[end - 1].stamp_s)) return std::nullopt;
  scan.images.assign(std::make_move_iterator(images_.begin()), std::make_move_iterator(images_.begin() + end));
  images_.erase(images_.begin(), images_.begin() + static_cast<std::ptrdiff_t>(end));
  if (by_scan_start && !scan_starts_.empty()) {
    scan_starts_.erase(scan_starts_.begin());
    ++scan_starts_used_;
  }
  emitted_until_s_ = scan.images.back().stamp_s;
  return scan;
}

void RosLiveSource::QueueScan(CompletedScan scan) {
  ScanBoundary boundary{scan.scan_id, options_.side, season_days_.Of(scan.images.front().stamp_s, context_), 0, 0};
  std::vector<Tile> tiles;
  std::vector<Eigen::Vector2d> positions_mm;
  for (auto& image : scan.images) {
    const bag::Position* pose = NearestInTime(positions_, image.stamp_s, options_.position_tolerance_s);
    if (!pose) {
      CountSkip("skipped_no_position", &boundary);
      continue;
    }
    // An image that cannot be used is reported and skipped, or stops a strict run.
    const std::string geometry_problem =
        image.mono.empty() ? std::string() : TileGeometryProblem(image.mono.cols, image.mono.rows, options_.scale_mm_per_px);
    if (image.mono.empty() || !geometry_problem.empty()) {
      const std::string what = fmt::format("image at {:.9f} s on '{}': {}", image.stamp_s, options_.image_topic,
                                           image.mono.empty() ? image.error : geometry_problem);
      if (options_.strict) throw std::runtime_error(fmt::format("{} ({}): {}", context_.node_id, Info().name, what));
      context_.Warn(fmt::format("{}; tile skipped", what));
      CountSkip(image.mono.empty() ? "skipped_corrupt_image" : "skipped_bad_geometry", &boundary);
      continue;
    }
    Tile tile;
    tile.scan_id = scan.scan_id;
    tile.side = options_.side;
    tile.time_days = season_days_.Of(image.stamp_s, context_);
    tile.camera_position_mm = {pose->x, pose->y};
    tile.scale_mm_per_px = options_.scale_mm_per_px;
    tile.image = undistorter_ ? undistorter_->Apply(image.mono) : std::move(image.mono);
    positions_mm.push_back(tile.camera_position_mm);
    tiles.push_back(std::move(tile));
  }
  const auto places = GridOfScan(positions_mm, options_.grid_tolerance_mm);
  for (std::size_t k = 0; k < tiles.size(); ++k) {
    tiles[k].tile_index = places[k].tile_index;
    tiles[k].grid_row = places[k].grid_row;
    tiles[k].grid_col = places[k].grid_col;
    if (k == 0) boundary.time_days = tiles[k].time_days;  // the first tile's time
    ready_.emplace_back(std::move(tiles[k]));
  }
  boundary.tiles_emitted = static_cast<int>(tiles.size());
  context_.metrics->Add("tiles_emitted", static_cast<double>(tiles.size()));
  ready_.emplace_back(boundary);
  ++scans_emitted_;
  // Older poses can pair with no image to come.
  const double keep_from = emitted_until_s_ - options_.position_tolerance_s;
  positions_.erase(positions_.begin(), std::find_if(positions_.begin(), positions_.end(),
                                                    [&](const bag::Position& p) { return p.stamp_s >= keep_from; }));
}

void RosLiveSource::CountSkip(const char* metric, ScanBoundary* boundary) {
  context_.metrics->Add(metric, 1);
  context_.metrics->Add("tiles_skipped", 1);
  if (boundary) ++boundary->tiles_skipped;
}

}  // namespace combmap::gantry
