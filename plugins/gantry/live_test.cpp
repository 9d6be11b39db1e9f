// gantry.live and its XY table codec and link, end to end against the emulated table
// (tests/tools/xy_table_emulator.cpp) on a pseudo-terminal, with a capture opened on an image
// sequence the test writes.
#include <doctest/doctest.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "combmap/diagnostics.hpp"
#include "combmap/season_time.hpp"
#include "combmap/sim/simulator.hpp"
#include "combmap/testing/conformance.hpp"
#include "live_source.hpp"
#include "combmap/recording/manifest.hpp"
#include "xy_table_link.hpp"
#include "xy_table_protocol.hpp"

#ifndef COMBMAP_XY_TABLE_EMULATOR
#error "COMBMAP_XY_TABLE_EMULATOR (the emulator's path) is set by tests/tools/CMakeLists.txt"
#endif

namespace xt = combmap::gantry::xy_table;
using combmap::Tile;
using combmap::testing::StageRunner;
using combmap::testing::TempDir;

namespace {

// The emulator as a child process: its stdin is a pipe we hold, so it exits with us.
class Emulator {
 public:
  explicit Emulator(std::vector<std::string> flags = {}) {
    int in[2], out[2];
    REQUIRE(::pipe(in) == 0);
    REQUIRE(::pipe(out) == 0);
    pid_ = ::fork();
    REQUIRE(pid_ >= 0);
    if (pid_ == 0) {
      ::dup2(in[0], STDIN_FILENO);
      ::dup2(out[1], STDOUT_FILENO);
      ::close(in[0]), ::close(in[1]), ::close(out[0]), ::close(out[1]);
      std::vector<char*> argv = {const_cast<char*>(COMBMAP_XY_TABLE_EMULATOR)};
      for (auto& f : flags) argv.push_back(f.data());
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    ::close(in[0]);
    ::close(out[1]);
    stdin_ = in[1];
    stdout_ = out[0];
    // The first line is the pty's path.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    char c = 0;
    while (std::chrono::steady_clock::now() < deadline) {
      pollfd p{stdout_, POLLIN, 0};
      if (::poll(&p, 1, 100) <= 0) continue;
      if (::read(stdout_, &c, 1) != 1) break;
      if (c == '\n') break;
      device_ += c;
    }
    REQUIRE_MESSAGE(c == '\n', "the emulator printed no pty path");
  }
  ~Emulator() {
    ::close(stdin_);  // the emulator exits when its stdin closes
    ::kill(pid_, SIGTERM);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    ::close(stdout_);
  }
  const std::string& device() const { return device_; }

 private:
  pid_t pid_ = -1;
  int stdin_ = -1, stdout_ = -1;
  std::string device_;
};

// Frames 0..n-1 of w x h px; frame k is filled with 10 + k so a tile tells which frame it got.
std::string WriteFrames(const TempDir& dir, int n, int w = 100, int h = 80) {
  for (int k = 0; k < n; ++k) {
    cv::Mat m(h, w, CV_8UC1, cv::Scalar(10 + k));
    REQUIRE(cv::imwrite((dir.path() / fmt::format("frame_{:04d}.png", k)).string(), m));
  }
  return (dir.path() / "frame_%04d.png").string();
}

// A 2 x 2 scan of 10 x 8 mm tiles (100 x 80 px at 0.1 mm/px) with half overlap: stops at
// x 15, 20 and y 15, 19 mm. Fast moves: the emulator runs with --accel 100 (the firmware's maximum).
std::string Params(const std::string& device, const std::string& capture, const std::string& extra = "") {
  return fmt::format(
      "{{device: '{}', capture: '{}', scan_region_mm: [10, 11, 25, 23], scale_mm_per_px: 0.1, overlap: 0.5, "
      "speed_mm_s: 40, accel_mm_s2: 100, settle_s: 0.01, poll_s: 0.01, timeout_s: 0.1{}{}}}",
      device, capture, extra.empty() ? "" : ", ", extra);
}
const std::vector<std::string> kFast = {"--accel", "100"};

std::vector<std::string> With(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// The wall clock in days since the season's epoch.
double NowDays(double season_epoch_unix_s) {
  return (std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count() - season_epoch_unix_s) /
         86400.0;
}
const double kSeasonEpoch = combmap::ParseIsoUtc("2026-05-01T00:00:00Z");

// Drains the source and returns the error it ends with.
std::string ErrorOf(const std::string& params) {
  try {
    StageRunner gantry("gantry.live", params);
    gantry.Drain();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

// The tiles and ends of scan of a 2 x 2 scan, checked against the plan.
void CheckScan(const std::vector<combmap::testing::Emitted>& items, std::size_t first, std::int64_t scan_id, int first_frame,
               double season_epoch_unix_s = 0) {
  const double xs[2] = {15, 20}, ys[2] = {15, 19};
  const int rows[4] = {0, 0, 1, 1}, cols[4] = {0, 1, 1, 0};  // snake order
  for (int t = 0; t < 4; ++t) {
    const Tile* tile = items[first + t].Get<Tile>("tile");
    REQUIRE(tile != nullptr);
    CHECK(tile->scan_id == scan_id);
    CHECK(tile->tile_index == t);
    CHECK(tile->grid_row == rows[t]);
    CHECK(tile->grid_col == cols[t]);
    CHECK(std::abs(tile->camera_position_mm.x() - xs[cols[t]]) <= 0.1);
    CHECK(std::abs(tile->camera_position_mm.y() - ys[rows[t]]) <= 0.1);
    CHECK(tile->scale_mm_per_px == 0.1);
    CHECK(tile->image.type() == CV_8UC1);
    CHECK(tile->image.cols == 100);
    CHECK(tile->image.rows == 80);
    CHECK(tile->image.at<std::uint8_t>(40, 50) == 10 + first_frame + t);
    CHECK(std::abs(tile->time_days - NowDays(season_epoch_unix_s)) < 60.0 / 86400);
  }
  const auto& end = items[first + 4];
  REQUIRE(end.boundary.has_value());
  CHECK(end.boundary->scan_id == scan_id);
  CHECK(end.boundary->tiles_emitted == 4);
  CHECK(end.boundary->time_days == items[first].Get<Tile>("tile")->time_days);
}

}  // namespace

TEST_CASE("xy_table codec: frames byte for byte") {
  // 1, 2, 3, 4 as little-endian float32; checksum = low byte of the payload's sum.
  const std::vector<std::uint8_t> move = {0xFF, 0xFE, 0xFF, 0, 0, 0x80, 0x3F, 0, 0, 0, 0x40,
                                          0,    0,    0x40, 0x40, 0, 0, 0x80, 0x40, 0x3F};
  CHECK(xt::Encode(xt::Move{1, 2, 3, 4}) == move);
  const std::vector<std::uint8_t> set = {0xFF, 0xFE, 0xFE, 0, 0, 0x20, 0x41, 0, 0, 0xA0, 0x41, 0x42};
  CHECK(xt::Encode(xt::SetPosition{10, 20}) == set);
  const auto accel = xt::Encode(xt::MoveAccel{1, 2, 3, 4, 5, 6});
  REQUIRE(accel.size() == 3 + 24 + 1);
  CHECK(accel[2] == 0xFD);
  CHECK(accel.back() == xt::Checksum(std::span(accel).subspan(3, 24)));
  const auto reply = xt::EncodeReply({10, 20});
  REQUIRE(reply.size() == xt::kReplySize);
  CHECK(std::vector<std::uint8_t>(reply.begin() + 3, reply.end()) ==
        std::vector<std::uint8_t>(set.begin() + 3, set.end()));
}

TEST_CASE("xy_table codec: replies are validated (header, length, checksum)") {
  const auto good = xt::EncodeReply({12.5f, 300.25f});
  xt::Position p;
  REQUIRE(xt::DecodeReply(good, &p) == xt::DecodeStatus::kOk);
  CHECK(p == xt::Position{12.5f, 300.25f});

  auto bad = good;
  bad.back() ^= 1;
  CHECK(xt::DecodeReply(bad, &p) == xt::DecodeStatus::kBadChecksum);
  CHECK(xt::DecodeReply(std::span(good).first(11), &p) == xt::DecodeStatus::kShort);
  CHECK(xt::DecodeReply({}, &p) == xt::DecodeStatus::kShort);
  auto wrong_type = good;
  wrong_type[2] = 0xFE;
  CHECK(xt::DecodeReply(wrong_type, &p) == xt::DecodeStatus::kBadHeader);
  const std::vector<std::uint8_t> noise = {0x12, 0xFF, 0xFE};
  CHECK(xt::DecodeReply(noise, &p) == xt::DecodeStatus::kBadHeader);
  CHECK(xt::FindFrameStart(noise) == 1);
  CHECK(xt::FindFrameStart(std::vector<std::uint8_t>{0xFF, 0xFF, 0xFE}) == 1);
  CHECK(xt::FindFrameStart(std::vector<std::uint8_t>{1, 2, 0xFF}) == 2);
  CHECK(xt::FindFrameStart(std::vector<std::uint8_t>{1, 2, 3}) == 3);
}

TEST_CASE("xy_table codec: commands decode back") {
  for (const xt::Command c : {xt::Command{xt::Move{1, 2, 3, 4}}, xt::Command{xt::SetPosition{-5, 6.5f}},
                              xt::Command{xt::MoveAccel{1, 2, 3, 4, 5, 6}}}) {
    const auto frame = xt::Encode(c);
    xt::Command back;
    std::size_t size = 0;
    REQUIRE(xt::DecodeCommand(frame, &back, &size) == xt::DecodeStatus::kOk);
    CHECK(size == frame.size());
    CHECK(back == c);
    CHECK(xt::DecodeCommand(std::span(frame).first(frame.size() - 1), &back, &size) == xt::DecodeStatus::kShort);
    auto bad = frame;
    bad.back() ^= 0x80;
    CHECK(xt::DecodeCommand(bad, &back, &size) == xt::DecodeStatus::kBadChecksum);
    CHECK(size == frame.size());
  }
  const std::vector<std::uint8_t> unknown = {0xFF, 0xFE, 0x01, 0, 0};
  xt::Command c;
  std::size_t size = 0;
  CHECK(xt::DecodeCommand(unknown, &c, &size) == xt::DecodeStatus::kBadHeader);
  CHECK(xt::Describe(xt::Move{15, 40, 19, 40}).find("move to (15.000, 19.000) mm") != std::string::npos);
}

TEST_CASE("gantry.live plans the simulator's snake path") {
  combmap::sim::SimulatorOptions o;
  o.gantry.season_days = 1;
  const combmap::sim::HiveSimulator sim(o);
  const auto expected = sim.Grid(0);
  const auto grid = combmap::gantry::SnakePath(o.gantry.scan_region_side0_mm, o.render.image_width_px * o.render.scale_mm_per_px,
                                               o.render.image_height_px * o.render.scale_mm_per_px, o.gantry.tile_overlap);
  REQUIRE(grid.tiles.size() == expected.tiles.size());
  CHECK(grid.rows == expected.rows);
  CHECK(grid.cols == expected.cols);
  for (std::size_t i = 0; i < grid.tiles.size(); ++i) {
    CHECK(grid.tiles[i].grid_row == expected.tiles[i].grid_row);
    CHECK(grid.tiles[i].grid_col == expected.tiles[i].grid_col);
    CHECK((grid.tiles[i].true_position_mm - expected.tiles[i].true_position_mm).norm() < 1e-9);
  }
}

TEST_CASE("xy_table link: replies from the emulated table, retried through faults") {
  Emulator table(With(kFast, {"--bad-checksum-every", "3", "--no-reply-every", "5", "--short-reply-every", "7"}));
  // Among 5 consecutive commands at most 4 are multiples of 3, 5 or 7: 5 tries always suffice;
  // two more absorb a reply delayed by a loaded machine.
  xt::Link link(table.device(), {.timeout_s = 0.1, .retries = 6});
  CHECK(link.Send(xt::SetPosition{100, 200}) == xt::Position{100, 200});
  // Polling the same move while the table travels; positions are dead-reckoned in 0.004 mm steps.
  xt::Position p;
  for (int i = 0; i < 20; ++i) p = link.Send(xt::Move{101, 40, 199, 40});
  CHECK(std::abs(p.x_mm - 101) < 0.003);
  CHECK(std::abs(p.y_mm - 199) < 0.003);
  // Commands 1..21 (plus the retries they cause) hit every kind of fault.
  CHECK(link.failed_tries() >= 6);
}

TEST_CASE("xy_table link: a dead table gives an error naming the device, the command and the tries") {
  Emulator table({"--dead-after", "1"});
  xt::Link link(table.device(), {.timeout_s = 0.05, .retries = 2});
  link.Send(xt::SetPosition{0, 0});
  try {
    link.Send(xt::Move{10, 40, 10, 40});
    FAIL("a dead link must throw");
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    CHECK(what.find(table.device()) != std::string::npos);
    CHECK(what.find("move to (10.000, 10.000)") != std::string::npos);
    CHECK(what.find("3 tries") != std::string::npos);
    CHECK(what.find("no reply") != std::string::npos);
  }
  CHECK_THROWS_WITH_AS(xt::Link("/nonexistent/ttyUSB9", {}), doctest::Contains("/nonexistent/ttyUSB9"), std::runtime_error);
}

TEST_CASE("gantry.live scans the snake path, emits tiles at the reported positions and records them") {
  Emulator table(kFast);
  TempDir frames, record;
  const auto capture = WriteFrames(frames, 8);
  const auto record_dir = record.path() / "rec";
  // Under a season_epoch: time_days counts from it, not from 1970.
  StageRunner gantry("gantry.live", Params(table.device(), capture, fmt::format("scans: 2, first_scan_id: 5, side: 1, record_folder: '{}'", record_dir.string())),
                     {}, {}, kSeasonEpoch);
  const auto items = gantry.Drain();
  REQUIRE(items.size() == 10);
  CheckScan(items, 0, 5, 0, kSeasonEpoch);
  CheckScan(items, 5, 6, 4, kSeasonEpoch);
  CHECK(items[0].Get<Tile>("tile")->side == 1);
  gantry.Close();

  // The manifest gantry.folder reads: a row per tile, images beside it.
  const auto rows = combmap::recording::ReadManifest(record_dir / "manifest.csv");
  REQUIRE(rows.size() == 8);
  std::vector<std::string> manifest_lines;
  std::ifstream manifest(record_dir / "manifest.csv");
  for (std::string line; std::getline(manifest, line);) manifest_lines.push_back(line);
  REQUIRE(manifest_lines.size() == 9);
  for (int i = 0; i < 8; ++i) {
    REQUIRE(rows[i].row.has_value());
    const auto& r = *rows[i].row;
    const Tile* tile = items[i < 4 ? i : i + 1].Get<Tile>("tile");
    CHECK(r.scan_id == tile->scan_id);
    CHECK(r.side == 1);
    CHECK(r.tile_index == tile->tile_index);
    CHECK(r.grid_row == tile->grid_row);
    CHECK(r.grid_col == tile->grid_col);
    CHECK(r.x_mm == tile->camera_position_mm.x());
    CHECK(r.y_mm == tile->camera_position_mm.y());
    CHECK(r.time_days == tile->time_days);
    CHECK(r.scale_mm_per_px == 0.1);
    CHECK(manifest_lines[i + 1].substr(manifest_lines[i + 1].rfind(',') + 1) ==
          combmap::SeasonTimeUtc(tile->time_days, kSeasonEpoch));
    const cv::Mat back = cv::imread((record_dir / r.path).string(), cv::IMREAD_UNCHANGED);
    REQUIRE(!back.empty());
    CHECK(cv::norm(back, tile->image, cv::NORM_INF) == 0);
  }
}

TEST_CASE("gantry.live completes a scan through bad checksums, lost and short replies") {
  // Among 5 consecutive commands at most 4 are multiples of 3, 5 or 7: 5 tries always suffice;
  // two more absorb a reply delayed by a loaded machine.
  Emulator table(With(kFast, {"--bad-checksum-every", "3", "--no-reply-every", "5", "--short-reply-every", "7"}));
  TempDir frames;
  const auto capture = WriteFrames(frames, 4);
  StageRunner gantry("gantry.live", Params(table.device(), capture, "fov_mm: [10, 8], retries: 6"));
  const auto items = gantry.Drain();
  REQUIRE(items.size() == 5);
  CheckScan(items, 0, 0, 0);
}

TEST_CASE("gantry.live errors name what failed and where") {
  TempDir frames;
  const auto capture = WriteFrames(frames, 2);
  {
    Emulator table({"--dead-after", "1"});
    const auto e = ErrorOf(Params(table.device(), capture, "retries: 1, reconnect_s: 0"));
    CHECK(e.find(table.device()) != std::string::npos);
    CHECK(e.find("2 tries") != std::string::npos);
    CHECK(e.find("move to") != std::string::npos);
    CHECK(e.find("reconnect_s = 0: no reconnection") != std::string::npos);
  }
  {
    Emulator table(kFast);
    const auto e = ErrorOf(Params(table.device(), capture));
    CHECK(e.find("returned no frame for tile 2 of scan 0") != std::string::npos);
    CHECK(e.find(capture) != std::string::npos);
    const auto missing = (frames.path() / "none_%04d.png").string();
    const auto e2 = ErrorOf(Params(table.device(), missing));
    CHECK(e2.find("cannot open capture") != std::string::npos);
    CHECK(e2.find(missing) != std::string::npos);
  }
  CHECK(ErrorOf(Params("/nonexistent/ttyACM7", capture)).find("/nonexistent/ttyACM7") != std::string::npos);
  CHECK(ErrorOf(Params("/dev/null", capture)).find("'/dev/null' is not a serial device") != std::string::npos);
  CHECK_THROWS_AS(StageRunner("gantry.live", "{device: /dev/null, scan_region_mm: [0, 0, 700, 10]}"), combmap::ValidationError);
}

TEST_CASE("gantry.live reopens a serial link unplugged mid-scan, finishes the scan and counts the outage") {
  // The adapter goes away after 6 commands (during the second stop) and is back 0.5 s later
  // under the same path; reconnect_s (10 s) bounds the wait far above that.
  TempDir frames, dev;
  const std::string link = (dev.path() / "ttyTABLE").string();
  Emulator table(With(kFast, {"--link", link, "--unplug-after", "6", "--unplug-for", "0.5"}));
  REQUIRE(table.device() == link);
  const auto capture = WriteFrames(frames, 4);
  StageRunner gantry("gantry.live", Params(link, capture, "reconnect_s: 10, reconnect_wait_s: 0.1"));
  const auto items = gantry.Drain();
  REQUIRE(items.size() == 5);
  CheckScan(items, 0, 0, 0);
  const auto m = gantry.metrics().Snapshot();
  CHECK(m.at("link_reconnects").value == 1);
  CHECK(m.at("link_down_s").value >= 0.5);  // the emulator was unplugged that long
  CHECK(m.at("link_down_s").value < 10);
}

TEST_CASE("gantry.live gives up on a link that stays unplugged after reconnect_s, naming the device and the attempts") {
  TempDir frames, dev;
  const std::string link = (dev.path() / "ttyTABLE").string();
  Emulator table(With(kFast, {"--link", link, "--unplug-after", "2", "--unplug-for", "600"}));
  const auto capture = WriteFrames(frames, 4);
  const auto t0 = std::chrono::steady_clock::now();
  const auto e = ErrorOf(Params(link, capture, "reconnect_s: 1, reconnect_wait_s: 0.1"));
  const double took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  CHECK(e.find("the XY table link '" + link + "' stayed dead") != std::string::npos);
  CHECK(e.find("reconnect_s = 1") != std::string::npos);
  CHECK(e.find("reopen attempts") != std::string::npos);
  CHECK(e.find("scan 0 tile") != std::string::npos);
  CHECK(took_s >= 1);  // it did keep trying for reconnect_s
}

TEST_CASE("gantry.live continues the scan ids of the recording it appends to and of the map it resumes") {
  Emulator table(kFast);
  TempDir frames, record;
  const auto capture = WriteFrames(frames, 4);
  const auto record_dir = record.path() / "rec";
  const std::string params = Params(table.device(), capture, fmt::format("record_folder: '{}'", record_dir.string()));
  {
    StageRunner first("gantry.live", params);
    CheckScan(first.Drain(), 0, 0, 0);
  }
  {
    // A second run into the same recording: scan 1, not a second scan 0.
    StageRunner second("gantry.live", params);
    CheckScan(second.Drain(), 0, 1, 0);
  }
  std::set<std::int64_t> recorded;
  for (const auto& line : combmap::recording::ReadManifest(record_dir / "manifest.csv")) recorded.insert(line.row->scan_id);
  CHECK(recorded == std::set<std::int64_t>{0, 1});
  // A run resumed on a map that holds scans up to 7 (the runtime says so through
  // SkipThroughScan) takes scan 8 next, whatever the recording holds.
  StageRunner resumed("gantry.live", params);
  dynamic_cast<combmap::Source&>(resumed.stage()).SkipThroughScan(7);
  CheckScan(resumed.Drain(), 0, 8, 0);
}

TEST_CASE("gantry.live conforms, but for determinism (wall-clock time stamps)") {
  Emulator table(kFast);
  TempDir frames;
  combmap::testing::ConformanceSpec spec;
  spec.stage = "gantry.live";
  // Each run opens the sequence afresh and takes its 4 frames.
  spec.params_yaml = Params(table.device(), WriteFrames(frames, 4));
  spec.bad_params = {{"{overlap: 0.99}", "overlap"},
                     {"{speed_mm_s: 100}", "speed_mm_s"},
                     {"{scan_region_mm: [30, 0, 20, 10]}", "scan_region_mm"},
                     {"{scan_region_mm: [0, 0, 600, 10]}", "travel_mm"},
                     {"{fov_mm: [10]}", "fov_mm"},
                     {"{device: ''}", "device"}};
  std::vector<std::string> failures;
  for (auto& f : combmap::testing::CheckConformance(spec)) {
    // Tiles carry the time they were taken and the position the table reported: two runs differ.
    if (f.find("two runs with the same parameters and inputs differ") == std::string::npos) failures.push_back(f);
  }
  for (const auto& f : failures) FAIL_CHECK(f);
  CHECK(failures.empty());
}
