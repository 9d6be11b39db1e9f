// gantry.rosbag and gantry.record_rosbag: a scan read from a folder and from the bag converted
// from it give the same tiles; scans split by a time gap or a scan-start topic; positions
// matched to images within a tolerance; undistortion from CameraInfo.
#include <doctest/doctest.h>

#include <algorithm>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "combmap/season_time.hpp"
#include "combmap/testing/skip.hpp"
#include "recording_testing.hpp"
#include "ros/bag_io.hpp"

namespace fs = std::filesystem;
using combmap::Tile;
using combmap::gantry::bag::BagWriter;
using combmap::testing::StageRunner;
using combmap::testing::TempDir;
using namespace combmap::gantry::testing;

namespace {

cv::Mat TestImage(int i) {
  cv::Mat m(24, 32, CV_8UC1);
  cv::RNG rng(static_cast<std::uint64_t>(i) + 1);
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  return m;
}

std::string BagParams(const fs::path& bag, const std::string& extra) {
  return "{bag: '" + bag.string() + "', image_topic: /cam, position_topic: /pos, " + extra + "}";
}

constexpr double kDay = 86400;
// Stamps are integer nanoseconds in a bag: a time in days comes back within this.
constexpr double kStampToleranceDays = 1e-13;
// A real stamp (2026) as a double of Unix seconds resolves 0.24 us: the time in days comes back
// within 0.43 us.
constexpr double kRealStampToleranceDays = 5e-12;
constexpr const char* kSeasonEpoch = "2026-05-01T00:00:00Z";

// The simulator's scans into a bag through gantry.record_rosbag, in a pipeline whose season_epoch
// is `season_epoch`; raw images, positions in mm (both lossless).
void RecordSimulatorBag(const fs::path& bag, const std::string& season_epoch) {
  RunPipelineText("version: 1\nseason_epoch: " + season_epoch +
                      "\nnodes:\n  - id: gantry\n    stage: gantry.sim\n    params: " + kSimParams +
                      "\n  - id: bag\n    stage: gantry.record_rosbag\n    inputs: {tile: gantry/tile}\n"
                      "    params: {bag: '" + bag.string() + "', compressed: false, position_units: mm}\n",
                  bag.parent_path());
}

std::string SimulatorBagReader(const fs::path& bag) {
  return "{bag: '" + bag.string() + "', image_topic: /hive_2/xy_0/camera/image_mono/compressed, position_units: mm, "
         "scan_start_topic: /combmap/scan_start, scale_mm_per_px: 0.067}";
}

}  // namespace

#define SKIP_WITHOUT_ROS() \
  if (!combmap::gantry::bag::Available()) COMBMAP_SKIP("combmap was built without ROS 1 bag support")

// Every case here reads or writes ROS 1 bags: ctest label ros.
TEST_SUITE_BEGIN("ros");

TEST_CASE("the same scans read through a folder and through the bag converted from it are identical") {
  SKIP_WITHOUT_ROS();
  TempDir dir;
  RecordSimulatedScans(dir.path());
  const fs::path manifest = dir.path() / "rec" / "manifest.csv";
  const Stream folder = Drain("gantry.folder", "{manifest: '" + manifest.string() + "'}");
  REQUIRE(folder.tiles.size() == 24);
  const std::string reader = "scan_start_topic: /combmap/scan_start, scale_mm_per_px: 0.067";

  SUBCASE("sensor_msgs/Image mono8, positions in mm: every field and pixel") {
    const fs::path bag = dir.path() / "raw.bag";
    ConvertFolderToBag(manifest, bag, "compressed: false, position_units: mm");
    const Stream read = Drain("gantry.rosbag", "{bag: '" + bag.string() +
                                                   "', image_topic: /hive_2/xy_0/camera/image_mono/compressed, "
                                                   "position_units: mm, " + reader + "}");
    CheckSameStream(folder, read, kStampToleranceDays);
  }
  SUBCASE("sensor_msgs/CompressedImage PNG, positions in m, lz4 chunks: pixels identical, positions to 1e-9 mm") {
    const fs::path bag = dir.path() / "png.bag";
    ConvertFolderToBag(manifest, bag, "compression: lz4");
    const Stream read = Drain("gantry.rosbag", "{bag: '" + bag.string() + "', " + reader + "}");
    REQUIRE(read.order == folder.order);
    for (std::size_t i = 0; i < folder.tiles.size(); ++i) {
      Tile expected = folder.tiles[i];
      CHECK((read.tiles[i].camera_position_mm - expected.camera_position_mm).norm() < 1e-9);
      expected.camera_position_mm = read.tiles[i].camera_position_mm;
      CheckSameTile(expected, read.tiles[i], kStampToleranceDays);
    }
  }
}

