#pragma once
// gantry.rosbag — a ROS 1 bag as a source (docs/recordings.md): camera images
// (sensor_msgs/Image mono8 or sensor_msgs/CompressedImage) and gantry positions
// (geometry_msgs/PoseStamped or PointStamped). Each image takes the position nearest in time
// within position_tolerance_s (else it is skipped and counted). Scans are split where the
// images pause for more than scan_gap_s, or at each message on scan_start_topic. A bag has no
// grid: a tile's grid row and column are the ranks of its y and x among the scan's positions
// (positions closer than grid_tolerance_mm share a row or column); its tile index is its place
// in the scan. time_days = (stamp − the pipeline's season_epoch) / 86400 s. With burst_group_by: position the frames
// the camera took at one stop (consecutive images of a scan at one position) make one tile,
// by burst_fuse (burst_grouping.hpp); grid and tile index then count stops. The ROS code is in
// ros/ (C++17).
//
//   - id: gantry
//     stage: gantry.rosbag
//     params: {bag: recordings/hive2.bag, scale_mm_per_px: 0.033, undistort: true}

#include <Eigen/Core>
#include <memory>

#include "burst_grouping.hpp"
#include "combmap/stage.hpp"
#include "recording_camera.hpp"
#include "ros_scan_options.hpp"
#include "season_days.hpp"
#include "ros/bag_io.hpp"

namespace combmap::gantry {

class RosbagSource final : public Source {
 public:
  struct Options : RosScanOptions {
    std::string bag;
    std::string image_topic = "/hive_2/xy_0/camera/image_mono/compressed";
    std::string position_topic = "/hive_2/xy_0/xy_position";
    std::string camera_info_topic;
    bool strict = false;
    UndistortOptions camera;
    BurstOptions burst;
    template <class V> void VisitParams(V&& v) {
      v("bag", bag, Param().Doc("the ROS 1 bag; relative to the pipeline file's directory"));
      v("image_topic", image_topic, Param().Doc("sensor_msgs/Image (mono8) or sensor_msgs/CompressedImage"));
      v("position_topic", position_topic, Param().Doc("geometry_msgs/PoseStamped or PointStamped, hive frame"));
      RosScanOptions::VisitParams(v);
      v("camera_info_topic", camera_info_topic,
        Param().Doc("with undistort: take K and D from this sensor_msgs/CameraInfo topic instead of the YAML"));
      v("strict", strict, Param().Doc("stop the run at an image that cannot be decoded instead of skipping it"));
      camera.VisitParams(v);
      burst.VisitParams(v);
    }
    bool IsValid(std::string* error) const;
  };
  static constexpr Output<Tile> kTile{"tile", "a recorded tile, image in grayscale"};
  static StageInfo Info();

  RosbagSource(const Options& options, const StageContext& context);
  ~RosbagSource() override;
  bool Next(SourceOutputs& out) override;
  std::optional<std::int64_t> ExpectedMessages() const override { return expected_; }

 private:
  // What the first pass over the bag decided for each image, in bag order.
  struct Planned {
    double stamp_s = 0;
    int scan = -1;        // index into scans_; -1: before the first scan start
    std::string skipped;  // metric name when the image is not used
    int tile_index = 0, grid_row = 0, grid_col = 0;
    Eigen::Vector2d position_mm{0, 0};
    bool last_of_stop = true;    // the stop's tile is made after this frame
    double stop_stamp_s = 0;     // the stop's first frame: the tile's time
  };
  struct PlannedScan {
    std::int64_t scan_id = 0;
  };
  void Plan();
  // Tile index, grid place and stop of every usable image of scan s; returns the number of stops.
  std::size_t PlaceStops(int s);
  void CountSkip(const std::string& metric, bool whole_tile = true);
  // The stop's tile from the frames read; false when none could be used (counted).
  bool EmitStop(const Planned& last, SourceOutputs& out);

  Options options_;
  StageContext context_;
  SeasonDays season_days_;  // bag stamps as time_days
  std::filesystem::path file_;
  std::unique_ptr<bag::BagReader> reader_;
  std::optional<Undistorter> undistorter_;
  std::vector<Planned> plan_;
  std::vector<PlannedScan> scans_;
  std::size_t next_ = 0;
  std::int64_t expected_ = 0;
  int current_ = -1;  // scan in progress, index into scans_
  ScanBoundary boundary_;
  StopBurst burst_;   // frames of the stop being read
};

}  // namespace combmap::gantry
