#include "rviz_sink.hpp"

#include <fmt/format.h>

#include <iostream>

namespace combmap::viewer {

bool RvizMarkers::Options::IsValid(std::string* error) const {
  if (!bag.empty()) {
    *error = CheckOutputName("bag", bag);
    if (!error->empty()) return false;
  }
  if (bag.empty() && !publish_live) {
    *error = "bag = '' and publish_live = false: the markers would go nowhere";
    return false;
  }
  if (topic.empty() || topic[0] != '/') {
    *error = fmt::format("topic = '{}' must be an absolute ROS topic name (starting with '/')", topic);
    return false;
  }
  if (frame_id.empty() || parent_frame_id.empty() || frame_id == parent_frame_id) {
    *error = fmt::format("frame_id = '{}' and parent_frame_id = '{}' must be two different, non-empty frames", frame_id,
                         parent_frame_id);
    return false;
  }
  return true;
}

StageInfo RvizMarkers::Info() {
  return {.name = "viewer.rviz",
          .summary = "the map as RViz markers: into a ROS 1 bag, and live when a ROS master answers",
          .yaml_example = "id: rviz\nstage: viewer.rviz\ninputs: {map: map/map}\nparams: {bag: markers.bag, publish_live: true}",
          .inputs = {kMap},
          // Bag records must be written in time order.
          .scan_ordered = true};
}

RvizMarkers::RvizMarkers(const Options& options, const StageContext& context) : options_(options), context_(context) {
  if (!options.bag.empty()) {
    const auto file = context.output_dir / options.bag;
    if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path());
    bag_ = std::make_unique<ros1::MarkerBagWriter>(file.string(), ParseBagCompression(options.compression));
  }
  if (options.publish_live) {
    const std::string uri = ros1::MasterUri(options.master_uri);
    std::string why;
    if (ros1::MasterReachable(uri, 1.0, &why)) {
      live_ = std::make_unique<ros1::MarkerPublisher>(uri, options.topic, "combmap_" + context.node_id);
      live_->PublishStaticTransform(HiveFrameTransform(options.parent_frame_id, options.frame_id));
      std::cerr << fmt::format("{} ({}): publishing markers live on {} through the ROS master at {}\n", context.node_id,
                               Info().name, options.topic, uri);
    } else {
      std::cerr << fmt::format("{} ({}): no live markers: {}{}\n", context.node_id, Info().name, why,
                               bag_ ? "; markers go to the bag only" : "");
    }
  }
}

RvizMarkers::~RvizMarkers() = default;

void RvizMarkers::Process(const Inputs& in, Outputs&) {
  const CombMap& map = *in.Get(kMap);
  RvizMarkerOptions o;
  o.frame_id = options_.frame_id;
  o.cell_height_mm = options_.cell_height_mm;
  o.label_height_mm = options_.label_height_mm;
  o.labels = options_.labels;
  o.edges = options_.edges;
  const RvizMarkerArray markers = MarkersForMap(map, o);
  if (bag_) {
    if (!transform_written_) {
      bag_->WriteStaticTransform(markers.stamp_s, HiveFrameTransform(options_.parent_frame_id, options_.frame_id));
      transform_written_ = true;
    }
    bag_->WriteMarkers(options_.topic, markers);
  }
  if (live_) live_->Publish(markers);
  ++arrays_;
  context_.metrics->Set("marker_arrays", static_cast<double>(arrays_), "count", "MarkerArray messages written");
  context_.metrics->Set("markers", static_cast<double>(markers.markers.size()), "count", "markers in the latest array");
}

void RvizMarkers::Close() {
  if (bag_) bag_->Close();
  live_.reset();
}

}  // namespace combmap::viewer