TEST_CASE("a bag written from the simulator carries real stamps: the pipeline's season_epoch + time_days") {
  SKIP_WITHOUT_ROS();
  TempDir dir;
  const Stream sim = Drain("gantry.sim", kSimParams);
  REQUIRE(sim.tiles.size() == 24);
  const fs::path bag = dir.path() / "sim.bag";
  RecordSimulatorBag(bag, kSeasonEpoch);
  const double epoch_unix_s = combmap::ParseIsoUtc(kSeasonEpoch);
  combmap::gantry::bag::BagReader reader(bag.string());
  const auto image_stamps = reader.ReadImageStamps("/hive_2/xy_0/camera/image_mono/compressed");
  const auto poses = reader.ReadPositions("/hive_2/xy_0/xy_position");
  REQUIRE(image_stamps.size() == sim.tiles.size());
  REQUIRE(poses.size() == sim.tiles.size());
  for (std::size_t i = 0; i < sim.tiles.size(); ++i) {
    INFO("tile ", i);
    CHECK(std::abs(image_stamps[i] - (epoch_unix_s + sim.tiles[i].time_days * kDay)) < kRealStampToleranceDays * kDay);
    CHECK(poses[i].stamp_s == image_stamps[i]);
    CHECK(combmap::FormatIsoUtc(image_stamps[i]) == combmap::SeasonTimeUtc(sim.tiles[i].time_days, epoch_unix_s));
  }
  // The season's first day (kSimParams: season_days 1), not 1970.
  CHECK(combmap::FormatIsoUtc(image_stamps.front()).rfind("2026-05-01T", 0) == 0);
  CHECK(combmap::FormatIsoUtc(image_stamps.back()).rfind("2026-05-0", 0) == 0);
}

TEST_CASE("gantry.rosbag counts days from the pipeline's season_epoch, not from 1970, and warns of a time outside the season") {
  SKIP_WITHOUT_ROS();
  TempDir dir;
  const Stream sim = Drain("gantry.sim", kSimParams);
  const fs::path bag = dir.path() / "sim.bag";
  RecordSimulatorBag(bag, kSeasonEpoch);
  const double epoch_unix_s = combmap::ParseIsoUtc(kSeasonEpoch);

  const Stream seasonal = Drain("gantry.rosbag", SimulatorBagReader(bag), nullptr, epoch_unix_s);
  REQUIRE(seasonal.tiles.size() == sim.tiles.size());
  for (std::size_t i = 0; i < sim.tiles.size(); ++i) {
    CHECK(std::abs(seasonal.tiles[i].time_days - sim.tiles[i].time_days) < kRealStampToleranceDays);
  }
  REQUIRE(seasonal.boundaries.size() == 2);
  CHECK(seasonal.boundaries[0].time_days == seasonal.tiles.front().time_days);  // a scan's time: its first tile's

  // Without the epoch (the Unix epoch): days since 1970, ~20574 more.
  const Stream unix_days = Drain("gantry.rosbag", SimulatorBagReader(bag));
  REQUIRE(unix_days.tiles.size() == sim.tiles.size());
  CHECK(std::abs(unix_days.tiles[0].time_days - (sim.tiles[0].time_days + epoch_unix_s / kDay)) < kRealStampToleranceDays);

  // Through a run: that pipeline is warned once that its times lie outside the season; the one
  // that names the epoch is not, and its folder recording says the same UTC times as the simulator's.
  const auto to_folder = [&](const std::string& season_epoch_line, const std::string& folder) {
    return RunPipelineText("version: 1\n" + season_epoch_line + "nodes:\n  - id: gantry\n    stage: gantry.rosbag\n    params: " +
                               SimulatorBagReader(bag) + "\n  - id: rec\n    stage: gantry.record_folder\n"
                               "    inputs: {tile: gantry/tile}\n    params: {folder: " + folder + "}\n",
                           dir.path());
  };
  const auto unnamed = to_folder("", "unix");
  REQUIRE(unnamed.FindNode("gantry"));
  CHECK(unnamed.FindNode("gantry")->warnings == 1);
  const auto named = to_folder(std::string("season_epoch: ") + kSeasonEpoch + "\n", "season");
  CHECK(named.FindNode("gantry")->warnings == 0);
  std::ifstream manifest(dir.path() / "season" / "manifest.csv");
  std::string header, first;
  std::getline(manifest, header);
  std::getline(manifest, first);
  CHECK(header.substr(header.rfind(',') + 1) == "time_utc");
  CHECK(first.substr(first.rfind(',') + 1) == combmap::SeasonTimeUtc(sim.tiles[0].time_days, epoch_unix_s));
}

