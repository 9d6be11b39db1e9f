// Live markers and RViz end to end (issue 8): a roscore on a free port, viewer.rviz publishing to
// it, and — where RViz and Xvfb are installed — the shipped config/combmap.rviz on a virtual
// display playing the bag viewer.rviz wrote, checked by a subscriber (the MarkerArray with the
// expected count) and by a screenshot (the class colours on screen). Its own executable: roscpp
// holds one node with one master per process. Skipped, saying why, where a tool is missing.
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>

#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <thread>

#include "combmap/viewer/class_colours.hpp"
#include "combmap/testing/conformance.hpp"
#include "combmap/testing/processes.hpp"
#include "combmap/testing/skip.hpp"
#include "ros/marker_io.hpp"
#include "test_maps.hpp"

namespace fs = std::filesystem;
using combmap::CombMap;
using combmap::MessageKey;
using combmap::Packet;
using combmap::testing::StageRunner;
using combmap::testing::TempDir;
using namespace combmap::viewer;
using namespace std::chrono_literals;

namespace {

using combmap::testing::Child;
using combmap::testing::OnPath;
using combmap::testing::RosMaster;

// One roscore for this process, where combmap has ROS.
struct Master : RosMaster {
  Master() : RosMaster(ros1::MasterReachable) {
    if (!ros1::Available()) why_not = "combmap was built without ROS 1";
  }
};
Master& TheMaster() {
  static Master m;
  return m;
}

// The e2e map: 800 cells over the middle of the comb, every class.
CombMap ShowMap() { return testing::LatticeMap(800, 40, {110, 60}, 5); }

// Pixels of the screenshot whose colour is a class colour as RViz shades it: same hue direction,
// brightness between 45 % and 110 % of the table's.
int PixelsOfClass(const cv::Mat& shot, combmap::ObservationClass c) {
  const Rgb rgb = ClassColour(c);
  const cv::Vec3d ref(rgb.b, rgb.g, rgb.r);
  const double ref_norm = cv::norm(ref);
  int n = 0;
  for (int y = 0; y < shot.rows; ++y) {
    const cv::Vec3b* row = shot.ptr<cv::Vec3b>(y);
    for (int x = 0; x < shot.cols; ++x) {
      const cv::Vec3d p(row[x][0], row[x][1], row[x][2]);
      const double pn = cv::norm(p);
      if (pn < 0.45 * ref_norm || pn > 1.1 * ref_norm + 10) continue;
      if (p.dot(ref) / (pn * ref_norm) > 0.995) ++n;
    }
  }
  return n;
}

}  // namespace

TEST_CASE("viewer.rviz publishes the map live; a subscriber receives the whole MarkerArray" * doctest::test_suite("ros")) {
  Master& master = TheMaster();
  if (!master.why_not.empty()) COMBMAP_SKIP(master.why_not);
  const CombMap map = testing::FixedMap();
  TempDir dir;
  std::ostringstream log;
  auto* old = std::cerr.rdbuf(log.rdbuf());
  StageRunner sink("viewer.rviz", "{bag: '', topic: /combmap/live, master_uri: '" + master.uri + "'}", {}, dir.path());
  std::cerr.rdbuf(old);
  CHECK(log.str().find("publishing markers live on /combmap/live") != std::string::npos);
  sink.Process({0, MessageKey::kWholeScan}, std::map<std::string, Packet>{{"map", Packet::Make(map)}});
  const auto received = ros1::WaitForMarkerArray(master.uri, "/combmap/live", 10);
  REQUIRE(received.has_value());
  CHECK(received->markers.size() == 1 + 2 * map.cells.size() + 1);
  CHECK(received->frame_id == "hive");
  sink.Close();
}

TEST_CASE("RViz with the shipped config shows the played bag: class colours on screen, full MarkerArray" *
          doctest::test_suite("ros")) {
  Master& master = TheMaster();
  if (!master.why_not.empty()) COMBMAP_SKIP(master.why_not);
  for (const char* tool : {"rviz", "Xvfb", "import", "/usr/lib/rosbag/play"}) {
    if (!OnPath(tool)) COMBMAP_SKIP(tool << " is not installed (scripts/install-deps.sh installs rviz, xvfb, imagemagick, rosbag)");
  }
  const fs::path config = fs::path(COMBMAP_SOURCE_DIR) / "config" / "combmap.rviz";
  REQUIRE(fs::exists(config));
  TempDir dir;
  const CombMap map = ShowMap();
  {
    StageRunner sink("viewer.rviz", "{publish_live: false}", {}, dir.path());
    sink.Process({0, MessageKey::kWholeScan}, std::map<std::string, Packet>{{"map", Packet::Make(map)}});
    sink.Close();
  }
  int display = 90;
  while (fs::exists("/tmp/.X11-unix/X" + std::to_string(display)) || fs::exists("/tmp/.X" + std::to_string(display) + "-lock"))
    ++display;
  const std::string d = ":" + std::to_string(display);
  Child xvfb({"Xvfb", d, "-screen", "0", "1280x800x24", "-nolisten", "tcp"}, {}, dir.path() / "xvfb.log");
  for (int i = 0; i < 100 && !fs::exists("/tmp/.X11-unix/X" + std::to_string(display)); ++i) std::this_thread::sleep_for(50ms);
  auto env = master.env;
  env["DISPLAY"] = d;
  Child rviz({"rviz", "-d", config.string()}, env, dir.path() / "rviz.log");
  Child play({"/usr/lib/rosbag/play", "--keep-alive", (dir.path() / "markers.bag").string()}, env, dir.path() / "play.log");

  const auto received = ros1::WaitForMarkerArray(master.uri, "/combmap/markers", 20);
  REQUIRE_MESSAGE(received.has_value(), "no MarkerArray on /combmap/markers from the played bag");
  CHECK(received->markers.size() == 1 + 2 * map.cells.size() + 1);

  // RViz on llvmpipe shows markers a few seconds after it starts: look until every class shows.
  const fs::path shot = dir.path() / "rviz.png";
  std::map<int, int> pixels;
  int classes_seen = 0;
  for (int attempt = 0; attempt < 30 && classes_seen < combmap::kNumObservationClasses; ++attempt) {
    std::this_thread::sleep_for(1s);
    REQUIRE_MESSAGE(rviz.Running(), "RViz exited; see " << (dir.path() / "rviz.log").string());
    const std::string cmd = "import -display " + d + " -window root " + shot.string() + " 2>/dev/null";
    if (std::system(cmd.c_str()) != 0) continue;
    const cv::Mat img = cv::imread(shot.string(), cv::IMREAD_COLOR);
    if (img.empty()) continue;
    classes_seen = 0;
    for (int k = 0; k < combmap::kNumObservationClasses; ++k) {
      pixels[k] = PixelsOfClass(img, static_cast<combmap::ObservationClass>(k));
      classes_seen += pixels[k] >= 200;
    }
  }
  if (const char* keep = std::getenv("COMBMAP_KEEP_SCREENSHOT")) fs::copy_file(shot, keep, fs::copy_options::overwrite_existing);
  for (int k = 0; k < combmap::kNumObservationClasses; ++k) {
    CAPTURE(combmap::ToString(static_cast<combmap::ObservationClass>(k)));
    CHECK(pixels[k] >= 200);
  }
  play.Stop();
  rviz.Stop();
  xvfb.Stop();
}
