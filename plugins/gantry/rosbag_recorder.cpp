#include "rosbag_recorder.hpp"

#include "combmap/season_time.hpp"

#include <fmt/format.h>

#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

namespace combmap::gantry {

bool RosbagRecorder::Options::IsValid(std::string* error) const {
  if (bag.empty()) {
    *error = "bag = '' must name the bag file to write";
    return false;
  }
  if (image_topic.empty() || position_topic.empty()) {
    *error = "image_topic and position_topic must not be empty";
    return false;
  }
  return true;
}

StageInfo RosbagRecorder::Info() {
  return {.name = "gantry.record_rosbag",
          .summary = "records tiles into a ROS 1 bag of images and positions (read back by gantry.rosbag)",
          .yaml_example = "id: bag\n"
                          "stage: gantry.record_rosbag\n"
                          "inputs: {tile: gantry/tile}\n"
                          "params: {bag: recording.bag, compressed: true, position_units: m}",
          .inputs = {kTile},
          // Scan starts are written at a scan's first tile, so tiles must come in scan order.
          .scan_ordered = true};
}

RosbagRecorder::RosbagRecorder(const Options& options, const StageContext& context)
    : options_(options), context_(context) {}

// With the first tile (or at the end), not in the constructor: a resume that is refused must find
// the bag as it was (docs/runtime.md, "Resume").
void RosbagRecorder::OpenBag() {
  if (writer_) return;
  const auto file = context_.output_dir / options_.bag;
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path());
  writer_ = std::make_unique<bag::BagWriter>(file.string(), ParseBagCompression(options_.compression));
}

RosbagRecorder::~RosbagRecorder() = default;

void RosbagRecorder::Process(const Inputs& in, Outputs&) {
  const Tile& tile = *in.Get(kTile);
  OpenBag();
  // Real stamps: the season's epoch + time_days (gantry.rosbag with the same epoch reads time_days back).
  const double stamp_s = SeasonDaysToUnixSeconds(tile.time_days, context_.season_epoch_unix_s);
  if (!options_.scan_start_topic.empty() && last_scan_ != tile.scan_id) {
    if (tile.scan_id < 0 || tile.scan_id > std::numeric_limits<std::uint32_t>::max()) {
      throw std::runtime_error(fmt::format("scan id {} does not fit a std_msgs/Header seq", tile.scan_id));
    }
    writer_->WriteHeader(options_.scan_start_topic, stamp_s, static_cast<std::uint32_t>(tile.scan_id), options_.frame_id);
  }
  last_scan_ = tile.scan_id;
  const double scale = options_.position_units == "m" ? 1e-3 : 1.0;
  writer_->WritePose(options_.position_topic, stamp_s, tile.camera_position_mm.x() * scale,
                     tile.camera_position_mm.y() * scale, 0, options_.frame_id);
  if (options_.compressed) {
    std::vector<std::uint8_t> png;
    if (!cv::imencode(".png", tile.image, png)) throw std::runtime_error("cannot encode the tile as PNG");
    writer_->WriteCompressedImage(options_.image_topic, stamp_s, png, "mono8; png compressed", options_.frame_id);
  } else {
    writer_->WriteImage(options_.image_topic, stamp_s, tile.image, options_.frame_id);
  }
  context_.metrics->Add("tiles_written", 1);
}

void RosbagRecorder::Close() {
  OpenBag();  // a run without tiles still leaves its (empty) bag
  writer_->Close();
}

}  // namespace combmap::gantry