TEST_CASE("gantry.rosbag splits scans at a pause longer than scan_gap_s") {
  SKIP_WITHOUT_ROS();
  TempDir dir;
  const fs::path file = dir.path() / "gap.bag";
  {
    BagWriter w(file.string(), BagWriter::Compression::kNone);
    for (int i = 0; i < 3; ++i) {
      w.WriteImage("/cam", 1000 + i, TestImage(i), "camera");
      w.WritePose("/pos", 1000 + i, 0.010 * i, 0.020, 0, "hive");
    }
    for (int i = 0; i < 4; ++i) {
      // Two rows of two: a snake over a 2 x 2 grid, 25 mm apart, with 0.3 mm of jitter.
      const double x = (i == 1 || i == 2 ? 0.025 : 0.0) + 0.0003 * i, y = i < 2 ? 0.0 : 0.025;
      w.WriteImage("/cam", 5000 + 2 * i, TestImage(10 + i), "camera");
      w.WritePose("/pos", 5000 + 2 * i, x, y, 0, "hive");
    }
    w.Close();
  }
  const Stream two = Drain("gantry.rosbag", BagParams(file, "scan_gap_s: 600, first_scan_id: 5, side: 1"));
  CHECK(two.order == std::vector<std::string>{"t", "t", "t", "b", "t", "t", "t", "t", "b"});
  REQUIRE(two.boundaries.size() == 2);
  CHECK(two.boundaries[0].scan_id == 5);
  CHECK(two.boundaries[0].tiles_emitted == 3);
  CHECK(two.boundaries[0].time_days == doctest::Approx(1000 / kDay).epsilon(1e-12));
  CHECK(two.boundaries[1].scan_id == 6);
  CHECK(two.boundaries[1].side == 1);
  CHECK(two.boundaries[1].tiles_emitted == 4);
  REQUIRE(two.tiles.size() == 7);
  for (int i = 0; i < 3; ++i) {
    CHECK(two.tiles[i].tile_index == i);
    CHECK(two.tiles[i].grid_col == i);
    CHECK(two.tiles[i].grid_row == 0);
    CHECK(two.tiles[i].camera_position_mm.x() == doctest::Approx(10.0 * i));
    CHECK(SamePixels(two.tiles[i].image, TestImage(i)));
  }
  const int cols[] = {0, 1, 1, 0}, rows[] = {0, 0, 1, 1};
  for (int i = 0; i < 4; ++i) {
    const Tile& t = two.tiles[3 + i];
    CHECK(t.scan_id == 6);
    CHECK(t.tile_index == i);
    CHECK(t.grid_col == cols[i]);
    CHECK(t.grid_row == rows[i]);
    CHECK(std::abs(t.time_days - (5000 + 2 * i) / kDay) < kStampToleranceDays);
  }
  const Stream one = Drain("gantry.rosbag", BagParams(file, "scan_gap_s: 10000"));
  REQUIRE(one.boundaries.size() == 1);
  CHECK(one.boundaries[0].scan_id == 0);
  CHECK(one.boundaries[0].tiles_emitted == 7);
}

