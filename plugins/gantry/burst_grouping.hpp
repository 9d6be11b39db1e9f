#pragma once
// Bursts at a stop, shared by gantry.folder, gantry.rosbag and gantry.sim. A real gantry takes
// several frames at each stop (the Scanning Bee recordings: a series about 1.07 s apart) while
// bees walk on. With burst_group_by: position the recorded sources take consecutive frames of a
// scan whose positions lie within burst_max_position_delta_mm of the stop's first frame as one
// stop, and emit one tile for it, made by burst_fuse (combmap/imaging/burst_fusion.hpp): the
// first frame, the sharpest, or the per-pixel median that shows cells a bee hid in some frames
// (docs/recordings.md, "Bursts at a stop"). The default, none, keeps one tile per image.
//
//   params: {manifest: recording/manifest.csv, burst_group_by: position, burst_max_position_delta_mm: 1, burst_fuse: median}

#include <Eigen/Core>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "combmap/imaging/burst_fusion.hpp"
#include "combmap/options.hpp"

namespace combmap::gantry {

// How a stop's frames become one tile; gantry.sim takes only this (it knows its stops).
struct BurstFuseOptions {
  std::string burst_fuse = "first";
  template <class V> void VisitParams(V&& v) {
    v("burst_fuse", burst_fuse,
      Param().OneOf({"first", "sharpest", "median", "consensus"})
          .Doc("a stop's tile: its first frame, its sharpest (variance of the Laplacian), the per-pixel median "
               "(shows the comb where bees covered a pixel in fewer than half of the frames), or the frames' consensus "
               "(the largest group of frames that agree at each pixel: the comb wherever walkers uncovered it)"));
  }
  imaging::BurstFusion fusion() const;
};

struct BurstOptions {
  std::string burst_group_by = "none";
  double burst_max_position_delta_mm = 1;
  int burst_min_frames = 1;
  BurstFuseOptions fuse;
  template <class V> void VisitParams(V&& v) {
    v("burst_group_by", burst_group_by,
      Param().OneOf({"none", "position"})
          .Doc("none: every image is a tile; position: consecutive images of a scan at one gantry position are one stop's burst, one tile"));
    v("burst_max_position_delta_mm", burst_max_position_delta_mm,
      Param().Unit("mm").Above(0).Max(100).Doc("largest distance of a burst frame's position from its stop's first frame"));
    v("burst_min_frames", burst_min_frames,
      Param().Min(1).Max(1000).Doc("a stop with fewer frames is skipped (frames taken while the gantry moves)"));
    fuse.VisitParams(v);
  }
  bool grouped() const { return burst_group_by == "position"; }
  // A fusion other than first, or burst_min_frames > 1, needs grouping.
  bool IsValid(std::string* error) const;
  // Whether a frame at `frame_mm` belongs to the stop whose first frame is at `first_mm`.
  bool SameStop(const Eigen::Vector2d& first_mm, const Eigen::Vector2d& frame_mm) const;
};

// The usable frames of one stop, as a source reads them.
class StopBurst {
 public:
  // `where` names the frame in messages (file, manifest line, bag time). Throws
  // std::runtime_error naming both frames when its size differs from the stop's first frame.
  void Add(cv::Mat frame, std::string where);
  bool empty() const { return frames_.empty(); }
  std::size_t size() const { return frames_.size(); }
  // The stop's tile image; empties the burst.
  cv::Mat Fuse(imaging::BurstFusion fusion);

 private:
  std::vector<cv::Mat> frames_;
  std::string first_where_;
};

}  // namespace combmap::gantry
