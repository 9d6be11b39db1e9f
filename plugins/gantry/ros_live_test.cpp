// gantry.ros_live against a real ROS master (issue 20): a simulated recording converted to a bag,
// played by `rosbag play` into a roscore on a free port, comes out of gantry.ros_live as exactly
// the tiles and scan ends gantry.rosbag reads from that bag — images through cv_bridge, poses
// paired by time, scans split by the scan-start topic or by the pause between scans. The source
// ends after `scans` complete scans (a scan is complete once the next one's first image has
// come), so no case waits on a timer. Its own executable: roscpp holds one node per process.
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>

#include <cstdio>
#include <utility>

#include "combmap/season_time.hpp"
#include "combmap/testing/processes.hpp"
#include "combmap/testing/skip.hpp"
#include "recording_testing.hpp"
#include "ros/bag_io.hpp"
#include "ros_node.hpp"

namespace fs = std::filesystem;
using combmap::testing::Child;
using combmap::testing::RosMaster;
using combmap::testing::TempDir;
using namespace combmap::gantry::testing;

namespace {

// Three scans of side 0 (ids 0, 2, 4), 12 tiles each, 3 s apart; the first at 08:00 so that no
// stamp is zero (a zero header stamp means "not stamped": gantry.ros_live times it on arrival).
constexpr const char* kThreeScans =
    "{side: 0, max_scans: 3, season_days: 2, first_scan_hour: 8, scan_time_jitter_hours: 0, image_width_px: 320, "
    "image_height_px: 240, tile_overlap: 0.2, scan_region_side0_mm: [0, 0, 60, 40], missing_tile_probability: 0, "
    "bee_coverage: 0.1}";
constexpr double kStampToleranceDays = 1e-13;
// A 2026 stamp as a double of Unix seconds resolves 0.24 us: back in days within 0.43 us.
constexpr double kRealStampToleranceDays = 5e-12;
constexpr const char* kSeasonEpoch = "2026-05-01T00:00:00Z";

RosMaster& TheMaster() {
  static RosMaster master(combmap::ros1::MasterReachable);
  return master;
}

// The scans of `all` up to and including its n-th end of scan.
Stream FirstScans(const Stream& all, std::size_t n) {
  REQUIRE(all.boundaries.size() >= n);
  Stream s;
  std::size_t tiles = 0;
  for (const auto& item : all.order) {
    if (s.boundaries.size() == n) break;
    s.order.push_back(item);
    if (item == "b") s.boundaries.push_back(all.boundaries[s.boundaries.size()]);
    else s.tiles.push_back(all.tiles[tiles++]);
  }
  return s;
}

// `rosbag play` of the topics into the master, once every one has a subscriber; the hours
// between scans skipped, the seconds between tiles played 30 times faster.
std::unique_ptr<Child> Play(const fs::path& bag, const std::vector<std::string>& topics, const fs::path& log) {
  std::vector<std::string> argv = {"/usr/lib/rosbag/play", "--quiet", "--wait-for-subscribers", "--skip-empty", "1",
                                   "--rate", "30", "--bags", bag.string(), "--topics"};
  argv.insert(argv.end(), topics.begin(), topics.end());
  return std::make_unique<Child>(argv, TheMaster().env, log);
}

#define SKIP_WITHOUT_ROS_MASTER()                                                                              \
  if (!combmap::gantry::bag::Available()) COMBMAP_SKIP("combmap was built without ROS 1");                     \
  if (!TheMaster().why_not.empty()) COMBMAP_SKIP(TheMaster().why_not);                                         \
  if (!combmap::testing::OnPath("/usr/lib/rosbag/play")) COMBMAP_SKIP("rosbag play is not installed (python3-rosbag)")

}  // namespace

TEST_SUITE_BEGIN("ros");