TEST_CASE("gantry.rosbag reads a burst at each stop as one tile per stop, fused by burst_fuse") {
  SKIP_WITHOUT_ROS();
  TempDir dir;
  const fs::path file = dir.path() / "burst.bag";
  {
    // Two stops 25 mm apart, three frames each 1.07 s apart (as in the Scanning Bee recordings).
    BagWriter w(file.string(), BagWriter::Compression::kNone);
    for (int s = 0; s < 2; ++s) {
      for (int f = 0; f < 3; ++f) {
        const double t = 1000 + 10 * s + 1.07 * f;
        w.WriteImage("/cam", t, BurstFrame(s, f), "camera");
        w.WritePose("/pos", t, 0.010 + 0.025 * s, 0.020, 0, "hive");
      }
      if (s == 0) {  // a frame taken on the way to the next stop
        w.WriteImage("/cam", 1005, BurstFrame(0, 2), "camera");
        w.WritePose("/pos", 1005, 0.0225, 0.020, 0, "hive");
      }
    }
    w.Close();
  }
  CHECK(Drain("gantry.rosbag", BagParams(file, "scale_mm_per_px: 0.067")).tiles.size() == 7);
  CHECK(Drain("gantry.rosbag", BagParams(file, "scale_mm_per_px: 0.067, burst_group_by: position")).tiles.size() == 3);
  std::map<std::string, double> metrics;
  const Stream read =
      Drain("gantry.rosbag", BagParams(file, "scale_mm_per_px: 0.067, burst_group_by: position, burst_fuse: median, "
                                             "burst_min_frames: 2"), &metrics);
  CHECK(read.order == std::vector<std::string>{"t", "t", "b"});
  REQUIRE(read.tiles.size() == 2);
  CHECK(read.boundaries[0].tiles_emitted == 2);
  CHECK(read.boundaries[0].time_days == doctest::Approx(1000 / kDay).epsilon(1e-12));
  CHECK(metrics["burst_frames"] == 6);
  CHECK(metrics["skipped_short_burst"] == 1);
  CHECK(metrics.count("tiles_skipped") == 0);
  for (int s = 0; s < 2; ++s) {
    const Tile& t = read.tiles[static_cast<std::size_t>(s)];
    CHECK(t.tile_index == s);  // stops, not frames, are counted
    CHECK(t.grid_col == s);
    CHECK(t.camera_position_mm.x() == doctest::Approx(10 + 25 * s));
    CHECK(std::abs(t.time_days - (1000 + 10 * s) / kDay) < kStampToleranceDays);  // the stop's first frame
    CHECK(SamePixels(t.image, BurstComb(s)));  // the median shows the comb every bee hid in one frame
  }
}

TEST_CASE("gantry.rosbag takes the position nearest in time, within position_tolerance_s") {
  SKIP_WITHOUT_ROS();
  TempDir dir;
  const fs::path file = dir.path() / "poses.bag";
  {
    BagWriter w(file.string(), BagWriter::Compression::kNone);
    for (int i = 0; i < 3; ++i) w.WriteImage("/cam", 100 + 10 * i, TestImage(i), "camera");
    const double stamps[] = {100.2, 109.0, 111.5, 121.4};
    for (int k = 0; k < 4; ++k) w.WritePoint("/pos", stamps[k], k + 1.0, 0.5, 0, "hive");
    w.Close();
  }
  SUBCASE("tight tolerance: images without a close position are skipped and counted") {
    std::map<std::string, double> metrics;
    const Stream s = Drain("gantry.rosbag", BagParams(file, "position_tolerance_s: 0.5"), &metrics);
    REQUIRE(s.tiles.size() == 1);
    CHECK(s.tiles[0].camera_position_mm.x() == doctest::Approx(1000));
    CHECK(s.tiles[0].camera_position_mm.y() == doctest::Approx(500));
    REQUIRE(s.boundaries.size() == 1);
    CHECK(s.boundaries[0].tiles_emitted == 1);
    CHECK(s.boundaries[0].tiles_skipped == 2);
    CHECK(metrics["skipped_no_position"] == 2);
  }
  SUBCASE("wider tolerance: each image takes the nearest position") {
    const Stream s = Drain("gantry.rosbag", BagParams(file, "position_tolerance_s: 1.5, position_units: mm"));
    REQUIRE(s.tiles.size() == 3);
    CHECK(s.tiles[0].camera_position_mm.x() == 1.0);
    CHECK(s.tiles[1].camera_position_mm.x() == 2.0);  // 109.0 (1.0 s) rather than 111.5 (1.5 s)
    CHECK(s.tiles[2].camera_position_mm.x() == 4.0);
  }
}

