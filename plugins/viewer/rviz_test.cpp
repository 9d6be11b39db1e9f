// Tests of the RViz markers: what a map becomes, the frame transform, the bag viewer.rviz writes,
// and what happens without a ROS master. Live publishing and RViz itself: rviz_live_test.cpp.
#include <doctest/doctest.h>

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <iostream>
#include <sstream>

#include "combmap/season_time.hpp"
#include "combmap/viewer/class_colours.hpp"
#include "combmap/testing/conformance.hpp"
#include "combmap/testing/processes.hpp"
#include "combmap/testing/skip.hpp"
#include "ros/marker_io.hpp"
#include "combmap/viewer/rviz_markers.hpp"
#include "test_maps.hpp"

namespace fs = std::filesystem;
using combmap::CombMap;
using combmap::MessageKey;
using combmap::Packet;
using combmap::testing::StageRunner;
using combmap::testing::TempDir;
using namespace combmap::viewer;

namespace {

using combmap::testing::UnusedPort;

// Redirects std::cerr for a scope.
struct CaptureStderr {
  std::ostringstream text;
  std::streambuf* old = std::cerr.rdbuf(text.rdbuf());
  ~CaptureStderr() { std::cerr.rdbuf(old); }
};

}  // namespace

TEST_CASE("a map becomes DELETEALL, a cylinder and an LS label per cell, and one edge list") {
  const CombMap map = testing::FixedMap();
  const RvizMarkerArray a = MarkersForMap(map, RvizMarkerOptions{});
  const std::size_t n = map.cells.size();
  REQUIRE(a.markers.size() == 1 + 2 * n + 1);
  CHECK(a.frame_id == "hive");
  CHECK(a.stamp_s == doctest::Approx(map.time_days * 86400));
  CHECK(a.markers[0].shape == RvizMarker::Shape::kDeleteAll);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& cell = map.cells[i];
    const RvizMarker& m = a.markers[1 + i];
    CAPTURE(cell.id);
    CHECK(m.ns == "cells");
    CHECK(m.id == cell.id);
    CHECK(m.shape == RvizMarker::Shape::kCylinder);
    CHECK(m.position_m[0] == doctest::Approx(cell.position_mm.x() / 1000));
    CHECK(m.position_m[1] == doctest::Approx(cell.position_mm.y() / 1000));
    CHECK(m.scale_m[0] == doctest::Approx(2 * cell.radius_mm / 1000));
    const Rgb c = ClassColour(cell.summary.predicted_class);
    CHECK(m.rgba[0] == doctest::Approx(c.r / 255.0));
    CHECK(m.rgba[1] == doctest::Approx(c.g / 255.0));
    CHECK(m.rgba[2] == doctest::Approx(c.b / 255.0));
    const RvizMarker& t = a.markers[1 + n + i];
    CHECK(t.ns == "last_seen");
    CHECK(t.shape == RvizMarker::Shape::kText);
    CHECK(t.text == "LS " + std::to_string(static_cast<int>(std::floor(map.time_days - cell.last_observed_days))));
    CHECK(t.position_m[2] < 0);  // towards the viewer: above the cell
  }
  const RvizMarker& edges = a.markers.back();
  CHECK(edges.ns == "edges");
  CHECK(edges.points_m.size() == 2 * map.edges.size());

  RvizMarkerOptions bare;
  bare.labels = false;
  bare.edges = false;
  CHECK(MarkersForMap(map, bare).markers.size() == 1 + n);
  CHECK(MarkersForMap(CombMap{}, RvizMarkerOptions{}).markers.size() == 1);
}

TEST_CASE("a tentative cell goes to its own namespace, grey and translucent") {
  CombMap map = testing::FixedMap();
  map.cells[3].confirmed = false;
  const RvizMarkerArray a = MarkersForMap(map, RvizMarkerOptions{});
  const RvizMarker& m = a.markers[1 + 3];
  CHECK(m.id == map.cells[3].id);
  CHECK(m.ns == "tentative_cells");
  CHECK(m.rgba[3] == doctest::Approx(0.35));
  CHECK(m.rgba[0] == doctest::Approx(m.rgba[1]));
  CHECK(a.markers[1 + 2].ns == "cells");
  CHECK(a.markers[1 + 2].rgba[3] == 1);
}

TEST_CASE("the hive frame is the z-up parent turned 180 degrees about x: y down, z into the comb") {
  const StaticTransform t = HiveFrameTransform("world", "hive");
  CHECK(t.parent_frame == "world");
  CHECK(t.child_frame == "hive");
  const Eigen::Quaterniond q(t.rotation_xyzw[3], t.rotation_xyzw[0], t.rotation_xyzw[1], t.rotation_xyzw[2]);
  CHECK(q.norm() == doctest::Approx(1));
  const Eigen::Vector3d x = q * Eigen::Vector3d::UnitX(), y = q * Eigen::Vector3d::UnitY(), z = q * Eigen::Vector3d::UnitZ();
  CHECK(x.isApprox(Eigen::Vector3d::UnitX()));
  CHECK(y.isApprox(-Eigen::Vector3d::UnitY()));   // hive y (down the comb) is -y of the parent
  CHECK(z.isApprox(-Eigen::Vector3d::UnitZ()));
}

