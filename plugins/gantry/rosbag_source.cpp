#include "rosbag_source.hpp"
#include "combmap/tile_bounds.hpp"

#include <fmt/format.h>

#include "scan_pairing.hpp"

#include <algorithm>
#include <iostream>
#include <map>
#include <numeric>
#include <stdexcept>

namespace combmap::gantry {

bool RosbagSource::Options::IsValid(std::string* error) const {
  if (bag.empty()) {
    *error = "bag = '' must name the ROS 1 bag to read";
    return false;
  }
  if (image_topic.empty() || position_topic.empty()) {
    *error = "image_topic and position_topic must not be empty";
    return false;
  }
  return camera.IsValid(error) && burst.IsValid(error);
}

StageInfo RosbagSource::Info() {
  return {.name = "gantry.rosbag",
          .summary = "recorded scans from a ROS 1 bag of camera images and gantry positions",
          .yaml_example = "id: gantry\n"
                          "stage: gantry.rosbag\n"
                          "params: {bag: recordings/hive2.bag, scale_mm_per_px: 0.033, undistort: true}",
          .outputs = {kTile}};
}

RosbagSource::RosbagSource(const Options& options, const StageContext& context)
    : options_(options), context_(context), season_days_(context.season_epoch_unix_s), file_(context.Resolve(options.bag)) {
  reader_ = std::make_unique<bag::BagReader>(file_.string());
  Plan();
  reader_->OpenImages(options_.image_topic);
}

RosbagSource::~RosbagSource() = default;

void RosbagSource::Plan() {
  auto require_topic = [&](const std::string& topic, const char* param) {
    if (reader_->TopicType(topic).empty()) {
      const auto topics = reader_->Topics();
      throw std::runtime_error(fmt::format("{}: {} '{}' is not in the bag (its topics: {})", file_.string(), param, topic,
                                           topics.empty() ? "none" : fmt::format("{}", fmt::join(topics, ", "))));
    }
  };
  require_topic(options_.image_topic, "image_topic");
  require_topic(options_.position_topic, "position_topic");

  if (options_.camera.undistort) {
    if (options_.camera_info_topic.empty()) {
      undistorter_.emplace(options_.camera.camera_matrix, options_.camera.distortion_coeffs);
    } else {
      require_topic(options_.camera_info_topic, "camera_info_topic");
      const auto cal = reader_->ReadCameraInfo(options_.camera_info_topic);
      if (!cal || cal->K.size() != 9 || cal->D.empty()) {
        throw std::runtime_error(fmt::format("{}: camera_info_topic '{}' has no usable K and D", file_.string(),
                                             options_.camera_info_topic));
      }
      undistorter_.emplace(cal->K, cal->D);
    }
  }

  auto positions = reader_->ReadPositions(options_.position_topic);
  std::stable_sort(positions.begin(), positions.end(),
                   [](const bag::Position& a, const bag::Position& b) { return a.stamp_s < b.stamp_s; });
  const double to_mm = options_.position_units == "m" ? 1000.0 : 1.0;

  std::vector<bag::Marker> markers;
  if (!options_.scan_start_topic.empty()) {
    require_topic(options_.scan_start_topic, "scan_start_topic");
    markers = reader_->ReadMarkers(options_.scan_start_topic);
    std::stable_sort(markers.begin(), markers.end(),
                     [](const bag::Marker& a, const bag::Marker& b) { return a.stamp_s < b.stamp_s; });
    for (std::size_t k = 0; k < markers.size(); ++k) {
      scans_.push_back({markers[k].seq ? static_cast<std::int64_t>(*markers[k].seq)
                                       : options_.first_scan_id + static_cast<std::int64_t>(k)});
    }
  }

  const auto stamps = reader_->ReadImageStamps(options_.image_topic);
  plan_.resize(stamps.size());
  int last_scan = -1;
  std::vector<bool> scan_ended;  // a scan whose images resumed after another scan's
  for (std::size_t i = 0; i < stamps.size(); ++i) {
    Planned& p = plan_[i];
    p.stamp_s = stamps[i];
    if (markers.empty()) {
      if (i == 0 || p.stamp_s - stamps[i - 1] > options_.scan_gap_s) {
        scans_.push_back({options_.first_scan_id + static_cast<std::int64_t>(scans_.size())});
      }
      p.scan = static_cast<int>(scans_.size()) - 1;
    } else {
      // The last scan start at or before the image.
      const auto after = std::upper_bound(markers.begin(), markers.end(), p.stamp_s,
                                          [](double t, const bag::Marker& m) { return t < m.stamp_s; });
      p.scan = static_cast<int>(after - markers.begin()) - 1;
      if (p.scan < 0) {
        p.skipped = "skipped_before_scan_start";
        continue;
      }
    }
    scan_ended.resize(scans_.size(), false);
    if (last_scan >= 0 && p.scan != last_scan) scan_ended[static_cast<std::size_t>(last_scan)] = true;
    if (scan_ended[static_cast<std::size_t>(p.scan)]) {
      p.skipped = "skipped_out_of_order";
      continue;
    }
    last_scan = p.scan;
    const bag::Position* best = NearestInTime(positions, p.stamp_s, options_.position_tolerance_s);
    if (!best) {
      p.skipped = "skipped_no_position";
      continue;
    }
    p.position_mm = {best->x * to_mm, best->y * to_mm};
  }

  for (int s = 0; s < static_cast<int>(scans_.size()); ++s) expected_ += static_cast<std::int64_t>(PlaceStops(s));

  std::map<std::string, int> skipped;
  for (const auto& p : plan_) {
    if (!p.skipped.empty()) ++skipped[p.skipped];
  }
  for (const auto& [metric, n] : skipped) {
    const char* why = metric == "skipped_no_position"         ? "have no position within position_tolerance_s"
                      : metric == "skipped_before_scan_start" ? "come before the first scan start"
                      : metric == "skipped_short_burst"       ? "are stops of fewer than burst_min_frames frames (taken while moving?)"
                                                              : "belong to a scan that had already ended";
    context_.Warn(fmt::format("{}: {} of {} images on '{}' {}; they are skipped", file_.string(), n, plan_.size(), options_.image_topic, why));
  }
}

std::size_t RosbagSource::PlaceStops(int s) {
  // The scan's stops: each usable image its own, or with grouping the consecutive ones at one position.
  std::vector<std::vector<Planned*>> stops;
  for (auto& p : plan_) {
    if (p.scan != s || !p.skipped.empty()) continue;
    if (stops.empty() || !options_.burst.grouped() || !options_.burst.SameStop(stops.back().front()->position_mm, p.position_mm)) {
      stops.emplace_back();
    }
    stops.back().push_back(&p);
  }
  // Stops of fewer than burst_min_frames frames (taken while moving) are not tiles.
  std::erase_if(stops, [&](const std::vector<Planned*>& stop) {
    const bool short_stop = static_cast<int>(stop.size()) < options_.burst.burst_min_frames;
    if (short_stop)
      for (Planned* p : stop) p->skipped = "skipped_short_burst";
    return short_stop;
  });
  std::vector<Eigen::Vector2d> positions_mm;
  for (const auto& stop : stops) positions_mm.push_back(stop.front()->position_mm);
  const auto places = GridOfScan(positions_mm, options_.grid_tolerance_mm);
  for (std::size_t k = 0; k < stops.size(); ++k) {
    for (Planned* p : stops[k]) {
      p->tile_index = places[k].tile_index;
      p->grid_col = places[k].grid_col;
      p->grid_row = places[k].grid_row;
      p->position_mm = stops[k].front()->position_mm;
      p->stop_stamp_s = stops[k].front()->stamp_s;
      p->last_of_stop = p == stops[k].back();
    }
  }
  return stops.size();
}

void RosbagSource::CountSkip(const std::string& metric, bool whole_tile) {
  context_.metrics->Add(metric, 1);
  if (!whole_tile) {
    context_.metrics->Add("burst_frames_skipped", 1);
    return;
  }
  context_.metrics->Add("tiles_skipped", 1);
  if (current_ >= 0) ++boundary_.tiles_skipped;
}

bool RosbagSource::EmitStop(const Planned& p, SourceOutputs& out) {
  if (burst_.empty()) {
    // Ungrouped, the image's own skip counted the tile.
    if (options_.burst.grouped()) {
      context_.Warn(fmt::format("{}: no frame of the stop at {:.9f} s on '{}' can be used; tile skipped", file_.string(),
                                p.stop_stamp_s, options_.image_topic));
      CountSkip("skipped_empty_burst");
    }
    return false;
  }
  if (options_.burst.grouped()) context_.metrics->Add("burst_frames", static_cast<double>(burst_.size()));
  const double time_days = season_days_.Of(p.stop_stamp_s, context_);
  Tile tile;
  tile.scan_id = boundary_.scan_id;
  tile.side = options_.side;
  tile.time_days = time_days;
  tile.tile_index = p.tile_index;
  tile.grid_row = p.grid_row;
  tile.grid_col = p.grid_col;
  tile.camera_position_mm = p.position_mm;
  tile.scale_mm_per_px = options_.scale_mm_per_px;
  cv::Mat image = burst_.Fuse(options_.burst.fuse.fusion());
  tile.image = undistorter_ ? undistorter_->Apply(image) : std::move(image);
  out.SetKey(tile.key());
  out.Emit(kTile, std::move(tile));
  if (boundary_.tiles_emitted++ == 0) boundary_.time_days = time_days;  // the first tile's time
  context_.metrics->Add("tiles_emitted", 1);
  return true;
}

bool RosbagSource::Next(SourceOutputs& out) {
  while (next_ < plan_.size()) {
    const Planned& p = plan_[next_];
    // Images skipped as out of order or before the first scan start end no scan.
    const bool in_a_scan = p.scan >= 0 && p.skipped != "skipped_out_of_order";
    if (current_ >= 0 && in_a_scan && p.scan != current_) {
      out.EndScan(boundary_);
      current_ = -1;
      return true;  // this image is planned again by the next call
    }
    ++next_;
    if (current_ < 0 && in_a_scan) {
      current_ = p.scan;
      boundary_ = {scans_[static_cast<std::size_t>(p.scan)].scan_id, options_.side, season_days_.Of(p.stamp_s, context_), 0, 0};
    }
    cv::Mat image;
    double stamp_s = 0;
    std::string error;
    if (!reader_->NextImage(&image, &stamp_s, &error)) {
      throw std::runtime_error(file_.string() + ": the bag has fewer images than its first pass found");
    }
    if (!p.skipped.empty()) {
      CountSkip(p.skipped, p.skipped != "skipped_short_burst");  // frames taken in transit are no tiles
      continue;
    }
    // An image that cannot be used is reported and skipped, or stops a strict run.
    const bool whole_tile = !options_.burst.grouped();
    auto skip_image = [&](const std::string& reason, const char* metric) {
      const std::string what =
          fmt::format("{}: image at {:.9f} s on '{}': {}", file_.string(), stamp_s, options_.image_topic, reason);
      if (options_.strict) throw std::runtime_error(what);
      context_.Warn(fmt::format("{}; {} skipped", what, whole_tile ? "tile" : "burst frame"));
      CountSkip(metric, whole_tile);
    };
    if (image.empty()) {
      skip_image(error, "skipped_corrupt_image");
    } else if (const auto problem = TileGeometryProblem(image.cols, image.rows, options_.scale_mm_per_px);
               !problem.empty()) {
      skip_image(problem, "skipped_bad_geometry");
    } else {
      burst_.Add(std::move(image), fmt::format("{}: image at {:.9f} s on '{}'", file_.string(), stamp_s, options_.image_topic));
    }
    if (p.last_of_stop && EmitStop(p, out)) return true;
  }
  if (current_ >= 0) {
    out.EndScan(boundary_);
    current_ = -1;
    return true;
  }
  return false;
}

}  // namespace combmap::gantry