TEST_CASE("gantry.rosbag starts a scan at each message on scan_start_topic") {
  SKIP_WITHOUT_ROS();
  TempDir dir;
  const fs::path file = dir.path() / "starts.bag";
  {
    BagWriter w(file.string(), BagWriter::Compression::kNone);
    const double images[] = {40, 100, 110, 120};
    for (int i = 0; i < 4; ++i) {
      w.WriteImage("/cam", images[i], TestImage(i), "camera");
      w.WritePose("/pos", images[i], 0.01 * i, 0, 0, "hive");
    }
    // Any message type marks a start; these are not std_msgs/Header, so scans are numbered.
    w.WritePoint("/start", 50, 0, 0, 0, "hive");
    w.WritePoint("/start", 115, 0, 0, 0, "hive");
    w.Close();
  }
  std::map<std::string, double> metrics;
  const Stream s = Drain("gantry.rosbag", BagParams(file, "scan_start_topic: /start, first_scan_id: 3"), &metrics);
  CHECK(s.order == std::vector<std::string>{"t", "t", "b", "t", "b"});
  REQUIRE(s.boundaries.size() == 2);
  CHECK(s.boundaries[0].scan_id == 3);
  CHECK(s.boundaries[0].tiles_emitted == 2);
  CHECK(s.boundaries[1].scan_id == 4);
  CHECK(s.boundaries[1].tiles_emitted == 1);
  CHECK(s.tiles[2].tile_index == 0);
  CHECK(metrics["skipped_before_scan_start"] == 1);
}

TEST_CASE("gantry.rosbag undistorts with K and D from a CameraInfo topic or from the YAML") {
  SKIP_WITHOUT_ROS();
  TempDir dir;
  const fs::path file = dir.path() / "camera.bag";
  combmap::gantry::bag::Calibration cal;
  cal.width = 32;
  cal.height = 24;
  cal.K = {30, 0, 16, 0, 30, 12, 0, 0, 1};
  cal.D = {-0.3, 0.1, 0, 0, 0};
  {
    BagWriter w(file.string(), BagWriter::Compression::kNone);
    w.WriteCameraInfo("/info", 1, cal, "camera");
    w.WriteImage("/cam", 10, TestImage(0), "camera");
    w.WritePose("/pos", 10, 0, 0, 0, "hive");
    w.Close();
  }
  cv::Mat expected;
  cv::undistort(TestImage(0), expected, cv::Mat(cal.K).reshape(1, 3), cv::Mat(cal.D));
  const Stream from_topic = Drain("gantry.rosbag", BagParams(file, "undistort: true, camera_info_topic: /info"));
  REQUIRE(from_topic.tiles.size() == 1);
  CHECK(cv::norm(expected, from_topic.tiles[0].image, cv::NORM_INF) <= 1);
  const Stream from_yaml = Drain("gantry.rosbag", BagParams(file, "undistort: true, camera_matrix: [30, 0, 16, 0, 30, 12, 0, 0, 1], "
                                                                  "distortion_coeffs: [-0.3, 0.1, 0, 0, 0]"));
  REQUIRE(from_yaml.tiles.size() == 1);
  CHECK(SamePixels(from_topic.tiles[0].image, from_yaml.tiles[0].image));
  CHECK_FALSE(SamePixels(from_topic.tiles[0].image, TestImage(0)));
}