TEST_CASE("gantry.ros_live: a bag played into a roscore gives the tiles gantry.rosbag reads from it") {
  SKIP_WITHOUT_ROS_MASTER();
  TempDir dir;
  const Stream recorded = RecordSimulatedScans(dir.path(), "rec", "png", kThreeScans);
  const fs::path manifest = dir.path() / "rec" / "manifest.csv";
  const std::string master = "master_uri: '" + TheMaster().uri + "', scale_mm_per_px: 0.067, scans: 2, idle_timeout_s: 120";

  SUBCASE("sensor_msgs/CompressedImage PNG, positions in m, scans split at the scan-start topic; real stamps from the season's epoch") {
    const fs::path bag = dir.path() / "png.bag";
    ConvertFolderToBag(manifest, bag, "compression: lz4", kSeasonEpoch);
    const double epoch_unix_s = combmap::ParseIsoUtc(kSeasonEpoch);
    const std::string topics = "image_topic: /hive_2/xy_0/camera/image_mono/compressed, position_topic: /hive_2/xy_0/xy_position, "
                               "scan_start_topic: /combmap/scan_start";
    const Stream all = Drain("gantry.rosbag", "{bag: '" + bag.string() + "', scale_mm_per_px: 0.067, " + topics + "}", nullptr,
                             epoch_unix_s);
    REQUIRE(all.boundaries.size() == 3);
    REQUIRE(all.tiles.size() == 36);
    auto play = Play(bag, {"/hive_2/xy_0/camera/image_mono/compressed", "/hive_2/xy_0/xy_position", "/combmap/scan_start"},
                     dir.path() / "play.log");
    std::map<std::string, double> metrics;
    const Stream live = Drain("gantry.ros_live", "{" + master + ", " + topics + "}", &metrics, epoch_unix_s);
    CheckSameStream(FirstScans(all, 2), live, kStampToleranceDays);
    // Days from the pipeline's season_epoch, as recorded, not days since 1970.
    REQUIRE(live.tiles.size() == 24);
    for (std::size_t i = 0; i < live.tiles.size(); ++i) {
      CHECK(std::abs(live.tiles[i].time_days - recorded.tiles[i].time_days) < kRealStampToleranceDays);
    }
    CHECK(live.boundaries[0].scan_id == 0);
    CHECK(live.boundaries[1].scan_id == 2);  // the scan-start message's seq
    CHECK(metrics["tiles_emitted"] == 24);
    CHECK(metrics["tiles_skipped"] == 0);
  }
  SUBCASE("sensor_msgs/Image mono8, positions in mm, scans split by the pause between them") {
    const fs::path bag = dir.path() / "raw.bag";
    ConvertFolderToBag(manifest, bag, "compressed: false, position_units: mm, image_topic: /camera/image_mono, scan_start_topic: ''");
    const std::string topics = "image_topic: /camera/image_mono, position_topic: /hive_2/xy_0/xy_position, position_units: mm, "
                               "scan_gap_s: 600, first_scan_id: 7";
    const Stream all = Drain("gantry.rosbag", "{bag: '" + bag.string() + "', scale_mm_per_px: 0.067, " + topics + "}");
    REQUIRE(all.boundaries.size() == 3);
    auto play = Play(bag, {"/camera/image_mono", "/hive_2/xy_0/xy_position"}, dir.path() / "play.log");
    const Stream live = Drain("gantry.ros_live", "{" + master + ", " + topics + "}");
    CheckSameStream(FirstScans(all, 2), live, kStampToleranceDays);
    CHECK(live.boundaries[1].scan_id == 8);
  }
}

// stdout and stderr of a shell command, and its exit status.
std::pair<std::string, int> Shell(const std::string& command) {
  std::string out;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  REQUIRE(pipe != nullptr);
  char buffer[4096];
  while (const std::size_t n = fread(buffer, 1, sizeof buffer, pipe)) out.append(buffer, n);
  const int status = pclose(pipe);
  return {out, WIFEXITED(status) ? WEXITSTATUS(status) : -1};
}

TEST_CASE("launch/live.launch: roslaunch finds the package, starts combmap_node with the live pipeline and RViz with its config") {
  if (!combmap::testing::OnPath("roslaunch")) COMBMAP_SKIP("roslaunch is not installed (python3-roslaunch)");
  const fs::path src = fs::canonical(COMBMAP_SOURCE_DIR);
  TempDir home;
  const std::string env = "ROS_HOME='" + home.path().string() + "' ROS_PACKAGE_PATH='" + src.string() + ":/usr/share' ";
  const std::string launch = " '" + (src / "launch" / "live.launch").string() + "'";
  const auto [combmap_args, rc] = Shell(env + "roslaunch --args /combmap" + launch);
  INFO(combmap_args);
  REQUIRE(rc == 0);
  CHECK(combmap_args.find((src / "scripts" / "combmap_node").string() + " run " + (src / "pipelines" / "ros_live.yaml").string()) !=
        std::string::npos);
  CHECK(combmap_args.find("--set gantry.image_topic=/hive_2/xy_0/camera/image_mono/compressed") != std::string::npos);
  const auto [rviz_args, rviz_rc] = Shell(env + "roslaunch --args /rviz" + launch);
  INFO(rviz_args);
  REQUIRE(rviz_rc == 0);
  CHECK(rviz_args.find("rviz -d " + (src / "config" / "combmap.rviz").string()) != std::string::npos);
  // What roslaunch appends (__name:=, __log:=) the wrapper drops; the rest reaches the CLI.
  const char* cli = std::getenv("COMBMAP_CLI");  // ctest sets it (plugins/gantry/CMakeLists.txt)
  REQUIRE(cli != nullptr);
  const auto [version, version_rc] = Shell("COMBMAP_CLI='" + std::string(cli) + "' '" +
                                           (src / "scripts" / "combmap_node").string() + "' version __name:=combmap __log:=/tmp/x.log");
  INFO(version);
  CHECK(version_rc == 0);
  CHECK(version.find("combmap ") != std::string::npos);
}

TEST_CASE("gantry.ros_live names the master it cannot reach") {
  if (!combmap::gantry::bag::Available()) COMBMAP_SKIP("combmap was built without ROS 1");
  // A port nobody listens on; this process's node is not started by the failure.
  const std::string uri = "http://127.0.0.1:" + std::to_string(combmap::testing::UnusedPort());
  try {
    combmap::testing::StageRunner runner("gantry.ros_live", "{master_uri: '" + uri + "'}");
    FAIL("gantry.ros_live started without a master");
  } catch (const std::exception& e) {
    CHECK(std::string(e.what()).find("no ROS master at " + uri) != std::string::npos);
  }
}

TEST_SUITE_END();
