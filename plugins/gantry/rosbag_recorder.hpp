#pragma once
// gantry.record_rosbag — a sink: records tiles into a ROS 1 bag that gantry.rosbag reads back
// (docs/recordings.md): per tile a position (geometry_msgs/PoseStamped) and an image
// (sensor_msgs/CompressedImage as PNG, or sensor_msgs/Image mono8) with the same stamp, real
// time: the pipeline's season_epoch + time_days * 86400 s, and a std_msgs/Header whose seq is the scan id at each scan's first
// tile. Both image forms are lossless. `combmap recording to-bag` runs gantry.folder into it.
//
//   - id: bag
//     stage: gantry.record_rosbag
//     inputs: {tile: gantry/tile}
//     params: {bag: recording.bag, compressed: true, position_units: m}

#include <memory>
#include <optional>

#include "combmap/stage.hpp"
#include "ros/bag_io.hpp"

namespace combmap::gantry {

class RosbagRecorder final : public Stage {
 public:
  struct Options {
    std::string bag = "recording.bag";
    std::string image_topic = "/hive_2/xy_0/camera/image_mono/compressed";
    std::string position_topic = "/hive_2/xy_0/xy_position";
    std::string scan_start_topic = "/combmap/scan_start";
    std::string position_units = "m";
    bool compressed = true;
    std::string compression = "none";
    std::string frame_id = "hive";
    template <class V> void VisitParams(V&& v) {
      v("bag", bag, Param().Doc("bag file; relative to the run's output directory"));
      v("image_topic", image_topic, Param().Doc("topic of the images"));
      v("position_topic", position_topic, Param().Doc("topic of the camera positions (geometry_msgs/PoseStamped)"));
      v("scan_start_topic", scan_start_topic,
        Param().Doc("a std_msgs/Header with seq = scan id at each scan's first tile; empty: none"));
      v("position_units", position_units, Param().OneOf({"m", "mm"}).Doc("unit of the positions written"));
      v("compressed", compressed, Param().Doc("sensor_msgs/CompressedImage (PNG) instead of sensor_msgs/Image (mono8)"));
      v("compression", compression, Param().OneOf({"none", "lz4", "bz2"}).Doc("bag chunk compression"));
      v("frame_id", frame_id, Param().Doc("frame_id of the positions and images"));
    }
    bool IsValid(std::string* error) const;
  };
  static constexpr Input<Tile> kTile{"tile", "a tile to record"};
  static StageInfo Info();

  RosbagRecorder(const Options& options, const StageContext& context);
  ~RosbagRecorder() override;
  void Process(const Inputs& in, Outputs& out) override;
  void Close() override;

 private:
  Options options_;
  StageContext context_;
  void OpenBag();
  std::unique_ptr<bag::BagWriter> writer_;
  std::optional<std::int64_t> last_scan_;
};

}  // namespace combmap::gantry