TEST_CASE("gantry.rosbag skips an image it cannot decode, or stops when strict; a missing topic is named") {
  SKIP_WITHOUT_ROS();
  TempDir dir;
  const fs::path file = dir.path() / "corrupt.bag";
  {
    BagWriter w(file.string(), BagWriter::Compression::kNone);
    std::vector<std::uint8_t> png;
    cv::imencode(".png", TestImage(0), png);
    w.WriteCompressedImage("/cam", 10, png, "mono8; png compressed", "camera");
    w.WriteCompressedImage("/cam", 11, {1, 2, 3, 4}, "mono8; png compressed", "camera");
    for (int i = 0; i < 2; ++i) w.WritePose("/pos", 10 + i, 0.03 * i, 0, 0, "hive");
    w.Close();
  }
  std::map<std::string, double> metrics;
  const Stream s = Drain("gantry.rosbag", BagParams(file, "side: 0"), &metrics);
  REQUIRE(s.tiles.size() == 1);
  CHECK(SamePixels(s.tiles[0].image, TestImage(0)));
  CHECK(s.boundaries.at(0).tiles_skipped == 1);
  CHECK(metrics["skipped_corrupt_image"] == 1);
  CHECK_THROWS_WITH_AS(Drain("gantry.rosbag", BagParams(file, "strict: true")), doctest::Contains("cannot be decoded"),
                       std::runtime_error);
  CHECK_THROWS_WITH(Drain("gantry.rosbag", "{bag: '" + file.string() + "', image_topic: /nope, position_topic: /pos}"),
                    doctest::Contains("image_topic '/nope' is not in the bag"));
}

TEST_CASE("a bag whose recording was killed before it was closed is named unindexed, with the command that recovers it") {
  SKIP_WITHOUT_ROS();
  TempDir dir;
  const fs::path file = dir.path() / "killed.bag";
  {
    BagWriter w(file.string(), BagWriter::Compression::kNone);
    std::vector<std::uint8_t> png;
    cv::imencode(".png", TestImage(0), png);
    w.WriteCompressedImage("/cam", 10, png, "mono8; png compressed", "camera");
    w.WritePose("/pos", 10, 0, 0, 0, "hive");
    w.Close();
  }
  // A writer killed mid-recording never comes back to fill in the header's index position: 0.
  std::string bytes;
  {
    std::ifstream in(file, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const auto at = bytes.find("index_pos=");
  REQUIRE(at != std::string::npos);
  std::fill_n(bytes.begin() + static_cast<std::ptrdiff_t>(at + 10), 8, '\0');
  std::ofstream(file, std::ios::binary | std::ios::trunc) << bytes;
  const std::string expected = "`rosbag reindex " + file.string() + "` rebuilds the index";
  CHECK_THROWS_WITH_AS(Drain("gantry.rosbag", BagParams(file, "side: 0")), doctest::Contains(expected.c_str()),
                       std::runtime_error);
}

TEST_CASE("gantry.rosbag and gantry.record_rosbag conform") {
  SKIP_WITHOUT_ROS();
  TempDir dir;
  const fs::path file = dir.path() / "conform.bag";
  {
    BagWriter w(file.string(), BagWriter::Compression::kNone);
    for (int i = 0; i < 4; ++i) {
      w.WriteImage("/cam", 100 + i, TestImage(i), "camera");
      w.WritePose("/pos", 100 + i, 0.02 * i, 0, 0, "hive");
    }
    w.Close();
  }
  combmap::testing::ConformanceSpec source;
  source.stage = "gantry.rosbag";
  source.params_yaml = BagParams(file, "side: 0");
  source.bad_params = {{"{bag: ''}", "bag"},
                       {"{bag: x.bag, position_units: km}", "position_units"},
                       {"{bag: x.bag, scan_gap_s: 0}", "scan_gap_s"},
                       {"{bag: x.bag, side: 2}", "side"},
                       {"{bag: x.bag, camera_matrix: [1, 2, 3]}", "camera_matrix"},
                       {"{bag: x.bag, burst_group_by: position, burst_min_frames: 0}", "burst_min_frames"},
                       {"{bag: x.bag, burst_fuse: median}", "burst_group_by"}};
  COMBMAP_CHECK_CONFORMANCE(source);

  combmap::testing::ConformanceSpec sink;
  sink.stage = "gantry.record_rosbag";
  sink.params_yaml = "{bag: out.bag}";
  sink.bad_params = {{"{bag: ''}", "bag"}, {"{compression: zip}", "compression"}, {"{position_units: ft}", "position_units"}};
  sink.make_inputs = [](std::uint64_t seed) {
    std::vector<combmap::testing::InputSet> inputs;
    for (int i = 0; i < 3; ++i) inputs.push_back({{"tile", {combmap::Packet::Make(NoiseTile(seed, i))}}});
    return inputs;
  };
  COMBMAP_CHECK_CONFORMANCE(sink);
}

TEST_SUITE_END();