TEST_CASE("a cell id beyond int32 is refused by name") {
  CombMap map = testing::LatticeMap(2, 2, {0, 0}, 1);
  map.cells[1].id = std::int64_t{1} << 40;
  CHECK_THROWS_WITH(MarkersForMap(map, RvizMarkerOptions{}), doctest::Contains("cell id 1099511627776"));
}

TEST_CASE("viewer.rviz writes every map's markers and the latched hive transform into its bag" * doctest::test_suite("ros")) {
  if (!ros1::Available()) COMBMAP_SKIP("combmap was built without ROS 1");
  TempDir dir;
  CombMap map = testing::FixedMap();
  {
    // Under a season_epoch: the markers carry real stamps, the epoch + the map's time.
    StageRunner sink("viewer.rviz", "{publish_live: false, bag: rviz/markers.bag}", {}, dir.path(),
                     combmap::ParseIsoUtc("2026-05-01T00:00:00Z"));
    for (int scan = 0; scan < 2; ++scan) {
      map.time_days = 3 + scan;
      map.scans = scan + 1;
      sink.Process({scan, MessageKey::kWholeScan}, std::map<std::string, Packet>{{"map", Packet::Make(map)}});
    }
    CHECK(sink.metrics().Snapshot().at("marker_arrays").value == 2);
    sink.Close();
  }
  const auto bag = ros1::ReadMarkerBag((dir.path() / "rviz/markers.bag").string(), "/combmap/markers");
  REQUIRE(bag.arrays.size() == 2);
  CHECK(bag.arrays_latched);
  CHECK(combmap::FormatIsoUtc(bag.arrays[1].stamp_s) == "2026-05-05T00:00:00.000Z");
  CHECK(bag.arrays[1].frame_id == "hive");
  CHECK(bag.arrays[1].markers.size() == 1 + 2 * map.cells.size() + 1);
  CHECK(bag.arrays[1].markers[3].text == MarkersForMap(map, RvizMarkerOptions{}).markers[3].text);
  REQUIRE(bag.static_transforms.size() == 1);
  CHECK(bag.static_transforms[0].parent_frame == "world");
  CHECK(bag.static_transforms[0].child_frame == "hive");
  CHECK(bag.static_transforms[0].rotation_xyzw[0] == doctest::Approx(1));
}

TEST_CASE("without a ROS master viewer.rviz says so once and still writes the bag" * doctest::test_suite("ros")) {
  if (!ros1::Available()) COMBMAP_SKIP("combmap was built without ROS 1");
  const std::string uri = "http://127.0.0.1:" + std::to_string(UnusedPort());
  std::string why;
  CHECK_FALSE(ros1::MasterReachable(uri, 0.5, &why));
  CHECK(why.find("127.0.0.1") != std::string::npos);

  TempDir dir;
  CaptureStderr err;
  {
    StageRunner sink("viewer.rviz", "{publish_live: true, master_uri: '" + uri + "'}", {}, dir.path());
    sink.Process({0, MessageKey::kWholeScan}, std::map<std::string, Packet>{{"map", Packet::Make(testing::FixedMap())}});
    sink.Close();
  }
  const std::string log = err.text.str();
  CHECK(log.find("no live markers") != std::string::npos);
  CHECK(log.find(uri.substr(7)) != std::string::npos);
  CHECK(log.find("markers go to the bag only") != std::string::npos);
  CHECK(ros1::ReadMarkerBag((dir.path() / "markers.bag").string(), "/combmap/markers").arrays.size() == 1);
}

TEST_CASE("viewer.rviz conforms" * doctest::test_suite("ros")) {
  combmap::testing::ConformanceSpec spec;
  spec.stage = "viewer.rviz";
  spec.params_yaml = "{publish_live: false}";
  spec.bad_params = {{"{topic: markers}", "topic"},
                     {"{frame_id: world}", "frame_id"},
                     {"{compression: zip}", "compression"},
                     {"{cell_height_mm: 0}", "cell_height_mm"},
                     {"{bag: '', publish_live: false}", "bag"},
                     {"{bag: /tmp/elsewhere.bag}", "bag"}};
  spec.make_inputs = [](std::uint64_t seed) {
    return std::vector<combmap::testing::InputSet>{
        {{"map", {Packet::Make(testing::LatticeMap(20, 5, {5, 5}, static_cast<std::uint32_t>(seed)))}}}};
  };
  spec.make_empty_input = [] { return combmap::testing::InputSet{{"map", {Packet::Make(CombMap{})}}}; };
  if (!ros1::Available()) COMBMAP_SKIP("combmap was built without ROS 1");
  COMBMAP_CHECK_CONFORMANCE(spec);
}
