#pragma once
// gantry.live — the real gantry as a source: drives the XY table over its serial link along the
// snake path of a scan region, grabs a camera frame at every stop and emits it as a Tile at the
// position the table reports, then an end of scan; repeats for `scans` scans (docs/live-gantry.md).
//
//   - id: gantry
//     stage: gantry.live
//     params: {device: /dev/ttyUSB0, capture: "0", side: 0, scan_region_mm: [0, 0, 420, 220],
//              scale_mm_per_px: 0.067, overlap: 0.73, scans: 4, scan_interval_s: 3600,
//              record_folder: recordings/side0}

#include <chrono>
#include <fstream>
#include <memory>
#include <opencv2/videoio.hpp>
#include <string>
#include <vector>

#include "combmap/sim/simulator.hpp"
#include "combmap/stage.hpp"
#include "season_days.hpp"
#include "xy_table_link.hpp"

namespace combmap::gantry {

// The stops of a scan come from sim::SnakePath, the path the simulator plans too.
using sim::SnakePath;

class LiveGantry final : public Source {
 public:
  struct Options {
    std::string device = "/dev/ttyUSB0";
    std::string capture = "0";
    int side = 0;
    std::vector<double> scan_region_mm = {0, 0, 420, 220};
    std::vector<double> fov_mm;  // empty: the image size times scale_mm_per_px
    double scale_mm_per_px = 0.067;
    double overlap = 0.73;
    double speed_mm_s = 40;
    double accel_mm_s2 = 20;
    double tolerance_mm = 0.1;
    double poll_s = 0.1;
    double move_slack_s = 10;
    double settle_s = 0.5;
    int discard_frames = 0;
    int scans = 1;
    double scan_interval_s = 0;
    int first_scan_id = 0;
    double timeout_s = 0.5;
    int retries = 3;
    double reconnect_s = 60;
    double reconnect_wait_s = 0.25;
    std::vector<double> travel_mm = {580, 610};
    std::string record_folder;
    template <class V> void VisitParams(V&& v) {
      v("device", device, Param().Doc("serial device of the XY table (tty path)"));
      v("capture", capture,
        Param().Doc("camera: a device index (\"0\") or anything cv::VideoCapture opens (file, URL, image "
                    "sequence pattern like frames/%04d.png)"));
      v("side", side, Param().Min(0).Max(1).Doc("comb side this gantry faces"));
      v("scan_region_mm", scan_region_mm,
        Param().Unit("mm").Size(4).Min(0).Max(10000).Doc("x_min y_min x_max y_max the camera centre covers, table frame"));
      v("fov_mm", fov_mm,
        Param().Unit("mm").Above(0).Max(1000).Doc("tile field of view, width height; empty: image size x scale_mm_per_px"));
      v("scale_mm_per_px", scale_mm_per_px, Param().Unit("mm/px").Above(0).Max(1).Doc("pixel size on the comb"));
      v("overlap", overlap, Param().Min(0).Max(0.95).Doc("overlap of neighbouring tiles, share of the field of view"));
      v("speed_mm_s", speed_mm_s, Param().Unit("mm/s").Above(0).Max(40).Doc("travel speed of each axis"));
      v("accel_mm_s2", accel_mm_s2,
        Param().Unit("mm/s^2").Above(0).Max(100).Doc("the table's acceleration (firmware setting): the stage "
                                                     "waits the travel time it implies before polling"));
      v("tolerance_mm", tolerance_mm,
        Param().Unit("mm").Above(0).Max(10).Doc("a stop is reached when the reported position is this close on each axis"));
      v("poll_s", poll_s, Param().Unit("s").Above(0).Max(10).Doc("interval of position polls while a move finishes"));
      v("move_slack_s", move_slack_s,
        Param().Unit("s").Min(0).Max(600).Doc("how much longer than its planned travel time a move may take"));
      v("settle_s", settle_s, Param().Unit("s").Min(0).Max(60).Doc("wait at a stop before the frame is grabbed (vibration)"));
      v("discard_frames", discard_frames,
        Param().Min(0).Max(100).Doc("frames dropped after settling (a camera's queue holds frames taken in motion)"));
      v("scans", scans, Param().Min(0).Max(1000000).Doc("scans to take; 0 = until the run is stopped"));
      v("scan_interval_s", scan_interval_s, Param().Unit("s").Min(0).Max(1e7).Doc("from the start of one scan to the next"));
      v("first_scan_id", first_scan_id,
        Param().Min(0).Doc("scan id of the first scan; a recording appended to, or a resumed map, continues after "
                           "its last scan if that is later"));
      v("timeout_s", timeout_s, Param().Unit("s").Above(0).Max(60).Doc("wait for the table's reply to one command"));
      v("retries", retries, Param().Min(0).Max(100).Doc("tries after the first when a reply is missing, short or garbled"));
      v("reconnect_s", reconnect_s,
        Param().Unit("s").Min(0).Max(86400).Doc("a dead link (every try failed, or the device vanished) is reopened "
                                                "for this long before the run fails; 0 = fail at once"));
      v("reconnect_wait_s", reconnect_wait_s,
        Param().Unit("s").Above(0).Max(60).Doc("first wait before reopening a dead link; doubles after each failed "
                                               "reopen, up to 5 s"));
      v("travel_mm", travel_mm, Param().Unit("mm").Size(2).Above(0).Max(10000).Doc("travel of the X and Y axes"));
      v("record_folder", record_folder,
        Param().Doc("if set: every frame as PNG plus manifest.csv (the format gantry.folder reads), appended; "
                    "relative to the pipeline"));
    }
    bool IsValid(std::string* error) const;
  };
  static constexpr Output<Tile> kTile{"tile", "a camera frame at a stop of the snake path, with the table's position"};
  static StageInfo Info();

