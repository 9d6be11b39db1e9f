#include "rviz_sink.hpp"

#include <fmt/format.h>

#include <iostream>
#include <stdexcept>

#include "combmap/map_io.hpp"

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
          .yaml_example = "id: rviz\n"
                          "stage: viewer.rviz\n"
                          "inputs: {map: map/map}\n"
                          "params: {bag: markers.bag, publish_live: true}",
          .inputs = {kMap},
          // Bag records must be written in time order.
          .scan_ordered = true};
}

RvizMarkers::RvizMarkers(const Options& options, const StageContext& context)
    : options_(options), context_(context), journal_(context) {
  // The bag is opened with the first map, not here: a resume that is refused must find it as it was.
  if (options.publish_live) {
    const std::string uri = ros1::MasterUri(options.master_uri);
    std::string why;
    if (ros1::MasterReachable(uri, 1.0, &why)) {
      live_ = std::make_unique<ros1::MarkerPublisher>(uri, options.topic, "combmap_" + context.node_id);
      live_->PublishStaticTransform(HiveFrameTransform(options.parent_frame_id, options.frame_id));
      context.Note(fmt::format("publishing markers live on {} through the ROS master at {}", options.topic, uri));
    } else {
      context.Note(fmt::format("no live markers: {}{}", why, options.bag.empty() ? "" : "; markers go to the bag only"));
    }
  }
}

RvizMarkers::~RvizMarkers() = default;

RvizMarkerArray RvizMarkers::Markers(const CombMap& map) const {
  RvizMarkerOptions o;
  o.frame_id = options_.frame_id;
  o.cell_height_mm = options_.cell_height_mm;
  o.label_height_mm = options_.label_height_mm;
  o.labels = options_.labels;
  o.edges = options_.edges;
  o.season_epoch_unix_s = context_.season_epoch_unix_s;
  return MarkersForMap(map, o);
}

void RvizMarkers::Process(const Inputs& in, Outputs&) {
  const CombMap& map = *in.Get(kMap);
  const RvizMarkerArray markers = Markers(map);
  if (!options_.bag.empty()) {
    OpenBag();
    WriteToBag(markers);
    journal_.Write(in.key().scan, "map.cmap", MapFileBytes(map));
    journal_.MarkDone(in.key().scan);
  }
  if (live_) live_->Publish(markers);
  context_.metrics->Set("markers", static_cast<double>(markers.markers.size()), "count", "markers in the latest array");
}

// Creates (truncates) the bag, and after a resume writes the saved maps up to its point into it.
void RvizMarkers::OpenBag() {
  if (bag_) return;
  const auto file = context_.output_dir / options_.bag;
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path());
  bag_ = std::make_unique<ros1::MarkerBagWriter>(file.string(), ParseBagCompression(options_.compression));
  if (!restored_through_) return;
  journal_.RemoveAfter(*restored_through_);
  for (const std::int64_t scan : journal_.SavedScans()) {
    const std::string label = (journal_.dir() / fmt::format("scan_{:06d}.map.cmap", scan)).string();
    const auto bytes = journal_.Read(scan, "map.cmap");
    if (!bytes) throw std::runtime_error(fmt::format("'{}' is missing", label));
    WriteToBag(Markers(ParseMapFile(*bytes, label)));
  }
}

void RvizMarkers::WriteToBag(const RvizMarkerArray& markers) {
  if (!transform_written_) {
    bag_->WriteStaticTransform(markers.stamp_s, HiveFrameTransform(options_.parent_frame_id, options_.frame_id));
    transform_written_ = true;
  }
  bag_->WriteMarkers(options_.topic, markers);
  ++arrays_;
  context_.metrics->Set("marker_arrays", static_cast<double>(arrays_), "count", "MarkerArray messages written");
}

std::optional<std::int64_t> RvizMarkers::CheckpointedScan() const {
  const auto scans = journal_.SavedScans();
  if (scans.empty()) return std::nullopt;
  return scans.back();
}

// Only remembers the point: the bag is written anew when the resumed run's first map comes (or
// at Close), once nothing can refuse the resume.
void RvizMarkers::RestoreCheckpoint(std::int64_t scan_id) { restored_through_ = scan_id; }

void RvizMarkers::Close() {
  if (!options_.bag.empty()) {
    OpenBag();  // a run without maps still leaves its (empty) bag; a resume its replayed one
    bag_->Close();
  }
  live_.reset();
}

}  // namespace combmap::viewer
