#pragma once
// gantry.ros_live — live ROS 1 topics as a source (docs/ros-live.md): subscribes, through a ROS
// master, to a camera topic (sensor_msgs/Image in any encoding cv_bridge converts to mono8, or
// sensor_msgs/CompressedImage) and a pose topic (geometry_msgs/PoseStamped, the camera centre in
// the hive frame). Each image takes the pose nearest in time within position_tolerance_s (else it
// is skipped and counted), as gantry.rosbag does with a bag. Scans are split at each message on
// scan_start_topic (std_msgs/Header, seq = scan id) or where the images pause for more than
// scan_gap_s. A scan is emitted once it is complete: the first image of the next scan has come
// (each topic arrives in stamp order) and the poses have reached its last image; the last scan
// when the topics stay silent for idle_timeout_s or the run is stopped. Grid row and column are
// the ranks of the tiles' y and x in their scan; time_days = (header stamp − the pipeline's
// season_epoch) / 86400 s, as gantry.rosbag counts a bag's stamps.
//
//   - id: gantry
//     stage: gantry.ros_live
//     params: {image_topic: /hive_2/xy_0/camera/image_mono/compressed, position_topic: /hive_2/xy_0/xy_position,
//              scan_start_topic: /combmap/scan_start, scale_mm_per_px: 0.033}

#include <deque>
#include <memory>
#include <optional>
#include <variant>

#include "combmap/stage.hpp"
#include "recording_camera.hpp"
#include "ros_scan_options.hpp"
#include "ros/topic_io.hpp"
#include "season_days.hpp"

namespace combmap::gantry {

class RosLiveSource final : public Source {
 public:
  struct Options : RosScanOptions {
    std::string master_uri;
    std::string image_topic = "/hive_2/xy_0/camera/image_mono/compressed";
    std::string image_type = "auto";
    std::string position_topic = "/hive_2/xy_0/xy_position";
    int scans = 0;
    double idle_timeout_s = 0;
    int queue_size = 1000;
    bool strict = false;
    UndistortOptions camera;
    template <class V> void VisitParams(V&& v) {
      v("master_uri", master_uri, Param().Doc("ROS master (http://HOST:PORT); empty: $ROS_MASTER_URI, else http://localhost:11311"));
      v("image_topic", image_topic, Param().Doc("camera topic: sensor_msgs/Image or sensor_msgs/CompressedImage"));
      v("image_type", image_type,
        Param().OneOf({"auto", "raw", "compressed"})
            .Doc("raw: sensor_msgs/Image, compressed: sensor_msgs/CompressedImage, auto: compressed when the "
                 "topic ends in /compressed (image_transport's naming)"));
      v("position_topic", position_topic, Param().Doc("geometry_msgs/PoseStamped, the camera centre in the hive frame"));
      RosScanOptions::VisitParams(v);
      v("scans", scans, Param().Min(0).Max(1000000).Doc("scans to emit, then the stream ends; 0 = until stopped or idle"));
      v("idle_timeout_s", idle_timeout_s,
        Param().Unit("s").Min(0).Max(1e7).Doc("the stream ends after this long without a message; 0 = never"));
      v("queue_size", queue_size, Param().Min(1).Max(100000).Doc("messages roscpp holds per topic before its callback"));
      v("strict", strict, Param().Doc("stop the run at an image that cannot be converted instead of skipping it"));
      camera.VisitParams(v);
    }
    bool IsValid(std::string* error) const;
  };
  static constexpr Output<Tile> kTile{"tile", "a tile from the camera topic, image in grayscale"};
  static StageInfo Info();

  RosLiveSource(const Options& options, const StageContext& context);
  ~RosLiveSource() override;
  bool Next(SourceOutputs& out) override;

 private:
  // A completed scan's images, in stamp order, and its id.
  struct CompletedScan {
    std::int64_t scan_id = 0;
    std::vector<topics::ReceivedImage> images;
  };
  bool Receive(double wait_s);  // whether anything arrived
  std::optional<CompletedScan> TakeCompletedScan(bool flushing);
  void DropImagesBeforeFirstScanStart(bool flushing);
  void QueueScan(CompletedScan scan);
  void CountSkip(const char* metric, ScanBoundary* boundary);

  Options options_;
  StageContext context_;
  SeasonDays season_days_;  // header stamps as time_days
  std::unique_ptr<topics::TopicSubscriber> subscriber_;
  std::optional<Undistorter> undistorter_;
  std::deque<topics::ReceivedImage> images_;   // received, not yet in an emitted scan
  std::vector<bag::Position> positions_;       // stamp order
  std::vector<bag::Marker> scan_starts_;       // stamp order, not yet used
  double emitted_until_s_ = -1;                // stamp of the last image of the last emitted scan
  int scans_emitted_ = 0;
  std::int64_t scan_starts_used_ = 0;         // scan starts before scan_starts_.front()
  bool ended_ = false;                         // idle or stopped: what is left is flushed, then the end
  std::deque<std::variant<Tile, ScanBoundary>> ready_;
};

}  // namespace combmap::gantry