  // Opens the table's link and the camera; throws std::runtime_error naming what failed.
  LiveGantry(const Options& options, const StageContext& context);
  ~LiveGantry() override;
  bool Next(SourceOutputs& out) override;
  std::optional<std::int64_t> ExpectedMessages() const override;
  // A resumed run: the map holds scans up to scan_id, so the next scan taken is scan_id + 1.
  void SkipThroughScan(std::int64_t scan_id) override;
  void Close() override;

 private:
  // Moves to the stop and returns the position reported there.
  xy_table::Position MoveTo(double x_mm, double y_mm);
  // Sends a command; a dead link is reopened with backoff for up to reconnect_s (Reconnect).
  xy_table::Position Send(const xy_table::Command& command);
  xy_table::Position Reconnect(const xy_table::Command& command, const std::string& failure);
  // The scan after the last one of the recording this run appends to (0 without one).
  std::int64_t ScanAfterRecording() const;
  cv::Mat Grab(int tile_index);
  void Record(const Tile& tile);
  // Sleeps, waking to check for a stop request; false if the run was stopped.
  bool SleepFor(double seconds) const;
  std::int64_t scan_id() const { return first_scan_id_ + scan_; }

  Options options_;
  StageContext context_;
  SeasonDays season_days_;    // the wall clock as time_days
  std::string capture_name_;  // as opened, for messages
  std::unique_ptr<xy_table::Link> link_;
  cv::VideoCapture capture_;
  sim::TileGrid grid_;
  xy_table::Position position_;  // last reported
  std::int64_t first_scan_id_ = 0;  // of this run: first_scan_id, or after the recording / map
  int scan_ = 0;                 // scans done
  int tile_ = 0;                 // next stop in the scan
  double scan_time_days_ = 0;    // first tile of the running scan
  std::chrono::system_clock::time_point scan_start_{};
  std::filesystem::path record_dir_;
  std::ofstream manifest_;
};

}  // namespace combmap::gantry
