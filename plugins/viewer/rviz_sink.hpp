#pragma once
// viewer.rviz — a sink: the map as RViz markers (rviz_markers.hpp: one cylinder per cell in its
// predicted class colour, an "LS <days>" label, the neighbour graph; namespaces cells, last_seen,
// edges) after every scan, written to a ROS 1 bag in the run's output directory together with the
// latched static transform of the hive frame, and published live (latched) when a ROS master
// answers. `scripts/view-in-rviz.sh RUN_DIR` plays the bag into RViz (docs/viewer.md).
// Resumes (docs/runtime.md, "Resume"): each map is kept in <output>/resume/<id>/, and a resumed
// run writes the bag anew from them before its first new map, so the bag equals an uninterrupted
// run's (a bag cut by a kill cannot be appended to).
//
//   - id: rviz
//     stage: viewer.rviz
//     inputs: {map: map/map}
//     params: {bag: markers.bag, publish_live: true}

#include <memory>
#include <string>

#include "combmap/scan_journal.hpp"
#include "combmap/stage.hpp"
#include "ros/marker_io.hpp"
#include "combmap/viewer/rviz_markers.hpp"

namespace combmap::viewer {

class RvizMarkers final : public Stage {
 public:
  struct Options {
    std::string bag = "markers.bag";
    std::string topic = "/combmap/markers";
    std::string frame_id = "hive";
    std::string parent_frame_id = "world";
    bool publish_live = true;
    std::string master_uri;
    std::string compression = "lz4";
    bool labels = true;
    bool edges = true;
    double cell_height_mm = 0.5;
    double label_height_mm = 1.2;
    template <class V> void VisitParams(V&& v) {
      v("bag", bag, Param().Doc("bag of the markers, relative to the run's output directory; empty: no bag"));
      v("topic", topic, Param().Doc("visualization_msgs/MarkerArray topic (bag and live)"));
      v("frame_id", frame_id, Param().Doc("frame of the markers: the hive frame (x right, y down, metres)"));
      v("parent_frame_id", parent_frame_id, Param().Doc("z-up frame the hive frame is latched into (RViz's fixed frame)"));
      v("publish_live", publish_live,
        Param().Doc("also publish through roscpp when a ROS master answers; without one a log line says so"));
      v("master_uri", master_uri, Param().Doc("ROS master for live publishing; empty: $ROS_MASTER_URI or http://localhost:11311"));
      v("compression", compression, Param().OneOf({"none", "lz4", "bz2"}).Doc("bag chunk compression"));
      v("labels", labels, Param().Doc("an LS text marker per cell (namespace last_seen)"));
      v("edges", edges, Param().Doc("the neighbour graph as one line list (namespace edges)"));
      v("cell_height_mm", cell_height_mm, Param().Unit("mm").Above(0).Max(50).Doc("thickness of the cell cylinders"));
      v("label_height_mm", label_height_mm, Param().Unit("mm").Above(0).Max(50).Doc("height of the LS text"));
    }
    bool IsValid(std::string* error) const;
  };
  static constexpr Input<CombMap> kMap{"map", "the map after each scan"};
  static StageInfo Info();

  RvizMarkers(const Options& options, const StageContext& context);
  ~RvizMarkers() override;
  void Process(const Inputs& in, Outputs& out) override;
  void Close() override;
  bool Resumable() const override { return !options_.bag.empty(); }
  std::optional<std::int64_t> CheckpointedScan() const override;
  void RestoreCheckpoint(std::int64_t scan_id) override;

 private:
  RvizMarkerArray Markers(const CombMap& map) const;
  void OpenBag();
  void WriteToBag(const RvizMarkerArray& markers);
  Options options_;
  StageContext context_;
  std::unique_ptr<ros1::MarkerBagWriter> bag_;
  std::unique_ptr<ros1::MarkerPublisher> live_;
  bool transform_written_ = false;
  std::int64_t arrays_ = 0;
  ScanJournal journal_;
  std::optional<std::int64_t> restored_through_;  // a resume: the saved maps up to it go into the bag first
};

}  // namespace combmap::viewer
